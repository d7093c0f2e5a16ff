"""Numbers on the docs pages that describe computations are computed, not typed.

A page may print a number with three or more significant digits only through a
``{num}`key``` role (replaced at build time by `ftcontrol.reproduction.doc_numbers`)
or as a ``{paper}`...``` quotation of a value listed in
`ftcontrol.reproduction.paper_values`. The build-time values are recomputed here.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from ftcontrol.reproduction import doc_numbers
from ftcontrol.reproduction.paper_values import ALL, QUOTED

DOCS = Path(__file__).resolve().parent.parent / "docs"
#: The pages that describe computations (explanations, errata, reproduction).
PAGES = sorted((DOCS / "explanation").glob("*.md")) + [DOCS / "reproduction.md"]


def _paper_numbers() -> list:
    return [v.value for v in ALL] + [v.value for v in QUOTED]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_no_typed_in_results(page):
    found = doc_numbers.scan(page.read_text(encoding="utf-8"))
    assert not found["untracked"], (
        f"{page.relative_to(DOCS)}: numbers neither computed ({{num}}`key`) nor quoted from the paper ({{paper}}`x`): "
        f"{found['untracked']}")
    for key in found["computed"]:
        assert key in doc_numbers.NUMBERS, f"{page.name}: unknown {{num}} key {key!r}"
    known = _paper_numbers()
    for lit in found["paper"]:
        v = float(lit)
        assert any(math.isclose(v, p, rel_tol=1e-9) for p in known), f"{page.name}: {{paper}}`{lit}` is not a value of paper_values"


def test_scanner_can_fail():
    # A typed-in result is caught; the same number through a role, in code or as a year is not.
    assert doc_numbers.scan("T_L1 = 1.40772 s")["untracked"] == ["1.40772"]
    assert doc_numbers.scan("$T(0.5)=2.81544$ s")["untracked"] == ["2.81544"]
    assert doc_numbers.scan("events 7057/4106")["untracked"] == ["7057", "4106"]
    clean = doc_numbers.scan("T_L1 = {num}`manip.T_L1` s, `k=1.2345`, (Polyakov 2012), {paper}`1.82` s, 0.02, 10000 ticks")
    assert clean == {"computed": ["manip.T_L1"], "paper": ["1.82"], "untracked": []}
    assert doc_numbers.significant_digits("0.0251") == 3 and doc_numbers.significant_digits("2.5e-3") == 2


def test_keys_used_by_the_docs_compute():
    used = {k for page in PAGES for k in doc_numbers.scan(page.read_text(encoding="utf-8"))["computed"]}
    for key in sorted(used):
        if doc_numbers.NUMBERS[key].slow:
            continue  # computed by the docs build (make docs), which fails on an error
        assert math.isfinite(float(doc_numbers.value(key))), key


def test_values_against_independent_formulas():
    # Closed forms of errata A2/R1 for Table 3 (p = 1 - s, q = 1 + s), computed here without the checker.
    a1, a2, p, q = 2 ** 0.8 * 5, 2 ** 1.2 * 2 ** (1 - 1.2) * 3, 0.8, 1.2
    t_l1 = 1 / (a1 * (1 - p)) + 1 / (a2 * (q - 1))
    assert doc_numbers.value("manip.T_L1") == pytest.approx(t_l1, rel=1e-12)
    assert doc_numbers.text("manip.T_L1") == "1.407683"
    assert doc_numbers.value("manip.T_star") == pytest.approx(math.pi / (2 * 0.2 * math.sqrt(a1 * a2)), rel=1e-12)
    assert doc_numbers.text("manip.T_phi05") == "2.815365"
    assert doc_numbers.value("manip.T_phi05") == pytest.approx(t_l1 / 0.5, rel=1e-12)
    assert doc_numbers.text("obs.T_pap_min") == "4.2756" and doc_numbers.text("obs.T_pap_argmin") == "1.0714"
    assert doc_numbers.text("quad.C3_margin") == "0.268"
    assert doc_numbers.value("quad.C3_margin") == pytest.approx(2.5 - (math.sqrt(3) + 0.5), rel=1e-12)


def test_trigger_table_is_this_code():
    # The trigger-mode table (errata D1, D2) comes from simulations of the shipped problem:
    # periodic transmits every tick, the paper's sign fires more often than static, Girard's least.
    assert doc_numbers.value("trig.periodic.events") == 10000
    assert doc_numbers.value("trig.paper.events") > doc_numbers.value("trig.static.events") > doc_numbers.value("trig.girard.events")
    assert doc_numbers.value("trig.paper.theta_min") < 0 <= doc_numbers.value("trig.girard.theta_min")
    # With the projection the budget decays and the trigger behaves as the static one (errata D2).
    assert doc_numbers.value("trig.paper-proj.events") == pytest.approx(doc_numbers.value("trig.static.events"), rel=0.01)
