"""Bad input, the tie rule, report output, and tune's closed form."""
from __future__ import annotations

import json
import math

import pytest

from symbolic.errors import InputError
from symbolic.problem.settings import ControllerSettings, ObserverSettings, TriggerSettings
from verification import GainConditionError, check
from verification.lemmas import t_l1, t_star
from verification.tune import optimal_gains, tune

from vproblems import make_problem, quadrotor, table3


@pytest.mark.parametrize("ctrl,field", [
    (ControllerSettings(k1=(5.0, "x")), r"controller\.k1\[1\]"),
    (ControllerSettings(k2=(math.nan,)), r"controller\.k2\[0\]"),
    (ControllerSettings(k3=(True,)), r"controller\.k3\[0\]"),
    (ControllerSettings(gamma1=None), r"controller\.gamma1: is missing"),
    (ControllerSettings(k1=(1.0, 2.0, 3.0)), None),  # 3 entries for n = 2: fine (first n used)
])
def test_bad_gains_name_their_field(ctrl, field):
    prob = make_problem(controller=ctrl)
    if field is None:
        check(prob)
        return
    with pytest.raises(InputError, match=field):
        check(prob)


def test_bad_observer_and_trigger_fields():
    with pytest.raises(InputError, match=r"observer\.l3: expected a number, got a string"):
        check(make_problem(observer=ObserverSettings(l3="10")))
    with pytest.raises(InputError, match=r"trigger\.eta"):
        check(make_problem(trigger=TriggerSettings(eta=math.inf)))
    with pytest.raises(InputError, match=r"trigger\.sign: .other. is not allowed; allowed: .girard., .paper."):
        check(make_problem(trigger=TriggerSettings(sign="other")))
    with pytest.raises(InputError, match="mode"):
        check(table3(), mode="strict")


@pytest.mark.parametrize("g1,g2,fid", [(1.2, 1.4, "C1.gamma1"), (0.6, 0.9, "C1.gamma2"), (0.0, 1.4, "C1.gamma1")])
def test_exponents_out_of_range_fail_without_crash(g1, g2, fid):
    rep = check(make_problem(controller=ControllerSettings(gamma1=g1, gamma2=g2)))
    assert rep[fid].status == "fail" and not rep.ok and rep.bounds["T_L1"] is None
    json.loads(rep.to_json())


def test_observer_exponent_mismatch_and_range():
    rep = check(make_problem(observer=ObserverSettings(alpha1=0.7)))
    assert rep["O2.alpha1"].status == "fail"
    rep = check(make_problem(observer=ObserverSettings(alpha2=0.3)))  # fine for the errata, not the paper
    assert rep["O2.alpha2"].status == "pass"
    assert check(make_problem(observer=ObserverSettings(alpha2=0.3)), mode="paper")["O2.alpha2"].status == "fail"


def test_tie_rule_is_deterministic():
    # standard coupling, rho = 1, eta = 0.3: c_2 = 0.5 + 0.15 + 0.5 = 1.15
    for k3 in (1.15, 1.15 + 1e-12, 1.15 - 1e-12):
        rep = check(make_problem(controller=ControllerSettings(k3=(4.0, k3), coupling="standard"), trigger=TriggerSettings(rho=1.0)))
        assert rep["C3[ch0].2"].status == "pass" and rep["C3[ch0].2"].value == k3
        assert rep["C3[ch0].2"].margin == pytest.approx(0.0, abs=1e-11)
    # a strict paper inequality fails at equality: eta < k_n3 with eta = k_n3
    rep = check(make_problem(trigger=TriggerSettings(eta=4.0)), mode="paper")
    assert rep["D3[ch0].eta"].status == "fail"


def test_report_outputs_and_ignore(monkeypatch):
    rep = check(quadrotor(), mode="paper")
    with pytest.raises(GainConditionError, match="D3"):
        rep.raise_if_failed()
    d = json.loads(rep.to_json())
    assert set(d) >= {"ok", "mode", "findings", "bounds"} and d["ok"] is False
    assert set(d["findings"][0]) == {"id", "status", "value", "requirement", "margin", "equation", "kind", "message"}
    assert {"T_L1", "T_star", "T_phi", "phi", "T_obs", "T_obs_status"} <= set(d["bounds"])
    assert check(quadrotor(), mode="paper", ignore=("D3",)).ok
    assert "\033[" in rep.to_table(color=True) and "\033[" not in rep.to_table(color=False)
    monkeypatch.setenv("NO_COLOR", "1")
    assert "\033[" not in rep.to_table()
    assert rep.to_markdown().startswith("**FAILED**")
    cmp = check(quadrotor(), mode="compare")
    assert cmp.ok and not cmp.paper.ok and "paper" in json.loads(cmp.to_json())


@pytest.mark.parametrize("bound", ["star", "L1"])
def test_closed_form_gains_are_minimal(bound):
    p, q, N, T = 0.8, 1.2, 2, 1.0
    K1, K2 = optimal_gains(p, q, N, T, bound)
    f = (lambda a, b: t_star(2 ** p * a, 2 ** q * N ** (1 - q) * b, p, q)) if bound == "star" else (lambda a, b: t_l1(2 ** p * a, 2 ** q * N ** (1 - q) * b, p, q))
    assert f(K1, K2) == pytest.approx(T, rel=1e-10)
    # any other ratio on the constraint T = f costs more effort (1-D scan, independent of the formula)
    for r in (0.2, 0.5, 0.8, 1.2, 2.0, 5.0):
        scale = f(1.0, r) / T  # f is homogeneous of degree -1
        assert scale * (1 + r) >= (K1 + K2) * (1 - 1e-9)


@pytest.mark.parametrize("prob,bound,budget", [(table3(), "star", 0.5), (quadrotor(), "L1", 1.0), (make_problem(1, 3), "star", 2.0), (table3(kind="fixed_time", mu1=1.0, mu2=1.0), "star", 0.8)])
def test_tune_output_passes_check(prob, bound, budget):
    res = tune(prob, budget, bound=bound)
    rep = check(res.problem, settling_time=budget, bound=bound)
    assert rep.ok, [f.id for f in rep.failures]
    assert res.bound <= budget
    assert res.bound == pytest.approx(budget, rel=1e-5)  # and not wastefully below it


def test_tune_rejects_bad_budget():
    with pytest.raises(InputError, match="settling_time"):
        tune(table3(), -1.0)


def test_out_of_range_trigger_threshold_is_a_finding_not_a_crash():
    report = check(make_problem(trigger=TriggerSettings(m=-1.0)))
    assert report["D1.m"].status == "fail" and not report.ok


@pytest.mark.parametrize("key, value", [("theta_bar", math.nan), ("theta_bar", -5.0), ("settling_time", -1.0), ("settling_time", math.inf)])
def test_bad_optional_numbers_name_the_option(key, value):
    with pytest.raises(InputError, match=key):
        check(table3(), **{key: value})


def test_euler_band_of_an_exponent_just_above_one_is_infinite_not_an_overflow():
    from verification.sampling import euler_chatter_band, euler_divergence_radius

    assert euler_divergence_radius(3.0, 1.0000001, 1e-3) == math.inf
    assert euler_chatter_band(1e6, 0.9999999, 1.0) == math.inf
    # and the ordinary value agrees with the closed form
    assert euler_divergence_radius(3.0, 1.2, 1e-3) == pytest.approx((2 / 3e-3) ** 5)
    report = check(make_problem(controller=ControllerSettings(gamma2=1.0000001)))
    assert report["C1.gamma2"].status == "pass"
