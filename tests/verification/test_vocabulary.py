"""One vocabulary for findings: status values defined once, O4 consistent with its vacuous lower
limit, one id per concept in the prose that cites the checker, and short functions in verification/."""
from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import pytest

from symbolic.problem.file import load_problem
from verification import check
from verification.findings import BLOCKING_KINDS, KINDS, STATUS_MEANINGS, STATUSES, Finding
from verification.observer import theorem1_window

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kind", KINDS)
def test_fail_of_a_non_blocking_kind_is_warn_where_it_is_made(kind):
    f = Finding("X1", "fail", 1.0, "x < 0", -1.0, "", kind, "m")
    assert f.status == ("fail" if kind in BLOCKING_KINDS else "warn")
    assert f.blocking == (kind in BLOCKING_KINDS)


def test_docs_list_exactly_the_status_values():
    text = (ROOT / "docs" / "verification.md").read_text()
    block = text.split("* **status**", 1)[1].split("* **kind**", 1)[0]
    assert set(re.findall(r"`([a-z-]+)`", block)) == set(STATUSES) == set(STATUS_MEANINGS)


def _o4(problem, **observer):
    p = problem.replace(observer=dataclasses.replace(problem.observer, **observer)) if observer else problem
    r = check(p)
    return next(f for f in r.findings if f.id == "O4"), r


def test_o4_below_the_vacuous_lower_limit_passes_and_says_why():
    p = load_problem(ROOT / "examples" / "example.toml")
    o = p.observer
    lo, hi = theorem1_window((o.l1, o.l2, o.l3, o.l4), o.alpha2, o.beta2)
    below, _ = _o4(p, disturbance_bound=lo / 2)
    assert below.status == "pass" and "vacuous" in below.message and below.margin == pytest.approx(hi - lo / 2)
    above, r = _o4(p, disturbance_bound=2 * hi)
    assert above.status == "warn" and not above.blocking and "outside" in above.message
    assert r.verdict != "failed"  # a report-only row never decides the verdict
    # Paper mode tests the window as printed: below it the sufficient condition fails.
    pp = p.replace(observer=dataclasses.replace(o, disturbance_bound=lo / 2))
    paper = next(f for f in check(pp, mode="paper").findings if f.id == "O4")
    assert paper.status == "fail" and paper.blocking


def test_reproduction_prose_names_errata_items_as_errata():
    # Errata ids C1-C9 and D1-D9 collide with the checker's rows C1-C8, D1-D7 (C8 there is
    # "no Delta f, no sgn", errata C8 the torque limit, whose check row is S3): a bare "(C8)"
    # is ambiguous, so prose says "errata C8" or names the check row.
    bare = []
    for path in sorted((ROOT / "ftcontrol" / "reproduction").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                for m in re.finditer(r"(\(|, )([CD]\d)\b", node.value):
                    before = node.value[max(0, m.start() - 12):m.start() + 1]
                    if "errata" not in before and "rrata " not in before:
                        bare.append(f"{path.name}: ...{node.value[max(0, m.start() - 30):m.end() + 5]}...")
    assert not bare, bare


def test_a_bad_check_keyword_names_the_keyword_not_the_problem_file():
    # before: 'ftcontrol.check(problem, phi=2)' said '.../manipulator.toml: phi: ...'
    import pytest

    import ftcontrol
    from symbolic.errors import InputError

    problem = ftcontrol.load_problem("manipulator")
    with pytest.raises(InputError) as info:
        ftcontrol.check(problem, phi=2, run=False)
    text = str(info.value)
    assert "check() argument" in text and "phi" in text and "manipulator.toml" not in text


def _example_with(text_from: str, text_to: str, tmp_path):
    import ftcontrol

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    src = (root / "examples" / "example.toml").read_text()
    assert text_from in src
    path = tmp_path / "p.toml"
    path.write_text(src.replace(text_from, text_to))
    return ftcontrol.load_problem(str(path))


def test_a_certified_verdict_has_every_gating_row_passing(tmp_path):
    # with the disturbance bounds declared nothing is assumed, so the example certifies;
    # before, T1 (a 'sufficient' row) stayed 'uncertified' under that CERTIFIED line
    import ftcontrol

    problem = _example_with("l1 = 8.0", "disturbance_bound = 0.4\ndisturbance_rate_bound = 0.8\nl1 = 8.0", tmp_path)
    rep = ftcontrol.check(problem)
    assert rep.verdict == "certified"
    gating = [f for f in rep.findings if f.kind in ("necessary", "sufficient")]
    assert gating and all(f.status == "pass" for f in gating), [(f.id, f.status) for f in gating if f.status != "pass"]


def test_a_failed_verdict_names_its_failing_rows_under_the_verdict(tmp_path):
    import ftcontrol

    problem = _example_with('f = ["a*x1**2"', 'f = ["a*x1**2 + 1/x1"', tmp_path)
    rep = ftcontrol.check(problem)
    assert rep.verdict == "failed" and rep.failures
    for text in (rep.to_table(color=False), rep.to_markdown()):
        tail = text.split("FAILED", 1)[1]
        assert all(f"{f.id} (" in tail for f in rep.failures)
