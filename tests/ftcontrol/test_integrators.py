"""The plant-integrator registry: each method's order, and the engine against its NumPy twin.

Orders are measured, not assumed: on the harmonic oscillator ``x'' = -x`` (exact
solution ``cos t``) halving the step must divide the error by ``2**order``, and in
the closed loop the plant state of ``euler``/``heun`` must approach the ``rk4`` state
at that rate as ``simulation.substeps`` grows. A wrong tableau entry breaks both.
"""
from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from ftcontrol.simulation.integrators import INTEGRATORS, get_integrator
from ftcontrol.simulation.reference_stepper import simulate_reference
from ftcontrol.simulation.runner import Engine
from symbolic.problem.settings import TriggerSettings

from loops import double_integrator_loop, double_integrator_numeric

ORDERS = {"euler": 1, "heun": 2, "rk4": 4}


def test_the_registry_holds_the_documented_methods():
    assert set(INTEGRATORS) == set(ORDERS)
    for name, method in INTEGRATORS.items():
        assert method.name == name and method.order == ORDERS[name]
        # consistency of the tableau: sum b_i = 1, row sums of A = c_i
        assert sum(method.weights) == pytest.approx(method.divisor)
        for c, row in zip(method.nodes, method.coupling):
            assert sum(a for _, a in row) == pytest.approx(c)


def test_an_unknown_integrator_is_refused_with_the_choices():
    with pytest.raises(ValueError, match=r"simulation.integrator.*'rk5'.*allowed: rk4, heun, euler"):
        get_integrator("rk5")


def _oscillator_error(method, h, evaluate):
    f = lambda t, x: (np.array([x[1], -x[0]]) if evaluate == "numpy" else ca.vertcat(x[1], -x[0]))  # noqa: E731
    steps = int(round(1.0 / h))
    if evaluate == "numpy":
        x = np.array([1.0, 0.0])
        for k in range(steps):
            x = method.numpy_step(f, k * h, x, h)
    else:
        t, xs = ca.SX.sym("t"), ca.SX.sym("x", 2)
        step = ca.Function("s", [t, xs], [method.casadi_step(f, t, xs, h)])
        x = ca.DM([1.0, 0.0])
        for k in range(steps):
            x = step(k * h, x)
        x = np.asarray(x).ravel()
    return abs(x[0] - math.cos(1.0)) + abs(x[1] + math.sin(1.0))


@pytest.mark.parametrize("evaluate", ["casadi", "numpy"])
@pytest.mark.parametrize("name", sorted(ORDERS))
def test_each_method_converges_at_its_order_on_the_oscillator(name, evaluate):
    method = INTEGRATORS[name]
    errs = [_oscillator_error(method, h, evaluate) for h in (0.1, 0.05, 0.025)]
    rates = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    for rate in rates:
        assert ORDERS[name] - 0.25 < rate < ORDERS[name] + 0.25, (errs, rates)


def _loop(name, substeps=4):
    model = double_integrator_loop(TriggerSettings(), dist_freq=3.0, substeps=substeps)
    return dataclasses.replace(model, integrator=name)


@pytest.mark.parametrize("name", sorted(ORDERS))
def test_compiled_engine_equals_the_numpy_twin(name):
    model = _loop(name)
    rec = Engine(model, 1500, compiled=True).run()
    loop = dataclasses.replace(double_integrator_numeric(model, dist_freq=3.0), integrator=name)
    ref = simulate_reference(loop, model.x0, 1500)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)
    assert 0 < rec["event"].sum() < 1500


@pytest.mark.parametrize("name", ["euler", "heun"])
def test_low_order_methods_approach_rk4_at_their_order_as_substeps_grow(name):
    # Periodic trigger: the loop is a smooth function of the plant state, so the
    # difference to rk4 is the integrator's own error, O(h**order), h = dt/substeps.
    def final_state(method, substeps):
        model = dataclasses.replace(double_integrator_loop(TriggerSettings(kind="periodic"), dt=0.01, dist_freq=3.0,
                                                           substeps=substeps), integrator=method)
        return Engine(model, 100, compiled=False).run()["x"][:, -1]

    truth = final_state("rk4", 16)
    errs = [np.abs(final_state(name, s) - truth).max() for s in (2, 4, 8)]
    rates = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    for rate in rates:
        assert ORDERS[name] - 0.3 < rate < ORDERS[name] + 0.3, (errs, rates)


def _problem_text(integrator_line):
    return f"""
[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[simulation]
duration = 0.5
x0 = [-1.5, 0.0]
disturbance = "0.3*sin(2*t)"
{integrator_line}
"""

def test_integrator_is_read_from_a_problem_file_and_used():
    from ftcontrol.simulation import engine_for, simulate
    from symbolic.problem.file import loads_problem

    runs = {}
    for name in ("rk4", "euler"):
        problem = loads_problem(_problem_text(f'integrator = "{name}"'), "di.toml")
        assert problem.simulation.integrator == name
        assert engine_for(problem).model.integrator == name
        runs[name] = simulate(problem, verify=False)
        assert runs[name].status == "ok"
    default = simulate(loads_problem(_problem_text(""), "di.toml"), verify=False)
    np.testing.assert_array_equal(default.states, runs["rk4"].states)
    assert not np.array_equal(runs["euler"].states, runs["rk4"].states)


def test_an_unknown_integrator_in_a_file_names_the_field_and_the_choices():
    from symbolic.errors import InputError
    from symbolic.problem.file import loads_problem

    with pytest.raises(InputError, match=r"simulation\.integrator.*rk4.*heun.*euler"):
        loads_problem(_problem_text('integrator = "rk45"'), "di.toml")
