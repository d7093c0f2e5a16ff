"""The VM and compiled engines of one loop share its derivation, never its runtime values."""
import numpy as np

import ftcontrol


def test_an_engine_built_from_its_twin_runs_with_this_problems_gains_and_x0():
    base = ftcontrol.load_problem("manipulator")
    # a duration no other test uses, so the process cache starts without this loop
    common = dict(duration=0.4321, verify=False)
    other = {"trigger.eta": 0.05, "x0": (0.3, 0.0, -0.2, 0.0)}
    first = ftcontrol.simulate(base, compiled=True, **common, **other)     # builds the compiled engine
    vm = ftcontrol.simulate(base, compiled=False, **common)                # built from that twin
    compiled = ftcontrol.simulate(base, compiled=True, **common)           # the cached engine, rebound
    assert not np.allclose(first.states, compiled.states)  # the two problems really differ
    assert np.allclose(vm.states, compiled.states, rtol=1e-9, atol=1e-9)
    assert vm.metrics()["events"] == compiled.metrics()["events"]
