"""Three-level verdicts: input gains on a domain (G1), sampled-data rows (S2, S3), disturbance estimates (O8).

The analytic rows are tested on numbers (no simulation); `test_cli_verdicts.py`
runs the whole command on the cases of the issue.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import sympy as sp

from symbolic.problem.file import load_problem, loads_problem
from verification import check
from verification.domain import enclose, nonzero
from verification.sampling import contraction_radius, step_rate

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = (ROOT / "examples" / "example.toml").read_text()


def with_g(g2: str, extra: str = "") -> str:
    return EXAMPLE.replace('g = ["1", "1", "2 + sin(x2)"]', f'g = ["1", "{g2}", "2 + sin(x2)"]' + extra)


def test_interval_enclosure_contains_sampled_values():
    x, y = sp.symbols("x y", real=True)
    e = 2 + sp.sin(x) * y ** 2 - sp.exp(-x) / (1 + y ** 2) + sp.cos(3 * x)
    box = {"x": (-1.3, 0.7), "y": (-2.0, 0.5)}
    lo, hi = enclose(e, box, {})
    f = sp.lambdify((x, y), e)
    import numpy as np

    rng = np.random.default_rng(0)
    vals = [f(rng.uniform(*box["x"]), rng.uniform(*box["y"])) for _ in range(2000)]
    assert lo <= min(vals) and max(vals) <= hi


def test_cos_gain_vanishes_at_pi_over_2_and_fails():
    rep = check(loads_problem(with_g("cos(x1)"), "cos.toml"))
    f = rep["G1.plant.g[1]"]
    assert f.status == "fail" and f.kind == "necessary" and rep.verdict == "failed"
    x1 = float(re.search(r"x1 = ([-0-9.e+]+)", f.message).group(1))
    assert abs(math.cos(x1)) < 1e-4 and "plant.g[1]" in f.message


def test_declared_domain_makes_cos_provably_nonzero():
    text = with_g("cos(x1)").replace("[plant.parameters]", "[plant.domain]\nx1 = [-1.4, 1.4]\n[plant.parameters]")
    rep = check(loads_problem(text, "cos-domain.toml"))
    f = rep["G1.plant.g[1]"]
    assert f.status == "pass" and f.value >= math.cos(1.4) - 1e-12 and rep["G0"].message.startswith("state domain [plant.domain]")


def test_bad_domain_is_input_error():
    from symbolic.errors import InputError

    for bad, field in (('x9 = [0, 1]', "plant.domain.x9"), ('x1 = [1, 0]', "plant.domain.x1"), ('x1 = "a"', "plant.domain.x1")):
        text = EXAMPLE.replace("[plant.parameters]", f"[plant.domain]\n{bad}\n[plant.parameters]")
        with pytest.raises(InputError, match=re.escape(field)):
            loads_problem(text, "bad.toml")


def test_positive_gains_proven_and_unsupported_only_sampled():
    x = sp.Symbol("x1", real=True)
    assert nonzero(1 + x ** 2, {"x1": (-1e6, 1e6)}, {"x1": 0.0}, {})[0] == "proven"
    assert nonzero(2 + sp.cos(x), {"x1": (-1e6, 1e6)}, {"x1": 0.0}, {})[0] == "proven"
    assert nonzero(2 + sp.besselj(0, x) ** 2, {"x1": (-10, 10)}, {"x1": 0.0}, {})[0] == "sampled"
    rep = check(loads_problem(with_g("2 + besselj(0, x1)**2") if False else EXAMPLE, "ex.toml"))
    assert rep["G1.plant.g[2]"].status == "pass"


def test_contraction_radius_is_the_upper_root_of_h_equals_2():
    k1, k2, k3, g1, g2, dt = 5.0, 3.0, 4.0, 0.6, 1.4, 1e-3
    r = contraction_radius(k1, k2, k3, g1, g2, dt)
    assert step_rate(r, k1, k2, k3, g1, g2, dt) == pytest.approx(2.0, rel=1e-9)
    assert step_rate(1.01 * r, k1, k2, k3, g1, g2, dt) > 2 > step_rate(0.99 * r, k1, k2, k3, g1, g2, dt)
    # the Euler map of e' = -k1 sig^g1 - k2 sig^g2 - k3 e: beyond r the error grows every step
    e = 1.001 * r
    for _ in range(5):
        nxt = e * abs(1 - step_rate(e, k1, k2, k3, g1, g2, dt))
        assert nxt > e
        e = nxt
    assert contraction_radius(4383.0, 4383.0, 1.1, g1, g2, dt) == 0.0  # the 1 ms tuned gains contract nowhere


def evidence(e1=0.8, en=100.0, v=-1000.0, g=1.5, run=None):
    return {"sample_time": 1e-3, "channels": [{"name": "example", "e1": e1, "en": en, "v_star": v, "g_n": g}], "run": run}


RUN_OK = {"status": "ok", "fault_time": None, "duration": 10.0, "settling_time": 0.45, "limit_kind": None,
          "saturated_at_start": False, "saturated_at_end": False, "saturation_release": 0.0, "sup_D": None, "sup_dD": None}


def test_levels_and_exit_semantics_on_numbers():
    p = load_problem(str(ROOT / "examples" / "example.toml"))
    assert check(p).verdict == "conditional"  # no evidence: the sampled loop was not examined
    rep = check(p, sampled=evidence(run=RUN_OK))
    assert rep.verdict == "certified" and rep.ok
    bad = check(p, sampled=evidence(en=1e9, run=RUN_OK))
    assert bad.verdict == "failed" and not bad.ok and bad["S2.step[example].en"].status == "fail"
    jump = check(p, sampled=evidence(v=-1e12, run=RUN_OK))
    assert jump["S2.jump[example]"].status == "fail"
    diverged = check(p, sampled=evidence(run={**RUN_OK, "status": "diverged", "fault_time": 0.002}))
    assert diverged["S2.run"].status == "fail" and diverged.verdict == "failed"
    unsettled = check(p, sampled=evidence(run={**RUN_OK, "settling_time": None, "final_error": 425.0}))
    row = unsettled["S2.run"]  # bounded but never in the band within its own horizon: not a converging loop
    assert row.status == "fail" and unsettled.verdict == "failed" and "10 s" in row.message and "425" in row.message
    sat = check(p, sampled=evidence(run={**RUN_OK, "limit_kind": "box", "saturated_at_start": True, "saturation_release": 0.52}))
    assert sat.verdict == "conditional" and "releases (t = 0.52 s" in sat["S3"].message


def test_disturbance_estimate_feeds_observer_rows_and_is_conditional():
    p = load_problem(str(ROOT / "examples" / "example.toml"))
    rep = check(p, sampled=evidence(run={**RUN_OK, "sup_D": [0.4], "sup_dD": [0.8]}))
    assert rep["O8"].status == "conditional" and "ESTIMATED" in rep["O8"].message
    assert "estimated" in rep["O4"].message and "L = 0.8, estimated" in rep["O7"].message
    assert rep.verdict == "conditional" and any(a.startswith("O8") for a in rep.assumptions)
    declared = p.replace(observer=p.observer.__class__(**{**p.observer.__dict__, "disturbance_bound": 0.3, "disturbance_rate_bound": 1.0}))
    assert check(declared, sampled=evidence(run={**RUN_OK, "sup_D": [0.4], "sup_dD": [0.8]}))["O8"].status == "fail"


def test_no_fail_under_a_passing_verdict_and_no_nan_anywhere():
    cases = [load_problem(n) for n in ("manipulator", "quadrotor")] + [load_problem(str(f)) for f in sorted((ROOT / "examples").glob("*.toml"))]
    p = cases[-1]
    # a disturbance bound outside the observer's positivity window used to print "gives nan s"
    cases.append(p.replace(observer=p.observer.__class__(**{**p.observer.__dict__, "disturbance_bound": 50.0})))
    cases.append(p.replace(controller=p.controller.__class__(**{**p.controller.__dict__, "gamma1": 1.2})))  # used to print g(w) = nan
    for prob in cases:
        for mode in ("corrected", "compare"):
            rep = check(prob, mode=mode)
            rows = rep.findings + (rep.paper.findings if rep.paper else ())
            assert not any("nan" in re.findall(r"[a-z]+", f.message) for f in rows), [f.message for f in rows if "nan" in f.message]
            if rep.verdict != "failed":
                assert not any(f.status == "fail" for f in rep.findings)


def test_table_fits_100_columns_and_failures_only():
    rep = check(loads_problem(with_g("cos(x1)"), "cos.toml"), mode="compare")
    assert max(len(line) for line in rep.to_table(color=False).splitlines() if not line.startswith(("T_", "T*", "T(", "stacked", "rho", "residual"))) <= 100
    short = check(loads_problem(with_g("cos(x1)"), "cos.toml")).to_table(color=False, failures_only=True)
    assert "G1.plant.g[1]" in short and "O1.l1" not in short
