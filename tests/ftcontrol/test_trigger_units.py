"""trigger.error_units = "channel" | "physical": the units of the hold error the trigger tests.

On the manipulator the input map ``tau = M(q) v + ...`` is not the identity, so the
two choices transmit differently; the compiled tick equals the NumPy stepper in both.
"""
from __future__ import annotations

import numpy as np
import pytest

from ftcontrol.simulation import apply_overrides, engine_for
from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
from symbolic.problem.file import load_problem


@pytest.mark.parametrize("hold", ["physical", "channel"])
def test_physical_units_engine_matches_numpy_stepper(hold):
    problem, _ = apply_overrides(load_problem("manipulator"), {"duration": 0.3, "trigger.error_units": "physical"})
    eng = engine_for(problem, "proposed", hold)
    rec = eng.run()
    ref = simulate_reference(from_loop_model(eng.model), eng.model.x0, eng.samples, p=eng.model.p0)
    for key in ref:
        np.testing.assert_allclose(rec[key], ref[key], rtol=0, atol=1e-10, err_msg=key)


def test_units_change_the_events_on_a_non_identity_input_map():
    base = load_problem("manipulator")
    counts = {}
    for units in ("channel", "physical"):
        problem, _ = apply_overrides(base, {"duration": 1.0, "trigger.error_units": units})
        counts[units] = int(engine_for(problem, "proposed").run()["event"].sum())
    assert counts["channel"] != counts["physical"]
