"""Numbers on the docs pages are computed, quoted from the paper, or declared; never typed.

Every page of ``docs/`` and the markdown cells of every tutorial are scanned
(`ftcontrol.reproduction.doc_numbers.scan`). A number that reports a result must be a
``{num}`key``` role (computed at build time by `ftcontrol.reproduction.doc_numbers`), a
``{glue}`` role of its notebook, a ``{paper}`...``` quotation of a value listed in
`ftcontrol.reproduction.paper_values`, or sit inside a phrase that ``docs/number-inputs.toml``
declares an input (with the reason), a measurement (with the command that reproduces
it) or a result that a named test recomputes. The build-time values are recomputed here against independent formulas.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from ftcontrol.reproduction import doc_numbers
from ftcontrol.reproduction.paper_values import ALL, QUOTED

DOCS = Path(__file__).resolve().parent.parent / "docs"
DECLARED = tomllib.loads((DOCS / "number-inputs.toml").read_text(encoding="utf-8"))
#: Every docs page and every tutorial notebook (their markdown cells).
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts) + sorted((DOCS / "tutorials").glob("*.ipynb"))


#: What a declared phrase may be: an input (with its reason), a measurement (with the command that
#: reproduces it) or a result a named test recomputes (``path::test_function``).
KINDS = ("inputs", "measurements", "checked")


def _rel(page: Path) -> str:
    return page.relative_to(DOCS).as_posix()


def _declared(page: Path) -> dict:
    rel = _rel(page)
    return {phrase: why for kind in KINDS for phrase, why in DECLARED.get(kind, {}).get(rel, {}).items()}


def _paper_numbers() -> list:
    return [v.value for v in ALL] + [v.value for v in QUOTED]


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_no_typed_results(page):
    markdown = doc_numbers.page_markdown(page)
    found = doc_numbers.scan(markdown, _declared(page))
    assert not found["untracked"], (
        f"docs/{_rel(page)}: numbers neither computed ({{num}}`key`), glued, quoted from the paper ({{paper}}`x`) "
        f"nor declared in docs/number-inputs.toml:\n  " + "\n  ".join(doc_numbers.untracked_in_context(markdown, _declared(page))))
    assert not found["stale_inputs"], f"docs/number-inputs.toml: phrases not on docs/{_rel(page)}: {found['stale_inputs']}"
    for key in found["computed"]:
        assert key in doc_numbers.NUMBERS, f"{_rel(page)}: unknown {{num}} key {key!r}"
    known = _paper_numbers()
    for lit in found["paper"]:
        assert any(math.isclose(float(lit), p, rel_tol=1e-9) for p in known), f"{_rel(page)}: {{paper}}`{lit}` is not in paper_values"
    if page.suffix == ".ipynb":
        missing = set(found["glue"]) - doc_numbers.notebook_glued(page)
        assert not missing, f"{_rel(page)}: {{glue}} keys no code cell glues: {sorted(missing)}"


def test_declarations_are_for_pages_and_give_reasons():
    pages = {_rel(p) for p in PAGES}
    for kind in DECLARED:
        assert kind in KINDS, f"docs/number-inputs.toml: unknown table [{kind}]; allowed: {KINDS}"
    for kind in KINDS:
        for rel, phrases in DECLARED.get(kind, {}).items():
            assert rel in pages, f"docs/number-inputs.toml [{kind}]: no page {rel!r}"
            for phrase, reason in phrases.items():
                assert any(c.isdigit() for c in phrase), f"{rel}: {phrase!r} declares no number"
                assert isinstance(reason, str) and (kind != "inputs" or len(reason.split()) >= 2), f"{rel}: {phrase!r} needs a reason"
    # A measurement names the command that reproduces it, and the page shows that command.
    for rel, phrases in DECLARED.get("measurements", {}).items():
        text = (DOCS / rel).read_text(encoding="utf-8")
        for phrase, command in phrases.items():
            assert command.split(" (")[0] in text, f"{rel}: measurement {phrase!r}: the page does not show {command!r}"
    # A checked result names the test that recomputes it, and that test exists.
    for rel, phrases in DECLARED.get("checked", {}).items():
        for phrase, where in phrases.items():
            path, _, name = where.partition("::")
            source = (DOCS.parent / path).read_text(encoding="utf-8")
            assert f"def {name}(" in source, f"{rel}: {phrase!r} is checked by {where!r}, which does not exist"


def test_scanner_can_fail():
    # A typed-in result is caught, whatever its digits; the same number through a role,
    # in code, as a reference, a year or a declared input is not.
    assert doc_numbers.scan("T_L1 = 1.40772 s")["untracked"] == ["1.40772"]
    assert doc_numbers.scan("$T(0.5)=2.81544$ s")["untracked"] == ["2.81544"]
    assert doc_numbers.scan("events 7057/4106")["untracked"] == ["7057", "4106"]
    assert doc_numbers.scan("the loop fires 47 events, 3x faster, in about 2 s (12 %)")["untracked"] == ["47", "3", "2", "12"]
    clean = doc_numbers.scan("T_L1 = {num}`manip.T_L1` s, `k=1.2345`, (Polyakov 2012), {paper}`1.82` s, 0.02, "
                             "Eq. (12), Table 3, Sections 6.1-6.3, (38), two channels, N = 2, $k_1=5$, at 1 ms",
                             {"at 1 ms": "the sample time"})
    assert clean == {"computed": ["manip.T_L1"], "paper": ["1.82"], "glue": [], "untracked": [], "stale_inputs": []}
    assert doc_numbers.scan("x", {"1 ms": "gone"})["stale_inputs"] == ["1 ms"]
    assert doc_numbers.scan("{glue:text}`events:d` events")["glue"] == ["events"]
    assert doc_numbers.significant_digits("0.0251") == 3 and doc_numbers.significant_digits("2.5e-3") == 2


def test_keys_used_by_the_docs_compute():
    used = {k for page in PAGES for k in doc_numbers.scan(doc_numbers.page_markdown(page))["computed"]}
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
