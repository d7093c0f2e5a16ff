"""Renamed spellings: hold = "physical"/"channel" and trigger.kind = "fixed_time"; the old ones warn and still work."""
from __future__ import annotations

import numpy as np
import pytest

from ftcontrol import simulate
from symbolic.errors import InputError
from symbolic.problem.file import load_problem


@pytest.fixture(scope="module")
def manipulator():
    return load_problem("manipulator")


def test_hold_names_and_their_old_spellings(manipulator):
    # The manipulator's computed-torque channels make the two hold modes differ.
    short = dict(duration=0.05, verify=False)
    physical = simulate(manipulator, hold="physical", **short)
    channel = simulate(manipulator, hold="channel", **short)
    assert physical.info["hold"] == "physical" and channel.info["hold"] == "channel"
    assert not np.allclose(physical.states, channel.states)
    with pytest.warns(FutureWarning, match=r"simulate\(\) argument: hold: 'v' is deprecated; write hold='channel'"):
        old = simulate(manipulator, hold="v", **short)
    np.testing.assert_array_equal(old.states, channel.states)
    assert old.info["hold"] == "channel"
    with pytest.raises(InputError, match=r"hold: must be 'physical' \(hold the physical command u, default\) or 'channel'"):
        simulate(manipulator, hold="torque", **short)


def test_sign_ft_override_is_the_fixed_time_kind(manipulator):
    short = dict(duration=0.05, verify=False)
    new = simulate(manipulator, **{"trigger.kind": "fixed_time", "trigger.mu1": 1.0, "trigger.mu2": 1.0}, **short)
    with pytest.warns(FutureWarning, match=r"sign='ft'.*kind='fixed_time'"):
        old = simulate(manipulator, **{"trigger.sign": "ft", "trigger.mu1": 1.0, "trigger.mu2": 1.0}, **short)
    np.testing.assert_array_equal(old.theta, new.theta)
    assert new.info["trigger"]["kind"] == "fixed_time"


def test_engine_for_takes_the_public_hold_names_too(manipulator):
    from ftcontrol.simulation.api import engine_for
    short = manipulator.replace(simulation=manipulator.simulation.__class__(**{**manipulator.simulation.__dict__, "duration": 0.01}))
    channel, v = engine_for(short, "proposed", "channel"), engine_for(short, "proposed", "v")
    assert channel.model.actuator.hold == v.model.actuator.hold == "v"
    assert channel.kernel() is v.kernel()  # one compiled engine for both spellings (run_function is gone: segments)
    assert engine_for(short, "proposed", "physical").model.actuator.hold == "u"
