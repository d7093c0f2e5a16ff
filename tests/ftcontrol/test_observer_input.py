"""observer.input = "applied" | "commanded": what drives the FTDO's Eq. (8).

The compiled tick is compared with the independent NumPy stepper in both modes; the
two modes agree without saturation on a periodic loop (the applied input is then the
command) and differ once the actuator clips it.
"""
from __future__ import annotations

import numpy as np
import pytest

from ftcontrol.simulation.reference_stepper import simulate_reference
from ftcontrol.simulation.runner import Engine
from symbolic.problem.settings import ObserverSettings, TriggerSettings

from loops import double_integrator_loop, double_integrator_numeric


def _run(mode: str, trigger: TriggerSettings, saturation=None, samples: int = 1500):
    model = double_integrator_loop(trigger, saturation=saturation, dist_freq=3.0, observer=ObserverSettings(input=mode))
    rec = Engine(model, samples, compiled=False).run()
    ref = simulate_reference(double_integrator_numeric(model, dist_freq=3.0), model.x0, samples)
    return rec, ref


@pytest.mark.parametrize("mode", ["applied", "commanded"])
def test_engine_matches_the_numpy_stepper(mode):
    rec, ref = _run(mode, TriggerSettings(), saturation=(8.0,))
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=f"{mode}: {key}")


def test_modes_agree_without_clipping_and_differ_with_it():
    periodic = TriggerSettings(kind="periodic")
    a, _ = _run("applied", periodic)
    c, _ = _run("commanded", periodic)
    np.testing.assert_allclose(a["dhat"], c["dhat"], rtol=0, atol=1e-12)  # u = u* every tick
    a, _ = _run("applied", periodic, saturation=(2.0,))
    c, _ = _run("commanded", periodic, saturation=(2.0,))
    assert np.abs(a["u_star"]).max() > 2.0  # the limit is active
    assert np.abs(a["dhat"] - c["dhat"]).max() > 1e-3


def test_bad_mode_is_refused_naming_the_field():
    from symbolic.problem.file import load_problem
    from ftcontrol import simulate

    with pytest.raises(Exception, match="observer.input"):
        simulate(load_problem("manipulator"), "proposed", duration=0.01, verify=False, **{"observer.input": "estimated"})
