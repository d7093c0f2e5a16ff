"""Controller schemes and observers are dispatched through their registries.

A scheme or an observer registered at run time (as a new module would register
it) is accepted by name everywhere and really used by the engine: the tests add
one of each and look at what the simulation did with it.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from ftcontrol import controllers, observers
from ftcontrol.controllers import CONTROLLERS, SCHEMES, ControllerScheme, check_controller_name
from ftcontrol.controllers.derived import fixed_time_law
from ftcontrol.simulation import engine_for, simulate
from symbolic.errors import InputError

from loops import di_problem


@pytest.fixture()
def problem():
    return di_problem(disturbance="0.5")


def test_the_names_are_the_registry():
    assert CONTROLLERS == tuple(SCHEMES) == ("proposed", "ft-cont", "finite-time", "set-ft", "smc-do")
    assert set(observers.OBSERVERS) >= {"ftdo", "linear"}
    with pytest.raises(InputError, match="allowed: proposed, ft-cont, finite-time, set-ft, smc-do"):
        check_controller_name("pid")


def test_each_scheme_builds_its_declared_observer_and_trigger(problem):
    for name, scheme in SCHEMES.items():
        model = engine_for(problem, name, compiled=False).model
        assert model.trigger.settings.kind == (scheme.trigger or problem.trigger.kind), name
        assert model.observer == scheme.observer_for(problem), name
    smc = engine_for(problem, "smc-do", compiled=False).model.observer
    assert (smc.l1, smc.l3) == (40.0, 400.0)  # linear observer, double pole at -20


def test_a_registered_scheme_is_simulated(problem, monkeypatch):
    scheme = ControllerScheme("ft-linear", lambda p: fixed_time_law(p, p.controller, "ft_linear"), observer="linear",
                              observer_options={"bandwidth": 30.0}, trigger="periodic")
    monkeypatch.setitem(SCHEMES, "ft-linear", scheme)
    res = simulate(problem, "ft-linear", verify=False, compiled=False)
    assert res.status == "ok" and res.controller == "ft-linear"
    assert res.events.all()  # periodic, as the scheme declares
    model = engine_for(problem, "ft-linear", compiled=False).model
    assert (model.observer.l1, model.observer.l3) == (60.0, 900.0)
    # the linear observer converges on the constant disturbance 0.5
    assert abs(res.dhat[0, -1] - 0.5) < 1e-3


@dataclasses.dataclass(frozen=True)
class FrozenEstimate:
    """A test observer: Dhat stays at a fixed value, xi follows the model."""

    value: float
    input = "applied"
    RUNTIME = ()

    def runtime_values(self):
        return ()

    def with_runtime(self, values):
        return self

    def step(self, dt, xi, dhat, x_n, v_applied, f_n, g_n):
        return xi + dt * (g_n * v_applied + f_n + dhat), dhat * 0 + self.value

    def numpy_step(self, dt, xi, dhat, x_n, v_applied, f_n, g_n):
        return xi + dt * (g_n * v_applied + f_n + dhat), np.full_like(dhat, self.value)

    def rates(self, z, v_applied, f_n, g_n, dhat):
        return g_n * v_applied + f_n + dhat, dhat * 0


def test_a_registered_observer_is_the_one_the_engine_steps(problem, monkeypatch):
    monkeypatch.setitem(observers.OBSERVERS, "frozen", lambda p, value=0.0: FrozenEstimate(value))
    monkeypatch.setitem(SCHEMES, "ft-frozen", ControllerScheme("ft-frozen", SCHEMES["proposed"].law, observer="frozen",
                                                               observer_options={"value": 0.25}, trigger="periodic"))
    res = simulate(problem, "ft-frozen", verify=False, compiled=False)
    np.testing.assert_array_equal(res.dhat[0, 1:], 0.25)
    assert res.dhat[0, 0] == 0.0  # Dhat(0) = 0 before the first step
