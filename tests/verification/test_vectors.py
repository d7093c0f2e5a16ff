"""Errata R7 test vectors (reference values of the errata, to 1e-5).

Where an earlier draft's printed value disagrees with its own closed form we test the closed
form and say so: T_L1(N=2) = 1/(a1(1-p)) + 1/(a2(q-1)) = 1.407683 (an earlier draft printed 1.40772,
which contradicts its own T(0.9) = 1.56409 = 1.407683/0.9), and T(0.5) = 2.815365
(an earlier draft: 2.81544).
"""
from __future__ import annotations

import dataclasses

import pytest

from symbolic.problem.settings import ControllerSettings, ObserverSettings, TriggerSettings
from verification import check
from verification.observer import paper_observer_time, positivity_window, theorem1_window
from verification.trigger import ft_detm

from vproblems import make_problem, quadrotor, table3

TOL = 1e-5


def c_of(report, channel="ch0"):
    return [f for f in report.findings if f.id.startswith(f"C3[{channel}]")]


def test_table3_bounds_corrected():
    rep = check(table3(rho=1.0))
    ch = rep.bounds["channels"][0]
    assert ch["a1"] == pytest.approx(8.70551, abs=TOL)
    assert ch["a2"] == pytest.approx(6.0, abs=TOL)
    assert rep.bounds["T_L1"] == pytest.approx(1.407683, abs=TOL)
    assert rep.bounds["T_star"] == pytest.approx(1.08672, abs=TOL)
    assert rep.bounds["T_phi"] == pytest.approx(1.56409, abs=TOL)
    assert rep.bounds["stacked"]["T_L1"] == pytest.approx(1.53159, abs=TOL)  # N = 4
    assert rep.bounds["stacked"]["T_star"] == pytest.approx(1.16472, abs=TOL)
    assert rep.ok


def test_table3_phi_half():
    assert check(table3(rho=1.0), phi=0.5).bounds["T_phi"] == pytest.approx(2.815365, abs=TOL)


def test_table3_paper_mode_and_remark3():
    rep = check(table3(), mode="paper")
    assert rep.bounds["a1"] == pytest.approx(8.70551, abs=TOL)
    assert rep.bounds["a2"] == pytest.approx(6.89219, abs=TOL)
    assert rep.bounds["T_L1"] == pytest.approx(1.29981, abs=TOL)
    f38, f39, feta = rep["D3[ch0].38"], rep["D3.39"], rep["D3[ch0].eta"]
    assert f38.value - f38.margin == pytest.approx(0.68, abs=TOL) and f38.margin == pytest.approx(3.32, abs=TOL)
    assert f39.value - f39.margin == pytest.approx(1.1, abs=TOL) and f39.margin == pytest.approx(0.9, abs=TOL)
    assert feta.margin == pytest.approx(3.7, abs=TOL)
    assert rep.ok


@pytest.mark.parametrize("coupling,rho,kind,c,margins", [
    ("paper", 1.0, "dynamic", (0.5, 1.65), (3.5, 2.35)),
    ("paper", None, "dynamic", (0.5, 1.5477), (3.5, 2.4523)),
    ("standard", 1.0, "dynamic", (0.0, 1.15), (4.0, 2.85)),
    ("paper", None, "periodic", (0.5, 1.0), (3.5, 3.0)),
])
def test_corrected_linear_costs(coupling, rho, kind, c, margins):
    prob = make_problem(controller=ControllerSettings(k1=(5.0,), k2=(3.0,), k3=(4.0,), coupling=coupling), trigger=TriggerSettings(kind=kind, rho=rho))
    rep = check(prob)
    fs = c_of(rep)
    assert [f.value - f.margin for f in fs] == pytest.approx(list(c), abs=1e-4)
    assert [f.margin for f in fs] == pytest.approx(list(margins), abs=1e-4)
    assert rep.bounds["rho_source"] == ("given" if rho else "sqrt(eta)")


def test_observer_windows_and_paper_formula():
    l = (8.0, 5.0, 10.0, 6.0)
    assert theorem1_window(l, 0.6, 1.4) == pytest.approx((0.633938, 1.746928), abs=1e-6)
    assert positivity_window(l, 0.6, 1.4) == pytest.approx((0.278855, 3.238172), abs=1e-6)
    # errata R7 table of T_obs^pap(D_bar) (corrected exponents, NOT a bound)
    for dbar, t in ((0.3, 35.80), (0.634, 4.969), (1.0, 4.286), (1.5, 4.570), (1.747, 4.985), (3.0, 23.92)):
        assert paper_observer_time(l, 0.8, 0.6, 1.2, 1.4, dbar) == pytest.approx(t, rel=2e-3)
    # literal p1 = 1.3: negative "time" for D_bar >= 0.7 (errata B1)
    assert paper_observer_time(l, 0.8, 0.6, 1.2, 1.4, 1.0, literal=True) < 0


