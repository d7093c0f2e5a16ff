"""Trigger and observer gains are runtime inputs: a sweep over them compiles one loop.

Compilations are counted (`ftcontrol.simulation.cache.COMPILE_COUNTS`, every loop
the process asks for, compiled or loaded from the disk cache). The results at each
gain value must be those of a loop built for that value alone, so a gain that was
silently ignored (the first point's value reused) fails the tests.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import ftcontrol
from ftcontrol.simulation import api, engine_for, simulate
from ftcontrol.simulation.cache import COMPILE_COUNTS
from ftcontrol.simulation.runtime import gain_names, gain_values

from loops import di_problem


@pytest.fixture()
def problem():
    return di_problem(disturbance="0.5*sin(3*t)")


def _fresh():
    api._ENGINES.clear()
    COMPILE_COUNTS.clear()


def _sweep(problem, etas, out):
    _fresh()
    res = ftcontrol.sweep(problem, {"trigger.eta": etas}, runs=2, radius=0.1, out=out)
    return res, sum(COMPILE_COUNTS.values())


def test_a_three_point_eta_sweep_compiles_as_many_loops_as_one_point(problem, tmp_path):
    one, n1 = _sweep(problem, [0.3], tmp_path / "one")
    three, n3 = _sweep(problem, [0.05, 0.3, 3.0], tmp_path / "three")
    assert n1 >= 1 and n3 == n1
    # and the gains were used: eta widens the threshold of Eq. (27), fewer events
    ev = three["events"].reshape(3, 2)
    assert (ev[0] > ev[1]).all() and (ev[1] > ev[2]).all()
    np.testing.assert_array_equal(ev[1], one["events"])


def test_observer_and_trigger_gains_share_one_engine_and_match_a_fresh_build(problem):
    _fresh()
    engine_for(problem).run()
    base_loops = sum(COMPILE_COUNTS.values())
    tuned = {"trigger.eta": 0.9, "trigger.sigma": 0.4, "trigger.mu": 3.0, "trigger.theta0": 2.0, "trigger.m": 1e-3,
             "observer.l1": 12.0, "observer.l3": 20.0}
    warm = simulate(problem, verify=False, **tuned)
    assert sum(COMPILE_COUNTS.values()) == base_loops  # nothing compiled for the new gains
    eng = engine_for(api.apply_overrides(problem, tuned)[0])
    assert eng.kernel() is engine_for(problem).kernel()
    values = dict(zip(gain_names(eng.model), gain_values(eng.model)))
    assert values["trigger.eta"] == 0.9 and values["observer.l1"] == 12.0
    _fresh()
    cold = simulate(problem, verify=False, **tuned)  # built and compiled for these gains alone
    assert sum(COMPILE_COUNTS.values()) == base_loops
    for name in ("states", "inputs", "dhat", "theta", "events"):
        np.testing.assert_array_equal(getattr(warm, name), getattr(cold, name), err_msg=name)
    assert warm.theta[0, 0] == 2.0  # theta0 is the initial state of this point, not the cached one's
    default = simulate(problem, verify=False)
    assert not np.array_equal(default.events, warm.events)


def test_structure_changes_still_compile_a_new_loop(problem):
    _fresh()
    engine_for(problem).run()
    n = sum(COMPILE_COUNTS.values())
    engine_for(dataclasses.replace(problem, trigger=dataclasses.replace(problem.trigger, kind="static"))).run()
    engine_for(api.apply_overrides(problem, {"observer.alpha2": 0.7})[0]).run()  # an exponent shapes the graph
    assert sum(COMPILE_COUNTS.values()) == n + 2


def test_another_initial_state_shares_the_engine_and_matches_a_fresh_build(problem):
    _fresh()
    engine_for(problem).run()
    n = sum(COMPILE_COUNTS.values())
    moved = api.apply_overrides(problem, {"x0": [0.4, -0.2]})[0]
    eng = engine_for(moved)
    assert eng.kernel() is engine_for(problem).kernel() and sum(COMPILE_COUNTS.values()) == n
    assert eng.model.x0 == (0.4, -0.2)  # what falsify and Monte Carlo centre their ball on
    warm = simulate(moved, verify=False)
    assert warm.states[:, 0].tolist() == [0.4, -0.2]
    _fresh()
    cold = simulate(moved, verify=False)  # a loop built for this initial state alone
    for name in ("states", "inputs", "dhat", "theta", "events"):
        np.testing.assert_array_equal(getattr(warm, name), getattr(cold, name), err_msg=name)


def test_the_vm_and_the_compiled_engine_of_one_loop_derive_it_once(problem, monkeypatch):
    _fresh()
    calls = []
    build = api.build_loop
    monkeypatch.setattr(api, "build_loop", lambda *a, **k: calls.append(a) or build(*a, **k))
    compiled, vm = engine_for(problem, compiled=True), engine_for(problem, compiled=False)
    # one derivation: the VM engine reuses the compiled one's functions, bound to this
    # problem's runtime values (tests/ftcontrol/test_engine_twin.py)
    assert len(calls) == 1 and vm.model.rhs is compiled.model.rhs and not vm.compiled
    np.testing.assert_allclose(vm.run()["x"], compiled.run(vector_math="exact")["x"], rtol=1e-9, atol=1e-12)
