"""trigger.kind = "integral": engine equals its NumPy twin, a closed-form event time, fewer events, its conditions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ftcontrol import simulate
from ftcontrol.simulation.api import engine_for
from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
from ftcontrol.simulation.runner import Engine
from ftcontrol.triggers import REGISTRY, rule_for
from symbolic.problem.file import load_problem, loads_problem
from symbolic.problem.settings import TRIGGER_KINDS, TriggerSettings
from verification import check

from loops import double_integrator_loop, double_integrator_numeric

INTEGRAL = TriggerSettings(kind="integral", eta=0.3, m=1e-4)


@pytest.mark.parametrize("compiled", [False, True])
def test_engine_equals_the_numpy_twin(compiled):
    model = double_integrator_loop(INTEGRAL, dist_freq=3.0, delay=2, saturation=(8.0,))
    rec = Engine(model, 3000, compiled=compiled).run()
    ref = simulate_reference(double_integrator_numeric(model, dist_freq=3.0), model.x0, 3000)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    assert 10 < rec["event"].sum() < 3000


def test_engine_equals_the_numpy_twin_on_the_manipulator_from_a_problem_file():
    problem = load_problem("manipulator")
    problem = problem.replace(trigger=TriggerSettings(kind="integral", eta=problem.trigger.eta, m=1e-3, dwell=0.002, scope="vector"),
                              simulation=problem.simulation.__class__(**{**problem.simulation.__dict__, "duration": 0.3}))
    eng = engine_for(problem, "proposed", "physical")
    rec = eng.run()
    ref = simulate_reference(from_loop_model(eng.model), eng.model.x0, eng.samples, p=eng.model.p0)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    events = np.flatnonzero(rec["event"][0] > 0.5)
    assert np.array_equal(rec["event"][0], rec["event"][1]) and np.diff(events).min() >= 2  # vector scope, dwell


RAMP = """
[plant]
name = "ramp"
states = ["x1"]
input = "u"
f = ["0"]
[reference]
y = "{half_a}*t**2"
[controller]
k1 = 0.0
k2 = 0.0
k3 = 0.0
[observer]
enabled = false
[trigger]
kind = "integral"
eta = 0.0
m = {m}
[simulation]
duration = 0.3
sample_time = {dt}
x0 = [0.0]
"""


@pytest.mark.parametrize("a,m,dt", [(2.0, 1e-4, 1e-3), (2.0, 1e-4, 1e-4), (5.0, 4e-3, 5e-4)])
def test_first_event_time_of_a_ramping_error_is_known_in_closed_form(a, m, dt):
    """Zero gains and no observer: u* = dy_r/dt = a t, so after an event at t_k the held
    command is a t_k and eps(t) = -a (t - t_k). With eta = 0 the integral since the event is
    a^2 tau^3 / 3 - m tau: continuous first event at tau* = sqrt(3 m) / a. On the grid
    (rectangles with the post-reset error, eps = 0 at the event) the test after J samples is
    dt (a^2 dt^2 (J-1) J (2J-1)/6 - m J) > 0: every gap is the smallest J with
    a^2 dt^2 (J-1)(2J-1) > 6 m, and J dt tends to tau* as dt -> 0."""
    res = simulate(loads_problem(RAMP.format(half_a=a / 2, m=m, dt=dt)), verify=False)
    assert res.status == "ok"
    gaps = np.diff(np.flatnonzero(res.events[0]))
    J = next(j for j in range(1, 10**6) if a * a * dt * dt * (j - 1) * (2 * j - 1) > 6 * m)
    assert len(gaps) >= 5 and set(gaps.tolist()) == {J}
    tau = math.sqrt(3 * m) / a
    assert abs(J * dt - tau) <= 2 * dt
    # The static trigger (eps^2 > m) would transmit after sqrt(m)/a: sqrt(3) times as often.
    static = simulate(loads_problem(RAMP.format(half_a=a / 2, m=m, dt=dt)), verify=False, **{"trigger.kind": "static"})
    assert static.metrics()["events"] > 1.5 * res.metrics()["events"]


def test_transmits_fewer_events_than_periodic_and_static_and_tracks():
    problem = load_problem("manipulator")
    kw = dict(duration=4.0, verify=False)
    periodic = simulate(problem, **{"trigger.kind": "periodic"}, **kw).metrics()
    static = simulate(problem, **{"trigger.kind": "static"}, **kw).metrics()
    integral = simulate(problem, **{"trigger.kind": "integral"}, **kw).metrics()
    assert integral["status"] == "ok"
    assert integral["events"] < static["events"] < periodic["events"]
    # Tracking: the steady-state RMS error stays within the band the other controllers meet.
    assert max(integral["rms_error_after"]) < 0.02
    assert max(integral["rms_error_after"]) < 5 * max(periodic["rms_error_after"]) + 1e-3


def test_check_reports_what_is_and_is_not_proven():
    problem = load_problem("manipulator")
    rep = check(problem.replace(trigger=TriggerSettings(kind="integral", eta=0.3, m=1e-3)))
    ids = {f.id for f in rep.findings}
    assert {"D1.eta", "D1.m", "D1.dwell", "D4", "D7"} <= ids
    assert not ids & {"D1.sigma", "D1.mu", "D2", "D6"} and not any(i.startswith("D3") for i in ids)
    assert rep["D7"].status == "conditional" and "only on average" in rep["D7"].message
    assert rep.verdict != "certified"  # the settling bound is not shown for this trigger


def test_the_registry_and_the_declarations_agree():
    kinds = {rule.kind for rule in REGISTRY.values()}
    assert kinds == set(TRIGGER_KINDS)
    for rule in REGISTRY.values():
        assert rule_for(TriggerSettings(kind=rule.kind, sign=rule.sign or "girard")) is rule
    assert rule_for(TriggerSettings(kind="dynamic", sign="paper")).key == "dynamic/paper"
