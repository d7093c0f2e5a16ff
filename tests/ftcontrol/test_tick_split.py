"""The engine's sample step, composed of `controller_tick` and `plant_step`, equals the v0.1.0 tick.

The oracle is the hand-written one-function tick of v0.1.0 (`legacy_tick`); both
are run on the CasADi VM over whole runs and their records must agree bit for bit
(single and two-channel loops, delay, saturation, dwell, vector scope, both hold
modes). The public accessors are checked against their documented signatures.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from ftcontrol.simulation import controller_tick, plant_step
from ftcontrol.simulation.api import build_loop
from ftcontrol.simulation.runner import build_run, initial_state
from ftcontrol.simulation.runtime import gain_names, gain_values
from ftcontrol.simulation.tick import CONTROLLER_TICK_INPUTS, CONTROLLER_TICK_OUTPUTS, build_step
from symbolic.problem.file import load_problem
from symbolic.problem.settings import TriggerSettings

from legacy_tick import legacy_build_step, legacy_state
from loops import double_integrator_loop


def _records(model, samples):
    z0 = initial_state(model)
    new = np.asarray(build_run(build_step(model), samples, z0.size)(z0))
    z0_old = legacy_state(z0, model)
    old = np.asarray(build_run(legacy_build_step(model), samples, z0_old.size)(z0_old))
    return new, old


DI_CASES = {
    "dynamic": dict(trigger=TriggerSettings(), dist_freq=3.0),
    "paper-delay-sat": dict(trigger=TriggerSettings(sign="paper", projection=True), delay=2, saturation=(8.0,), dist_freq=3.0),
    "ft-detm": dict(trigger=TriggerSettings(kind="fixed_time", mu1=2.0, mu2=2.0, m=1e-4)),
    "static-dwell-delay1": dict(trigger=TriggerSettings(kind="static", dwell=0.004, m=1e-5), delay=1),
    "periodic": dict(trigger=TriggerSettings(kind="periodic"), saturation=(2.0,)),
}


@pytest.mark.parametrize("name", sorted(DI_CASES))
def test_composed_step_equals_the_one_function_tick(name):
    new, old = _records(double_integrator_loop(**DI_CASES[name]), 1500)
    np.testing.assert_array_equal(new, old)


@pytest.fixture(scope="module")
def manipulator():
    return load_problem("manipulator")


@pytest.mark.parametrize("hold", ["physical", "channel"])
def test_composed_step_equals_the_one_function_tick_on_two_channels(manipulator, hold):
    sim = dataclasses.replace(manipulator.simulation, delay=0.002)
    trig = dataclasses.replace(manipulator.trigger, scope="vector", dwell=0.003)
    model = build_loop(manipulator.replace(simulation=sim, trigger=trig), "proposed", hold)
    new, old = _records(model, 400)
    assert np.isfinite(new).all()
    np.testing.assert_array_equal(new, old)


def test_controller_tick_has_the_documented_signature_and_state(manipulator):
    fn = controller_tick(manipulator)
    assert fn.name() == "controller_tick"
    assert fn.name_in() == [n for n, _ in CONTROLLER_TICK_INPUTS]
    assert fn.name_out() == [n for n, _ in CONTROLLER_TICK_OUTPUTS]
    model = build_loop(manipulator)
    m, nx, nu = model.m, model.nx, model.nu
    sizes_in = dict(zip(fn.name_in(), (fn.size1_in(k) for k in range(fn.n_in()))))
    assert sizes_in == {"j": 1, "x": nx, "xi": m, "dhat": m, "theta": m, "v_held": m, "u_cmd": nu, "k_last": m,
                        "c": model.nc, "started": 1, "arrived": 0, "gains": 0}
    # Every state input has a *_next output of the same size: the state is closed.
    for k, name in enumerate(fn.name_in()):
        if name + "_next" in fn.name_out():
            assert fn.size1_out(fn.index_out(name + "_next")) == fn.size1_in(k), name
    # With runtime gains the same tick reads them from its `gains` input.
    rt = controller_tick(manipulator, runtime_gains=True)
    assert rt.size1_in(rt.index_in("gains")) == len(gain_names(model)) == 10
    rng = np.random.default_rng(3)
    args = {n: rng.normal(size=fn.size1_in(n)) for n in fn.name_in() if n != "gains"}
    args.update(j=5.0, started=1.0, k_last=np.zeros(m))
    lit, run = fn.call({**args, "gains": ca.DM(0, 1)}), rt.call({**args, "gains": gain_values(model)})
    for name in fn.name_out():
        np.testing.assert_array_equal(np.asarray(lit[name]), np.asarray(run[name]), err_msg=name)
    # It is code-generable on its own: no free symbols, one self-contained C function.
    assert not fn.has_free()
    gen = ca.CodeGenerator("ct.c")
    gen.add(fn)
    assert "int controller_tick(" in gen.dump()


def test_plant_step_integrates_a_double_integrator_exactly():
    # x'' = u + d with u and d constant over the sample: RK4 is exact for a polynomial of degree 2.
    model = double_integrator_loop(TriggerSettings(kind="periodic"), D=0.0, dist_freq=0.0)
    step = plant_step(model)
    dt = model.sample_time
    x_next, fifo, u_app, D, fault = step(3, [1.0, -2.0], ca.DM.zeros(0), [4.0], ca.DM.zeros(0))
    np.testing.assert_allclose(np.asarray(x_next).ravel(), [1.0 - 2.0 * dt + 0.5 * 4.0 * dt**2, -2.0 + 4.0 * dt], rtol=0, atol=1e-15)
    assert float(u_app) == 4.0 and float(fault) == 0.0
