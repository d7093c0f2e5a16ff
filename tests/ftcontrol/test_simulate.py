"""`simulate()` on problems: the paper's manipulator, a double integrator, bad input and faults."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ftcontrol.controllers import CONTROLLERS
from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
from ftcontrol.simulation import engine_for, simulate
from symbolic.errors import InputError
from symbolic.models import thrust_and_tilt
from symbolic.problem.file import load_problem, loads_problem
from symbolic.problem.settings import TriggerSettings

DI = """
[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[simulation]
duration = {duration}
sample_time = {dt}
x0 = [-1.5, 0.0]
disturbance = "{dist}"
{extra}
"""


def di_problem(duration=2.0, dt=0.001, dist="0.5*sin(3*t) + 0.2*cos(5*t)", extra=""):
    return loads_problem(DI.format(duration=duration, dt=dt, dist=dist, extra=extra), source="di.toml")


@pytest.fixture(scope="module")
def manipulator():
    return load_problem("manipulator")


def test_manipulator_dynamic_fewer_events_than_static_fewer_than_periodic(manipulator):
    """Measured (Table 3, Girard sign, 10 s, 1 kHz, RK4x4, +-30 N m): 4123 < 5866 < 10000."""
    counts = {c: simulate(manipulator, c).metrics()["events"] for c in ("proposed", "set-ft", "ft-cont")}
    assert counts["proposed"] < counts["set-ft"] < counts["ft-cont"] == 10000
    res = simulate(manipulator, "proposed")
    assert res.status == "ok" and res.theta.min() >= 0.0


@pytest.mark.parametrize("hold", ["physical", "channel"])
def test_manipulator_engine_matches_numpy_stepper(manipulator, hold):
    # The stepper re-implements the tick in plain Python on the same component functions.
    problem = manipulator.replace(simulation=manipulator.simulation.__class__(**{**manipulator.simulation.__dict__, "duration": 0.3, "delay": 0.002}))
    eng = engine_for(problem, "proposed", hold)
    rec = eng.run()
    ref = simulate_reference(from_loop_model(eng.model), eng.model.x0, eng.samples, p=eng.model.p0)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    assert np.abs(rec["u"]).max() == pytest.approx(30.0)  # the saturation is active at the start


def test_every_controller_runs_and_tracks(manipulator):
    for name in CONTROLLERS:
        m = simulate(manipulator, name, duration=4.0).metrics()
        assert m["status"] == "ok", name
        assert max(m["rms_error_after"]) < 0.02, name


def test_sampled_ft_cont_approaches_the_continuous_loop():
    """Sampled FT-Cont vs python-control's input_output_response of the continuous loop.

    The sampled loop differs from the continuous one by the zero-order hold (a
    command error of at most |u*'| dt per sample) and by the Euler observer (O(dt)),
    so the state difference must be first order in dt: dividing dt by 4 must divide
    it by about 4 (measured 4.01 for q, 4.04 for q'). The absolute level is set by
    the initial transient, where |u*'| is largest: measured max |x - x_c| =
    (4.2e-3, 5.8e-2) at dt = 1 ms and (1.0e-3, 1.4e-2) at 0.25 ms, so 2e-3 on the
    position at 0.25 ms is a 2x margin. (The ODE solver's own error, rtol 1e-9, is
    negligible next to these.)
    """
    import control

    from ftcontrol.simulation.interop import ft_cont_nlsys

    T = 2.0
    errs = []
    for dt in (1e-3, 2.5e-4):
        problem = di_problem(duration=T, dt=dt)
        res = simulate(problem, "ft-cont")
        sys, x0 = ft_cont_nlsys(problem)
        resp = control.input_output_response(sys, res.time, X0=x0, solve_ivp_method="LSODA",
                                             solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-11, "max_step": 1e-3})
        assert resp.success
        errs.append(np.abs(np.asarray(resp.states)[:2] - res.states).max(axis=1))
    assert errs[1][0] < 2e-3
    ratio = errs[0] / errs[1]
    assert np.all((3.5 < ratio) & (ratio < 4.5)), ratio


def test_to_timeresponse_is_a_python_control_object(manipulator):
    import control

    res = simulate(manipulator, "proposed", duration=0.5)
    resp = res.to_timeresponse()
    assert isinstance(resp, control.TimeResponseData)
    np.testing.assert_array_equal(resp.states, res.states)
    assert resp.state_labels == ["q1", "q1d", "q2", "q2d"] and resp.success


def test_save_writes_npz_without_pickle_and_json(tmp_path, manipulator):
    res = simulate(manipulator, "proposed", duration=0.5, seed=7)
    npz, meta = res.save(tmp_path / "run")
    data = res.load_arrays(npz)
    np.testing.assert_array_equal(data["states"], res.states)
    info = json.loads(meta.read_text())
    assert info["seed"] == 7 and info["problem_hash"] == res.problem_hash and info["versions"]["casadi"]
    assert info["metrics"]["events"] == res.metrics()["events"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.npz"]  # no temp files left


def test_plot_writes_png(tmp_path):
    res = simulate(di_problem(duration=0.5), "proposed")
    fig = res.plot(tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 1000
    assert fig.axes[-1].get_xlabel() == "time t [s]"


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("value", [0.0, -1e-3, float("nan"), float("inf")])
def test_bad_sample_time(value):
    with pytest.raises(InputError, match=r"simulation\.sample_time: (must be > 0|(nan|inf) is not allowed for simulation\.sample_time; allowed: a finite number > 0)"):
        simulate(di_problem(), sample_time=value)


@pytest.mark.parametrize("value", [0.0, -2.0, float("nan"), float("inf")])
def test_bad_duration(value):
    with pytest.raises(InputError, match=r"simulation\.duration: (must be > 0|(nan|inf) is not allowed for simulation\.duration; allowed: a finite number > 0)"):
        simulate(di_problem(), duration=value)


def test_delay_not_a_whole_number_of_samples():
    with pytest.raises(InputError, match=r"simulation\.delay: 0\.0015 s is not a whole number of samples of 0\.001 s"):
        simulate(di_problem(), delay=0.0015)


def test_x0_of_wrong_length():
    with pytest.raises(InputError, match=r"simulation\.x0: needs (a list of )?2 numbers, one per physical state \(x1, x2\)"):
        simulate(di_problem(), x0=(1.0, 2.0, 3.0))


def test_unknown_controller_lists_allowed_names():
    with pytest.raises(InputError, match=r"controller: unknown controller 'pid'; allowed: proposed, ft-cont, finite-time, set-ft, smc-do"):
        simulate(di_problem(), "pid")


def test_unknown_override_is_named():
    with pytest.raises(InputError, match=r"durration: unknown override; allowed: .*duration"):
        simulate(di_problem(), durration=1.0)
    with pytest.raises(InputError, match=r"trigger\.etaa: unknown field of \[trigger\]"):
        simulate(di_problem(), **{"trigger.etaa": 0.1})


def test_dotted_override_changes_the_trigger():
    a = simulate(di_problem(duration=1.0), **{"trigger.kind": "periodic"})
    assert a.metrics()["events"] == a.metrics()["samples"] == 1000
    b = simulate(di_problem(duration=1.0), trigger=TriggerSettings(kind="static", eta=1e-14))
    assert b.metrics()["events"] == 1000


def test_disturbance_that_becomes_nan_has_a_clear_message():
    res = simulate(di_problem(duration=2.0, dist="log(1 - t)"))
    assert res.status == "non-finite"
    assert "simulation.disturbance: d[0] = 'log(1 - t)' became NaN or infinite" in res.message
    assert res.status_time == pytest.approx(0.999, abs=1.5e-3)
    assert res.time.size == 1000 and np.all(np.isfinite(res.states))  # partial data kept


def test_plant_that_blows_up_is_diverged_with_partial_data():
    problem = di_problem(duration=10.0, dist="1000*t", extra="saturation = 1.0\ndivergence_bound = 50.0")
    res = simulate(problem)
    assert res.status == "diverged" and "divergence_bound = 50" in res.message
    assert 0.1 < res.status_time < 1.0
    assert res.time.size == round(res.status_time / 1e-3)
    assert np.abs(res.states).max() <= 50.0
    assert res.metrics()["status"] == "diverged"


def test_package_level_simulate_stays_callable():
    # The function lives in ftcontrol.simulation, so importing that submodule must not
    # shadow the lazily exported name ftcontrol.simulate.
    import ftcontrol
    import ftcontrol.simulation  # noqa: F401

    assert ftcontrol.simulate(di_problem(duration=0.1)).status == "ok"


def test_quadrotor_thrust_and_tilt_limits_and_event_ordering():
    problem = load_problem("quadrotor")
    prop = simulate(problem, "proposed", duration=3.0)
    static = simulate(problem, "set-ft", duration=3.0)
    assert prop.status == static.status == "ok"
    assert prop.metrics()["events"] < static.metrics()["events"] < 3000
    # Section 6.4: thrust <= 35 N and tilt commands within +-0.4 rad, and both limits
    # are really active at the start (the law asks for more).
    thrust, phi, theta = thrust_and_tilt(prop.inputs.T)
    assert thrust.max() <= 35.0 + 1e-9 and max(np.abs(phi).max(), np.abs(theta).max()) <= 0.4 + 1e-12
    assert thrust.max() == pytest.approx(35.0) and np.abs(phi).max() == pytest.approx(0.4)


def test_thrust_tilt_saturation_matches_the_numpy_stepper():
    # Independent NumPy implementation of the same limit (reference_stepper._saturate).
    problem = load_problem("quadrotor")
    problem = problem.replace(simulation=dataclasses.replace(problem.simulation, duration=0.3))
    eng = engine_for(problem, "proposed", "physical")
    rec = eng.run()
    ref = simulate_reference(from_loop_model(eng.model), eng.model.x0, eng.samples, p=eng.model.p0)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)


def test_to_nlsys_linearises_the_double_integrator_exactly():
    import control

    from ftcontrol.simulation.interop import to_nlsys

    sys = to_nlsys(di_problem().plant)
    lin = control.linearize(sys, [0.3, -0.2], [0.0, 0.0])
    np.testing.assert_allclose(lin.A, [[0, 1], [0, 0]], atol=1e-9)
    np.testing.assert_allclose(lin.B, [[0, 0], [1, 1]], atol=1e-9)  # inputs u, d
    np.testing.assert_allclose(sys.dynamics(0.0, [1.0, 2.0], [3.0, 0.5]), [2.0, 3.5])


def test_save_keeps_other_suffixes_apart(tmp_path):
    res = simulate(di_problem(duration=0.2))
    a = res.save(tmp_path / "run.v1")
    b = res.save(tmp_path / "run.v2.npz")
    assert [p.name for p in a] == ["run.v1.npz", "run.v1.json"] and [p.name for p in b] == ["run.v2.npz", "run.v2.json"]
    np.testing.assert_array_equal(res.load_arrays(tmp_path / "run.v1")["states"], res.states)
    np.testing.assert_array_equal(res.load_arrays(tmp_path / "run.v2.json")["states"], res.states)


@pytest.mark.parametrize(
    "override, field",
    [
        ({"trigger.sign": "bogus"}, r"trigger\.sign: 'bogus' is not allowed"),
        ({"trigger.eta": "abc"}, r"trigger\.eta: expected a number"),
        ({"settle_band": -1.0}, r"simulation\.settle_band: must be > 0"),
        ({"metrics_from": float("nan")}, r"simulation\.metrics_from: nan is not allowed for simulation\.metrics_from; allowed: a finite number >= 0"),
        ({"disturbance": "foo(t)"}, r"simulation\.disturbance: calling 'foo' is not allowed"),
        ({"duration": 1e5}, r"simulation\.duration: .* samples; at most 1e\+07"),
    ],
)
def test_overrides_are_validated_like_a_problem_file(override, field):
    with pytest.raises(InputError, match=field):
        simulate(di_problem(), **override)


def test_a_disturbance_override_is_the_one_simulated():
    # A constant D = 2 on a double integrator: the true lumped disturbance recorded by
    # the engine must be that constant, not the problem file's original disturbance.
    res = simulate(di_problem(duration=0.2), disturbance="2.0", x0=np.array([0.1, 0.0]))
    np.testing.assert_allclose(res.disturbance, 2.0)
    assert res.states[0, 0] == pytest.approx(0.1)


def test_a_run_stopped_by_a_fault_has_no_settling_time():
    res = simulate(di_problem(duration=2.0), disturbance="1/(1 - t)")  # NaN/inf at t = 1 s
    assert res.status != "ok"
    assert res.metrics()["settling_time"] is None


def test_vector_scope_on_two_channels_matches_the_stepper_and_transmits_together(manipulator):
    # With scope = "vector" any channel's event sends every channel: the event rows must
    # be identical, and the compiled engine must still equal the NumPy stepper.
    trig = dataclasses.replace(manipulator.trigger, scope="vector", dwell=0.003)
    problem = manipulator.replace(trigger=trig, simulation=dataclasses.replace(manipulator.simulation, duration=0.3))
    eng = engine_for(problem, "proposed", "physical")
    rec = eng.run()
    ref = simulate_reference(from_loop_model(eng.model), eng.model.x0, eng.samples, p=eng.model.p0)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    res = simulate(problem, "proposed")
    np.testing.assert_array_equal(res.events[0], res.events[1])
    gaps = np.diff(np.flatnonzero(res.events[0]))
    assert gaps.min() >= 3  # the 3 ms dwell