def test_observer_window_in_report_and_paper_o6_fails():
    prob = table3()
    prob = prob.replace(observer=ObserverSettings(disturbance_bound=1.0))
    rep = check(prob, mode="paper")
    assert rep["O4"].status == "pass" and rep["O6"].status == "fail"
    assert not rep.ok  # Eq. (12) as printed returns a negative time
    corr = check(prob)
    assert corr["O5"].status == "uncertified" and corr.bounds["T_obs"] is None
    assert corr.bounds["observer_window"] == pytest.approx([0.633938, 1.746928], abs=1e-6)


def test_quadrotor_fails_paper_conditions():
    rep = check(quadrotor(), mode="paper")
    assert rep["D3[ch0].eta"].margin == pytest.approx(-0.5, abs=TOL)
    assert rep["D3[ch0].38"].margin == pytest.approx(-4.0, abs=TOL)
    assert rep["D3.39"].margin == pytest.approx(-0.5, abs=TOL)
    assert rep.bounds["T_L1"] == pytest.approx(2.166, abs=5e-4)
    assert not rep.ok


def test_quadrotor_corrected_absorption():
    rep = check(quadrotor("paper", rho=1.0))
    f = rep["C3[ch0].2"]
    assert f.value - 0.5 == pytest.approx(2.0) and f.status == "pass"  # deficit 0.5 absorbed
    ch = rep.bounds["channels"][0]
    assert ch["k1_tilde"] == pytest.approx([3.0, 2.5]) and ch["k2_tilde"] == pytest.approx([1.8, 1.3])
    assert ch["a1"] == pytest.approx(4.3528, abs=1e-4) and ch["a2"] == pytest.approx(2.6, abs=1e-9)
    assert rep.bounds["T_L1"] == pytest.approx(3.0718, abs=1e-4)
    assert rep.bounds["T_star"] == pytest.approx(2.3346, abs=1e-4)
    assert rep.bounds["stacked"]["T_L1"] == pytest.approx(3.544, abs=1e-3)  # N = 6
    assert check(quadrotor("paper", rho=None)).bounds["T_L1"] == pytest.approx(2.6319, abs=1e-4)
    std = check(quadrotor("standard", rho=1.0))
    assert std["C3[ch0].2"].margin == 0.0 and std["C3[ch0].2"].status == "pass"  # borderline: >= passes
    assert std.bounds["T_L1"] == pytest.approx(2.3461, abs=1e-4) and std.bounds["T_star"] == pytest.approx(1.8112, abs=1e-4)


def test_unabsorbable_deficit_fails():
    prob = make_problem(controller=ControllerSettings(k1=(0.5,), k2=(0.5,), k3=(0.1,), coupling="paper"), trigger=TriggerSettings(rho=1.0))
    rep = check(prob)
    assert rep["C3[ch0].2"].status == "fail" and not rep.ok and rep.bounds["T_L1"] is None


@pytest.mark.parametrize("mu12,A1,A2,TL1,Ts", [(10.0, 8.7055, 5.2233, 1.5316, None), (2.0, 1.7411, 2.000, 5.3717, 4.2088)])
def test_ft_detm_constants(mu12, A1, A2, TL1, Ts):
    a1, a2 = 8.705505632961241, 6.0
    assert ft_detm(a1, a2, 0.8, 1.2, 1.0, mu12, mu12) == pytest.approx((A1, A2), abs=1e-4)
    rep = check(table3(kind="fixed_time", mu1=mu12, mu2=mu12, rho=1.0))
    assert rep.bounds["T_L1"] == pytest.approx(TL1, abs=1e-4)
    if Ts is not None:
        assert rep.bounds["T_star"] == pytest.approx(Ts, abs=1e-4)


def test_theta_step_bounds_and_euler_bands():
    rep = check(table3())
    d5 = rep["D5"]
    assert d5.value + d5.margin == pytest.approx(0.4762, abs=1e-4)
    assert "1.52226" in d5.message  # exact discretisation bound ln(1 + mu/sigma)/mu
    quad = check(quadrotor())
    assert quad["D5"].value + quad["D5"].margin == pytest.approx(0.2857, abs=1e-4)
    assert rep["S1.chatter"].status == "pass"
    coarse = check(dataclasses.replace(table3(), simulation=dataclasses.replace(table3().simulation, sample_time=0.5)))
    assert coarse["D5"].status == "fail" and not coarse.ok
