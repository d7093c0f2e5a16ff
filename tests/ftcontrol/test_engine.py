"""The sample-step engine on a hand-written double-integrator loop (no derivation involved).

Expected values come from the trigger definitions (periodic = every tick), from
the errata's positivity argument (Girard theta >= 0), from the delay's definition
(applied[j] = transmitted[j - d]), from the FTDO's convergence for constant D, and
from an independent NumPy implementation of the same tick (`reference_stepper`).
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from ftcontrol.simulation.reference_stepper import simulate_reference
from ftcontrol.simulation.runner import Engine, first_fault
from symbolic.problem.settings import TriggerSettings

from loops import double_integrator_loop, double_integrator_numeric

N = 3000  # 3 s at 1 ms


def run(model, samples=N, compiled=False):
    return Engine(model, samples, compiled=compiled).run()


def test_periodic_transmits_every_sample():
    rec = run(double_integrator_loop(TriggerSettings(kind="periodic")))
    assert int(rec["event"].sum()) == N


def test_static_with_vanishing_eta_transmits_every_sample():
    rec = run(double_integrator_loop(TriggerSettings(kind="static", eta=1e-14, m=0.0)))
    assert int(rec["event"].sum()) == N


def test_static_with_large_threshold_transmits_rarely():
    # Over 0.2 s |u*| stays below 1e4, so m = 1e12 >> eps^2: only the forced
    # first transmission happens, and the input is held at u*(0).
    rec = run(double_integrator_loop(TriggerSettings(kind="static", eta=0.3, m=1e12)), 200)
    assert np.abs(rec["u_star"]).max() < 1e4
    assert int(rec["event"].sum()) == 1 and rec["event"][0, 0] == 1
    np.testing.assert_array_equal(rec["u"][0], rec["u_star"][0, 0])


def test_girard_theta_stays_nonnegative_without_projection():
    model = double_integrator_loop(TriggerSettings(kind="dynamic", sign="girard", projection=False))
    rec = run(model, 10000)
    assert rec["theta"].min() >= 0.0
    assert 0 < rec["event"].sum() < 10000


def test_paper_sign_theta_goes_negative_and_projection_prevents_it():
    # Errata D1: under the literal Eq. (28) theta is driven below zero right after events.
    rec = run(double_integrator_loop(TriggerSettings(kind="dynamic", sign="paper")), 10000)
    assert rec["theta"].min() < -1e-3
    rec_p = run(double_integrator_loop(TriggerSettings(kind="dynamic", sign="paper", projection=True)), 10000)
    assert rec_p["theta"].min() >= 0.0
    assert rec_p["clipped"].sum() > 0


@pytest.mark.parametrize("d", [1, 3])
def test_delay_shifts_the_applied_input_by_exactly_d_samples(d):
    rec = run(double_integrator_loop(TriggerSettings(kind="dynamic"), delay=d))
    # The transmitted command at tick j is u* at the last event <= j.
    ev = rec["event"][0] > 0.5
    last = np.maximum.accumulate(np.where(ev, np.arange(N), -1))
    sent = rec["u_star"][0, last]
    applied = rec["u"][0]
    np.testing.assert_array_equal(applied[:d], 0.0)  # nothing has arrived yet
    np.testing.assert_array_equal(applied[d:], sent[:-d])


def test_delay_zero_applies_the_transmitted_command_immediately():
    rec = run(double_integrator_loop(TriggerSettings(kind="periodic")))
    np.testing.assert_array_equal(rec["u"], rec["u_star"])


def test_saturation_clips_the_applied_input():
    rec = run(double_integrator_loop(TriggerSettings(kind="periodic"), saturation=(2.0,)))
    assert np.abs(rec["u"]).max() == pytest.approx(2.0)
    assert np.abs(rec["u_star"]).max() > 2.0


def test_ftdo_converges_for_a_constant_disturbance():
    D = 0.7
    rec = run(double_integrator_loop(TriggerSettings(kind="periodic"), D=D), 6000)
    err = np.abs(rec["dhat"][0] - D)
    assert err[0] == pytest.approx(D)  # Dhat(0) = 0
    assert err[3000:].max() < 1e-4  # converged by t = 3 s and stays
    np.testing.assert_allclose(rec["D"][0], D)


def test_vector_scope_on_one_channel_equals_channel_scope():
    a = run(double_integrator_loop(TriggerSettings(scope="vector")))
    b = run(double_integrator_loop(TriggerSettings(scope="channel")))
    np.testing.assert_array_equal(a["event"], b["event"])


def test_dwell_time_bounds_inter_event_times_from_below():
    dwell = 0.005
    rec = run(double_integrator_loop(TriggerSettings(kind="static", eta=1e-14, dwell=dwell)))
    k = np.flatnonzero(rec["event"][0] > 0.5)
    assert np.diff(k).min() == 5


CASES = {
    "girard": TriggerSettings(),
    "paper": TriggerSettings(sign="paper"),
    "paper-proj": TriggerSettings(sign="paper", projection=True),
    "ft-detm": TriggerSettings(kind="fixed_time", mu1=2.0, mu2=2.0, m=1e-4),
    "static-dwell": TriggerSettings(kind="static", dwell=0.004, m=1e-5),
    "periodic": TriggerSettings(kind="periodic"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_engine_matches_the_numpy_stepper(name):
    kw = dict(delay=2, saturation=(8.0,), dist_freq=3.0) if name in ("paper", "static-dwell") else dict(dist_freq=3.0)
    model = double_integrator_loop(CASES[name], **kw)
    rec = run(model, 1500)
    ref = simulate_reference(double_integrator_numeric(model, dist_freq=3.0), model.x0, 1500)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)


def test_compiled_engine_matches_the_numpy_stepper_over_a_full_run():
    model = double_integrator_loop(TriggerSettings(), dist_freq=3.0)
    rec = run(model, 10000, compiled=True)
    ref = simulate_reference(double_integrator_numeric(model, dist_freq=3.0), model.x0, 10000)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    assert 0 < rec["event"].sum() < 10000


def test_batch_map_equals_single_runs():
    model = double_integrator_loop(TriggerSettings())
    eng = Engine(model, 1000, compiled=False)
    x0s = np.array([[-1.5, 0.0], [0.5, 1.0], [2.0, -1.0]])
    batch = eng.run_batch(x0s)
    for x0, rec in zip(x0s, batch):
        single = eng.run(x0)
        for key in single:
            np.testing.assert_array_equal(rec[key], single[key])


def _with_rhs(model, expr_fn):
    t = ca.SX.sym("t"); x = ca.SX.sym("x", 2); u = ca.SX.sym("u", 1); d = ca.SX.sym("d", 1); p = ca.SX.sym("p", 0)
    return dataclasses.replace(model, rhs=ca.Function("rhs", [t, x, u, d, p], [expr_fn(t, x, u, d)]))


def test_finite_escape_is_flagged_and_state_is_frozen():
    # x1' = x1^2 + x2 with x1(0) = 2 escapes near t = 0.5 whatever the input does.
    model = _with_rhs(double_integrator_loop(TriggerSettings(kind="periodic"), x0=(2.0, 0.0), saturation=(1.0,), bound=1e3),
                      lambda t, x, u, d: ca.vertcat(x[0] ** 2 + x[1], u + d))
    rec = run(model, 2000)
    j, code = first_fault(rec)
    assert code == 4 and 0.3 < j * 1e-3 < 0.6
    assert np.all(np.abs(rec["x"][:, : j + 1]) <= 1e3)
    # after the fault the state is frozen (no NaN, no growth)
    np.testing.assert_array_equal(rec["x"][:, j + 1 :], np.repeat(rec["x"][:, [j + 1]], 2000 - j - 1, axis=1))


def test_nan_disturbance_is_flagged_with_its_own_code():
    model = double_integrator_loop(TriggerSettings(kind="periodic"))
    t = ca.SX.sym("t"); x = ca.SX.sym("x", 2)
    model = dataclasses.replace(model, disturbance=ca.Function("dist", [t, x], [ca.sqrt(0.5 - t)]))  # NaN for t > 0.5
    rec = run(model, 1000)
    j, code = first_fault(rec)
    assert code == 1 and j == 500  # the sample [0.5, 0.501] evaluates sqrt of a negative number


def test_nan_command_is_not_hidden_by_saturation():
    from ftcontrol.simulation.actuator import saturate

    u = ca.SX.sym("u", 3)
    f = ca.Function("f", [u], [saturate(u, (1.0, 1.0, 1.0))])
    out = np.asarray(f([np.nan, 5.0, -np.inf])).reshape(-1)
    assert np.isnan(out[0]) and out[1] == 1.0 and out[2] == -np.inf
    # plain fmin/fmax would have hidden the NaN (the hazard this guards against)
    g = ca.Function("g", [u], [ca.fmin(ca.fmax(u, -1), 1)])
    assert not np.isnan(np.asarray(g([np.nan, 0, 0]))[0, 0])


def test_cache_directory_is_private_or_refused(tmp_path, monkeypatch):
    from ftcontrol.simulation.cache import cache_directory

    private = tmp_path / "cache"
    monkeypatch.setenv("FTCONTROL_CACHE_DIR", str(private))
    assert cache_directory() == private and (private.stat().st_mode & 0o777) == 0o700
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("FTCONTROL_CACHE_DIR", str(shared))
    assert cache_directory() is None  # a group/world-accessible directory is never trusted


def test_compiled_run_writes_nothing_in_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("FTCONTROL_CACHE_DIR", str(tmp_path / ".." / f"{tmp_path.name}-cache"))
    model = double_integrator_loop(TriggerSettings(), dist_freq=2.0)
    compiled = Engine(model, 500, compiled=True).run()
    vm = Engine(model, 500, compiled=False).run()
    for key in vm:
        np.testing.assert_allclose(compiled[key], vm[key], rtol=0, atol=1e-12)
    assert list(tmp_path.iterdir()) == []
