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


def test_engine_for_takes_the_public_hold_names_and_warns_on_the_old_codes(manipulator):
    from ftcontrol.simulation.api import engine_for
    short = manipulator.replace(simulation=manipulator.simulation.__class__(**{**manipulator.simulation.__dict__, "duration": 0.01}))
    channel = engine_for(short, "proposed", "channel")
    with pytest.warns(FutureWarning, match=r"engine_for\(\) argument: hold: 'v' is deprecated; write hold='channel'"):
        v = engine_for(short, "proposed", "v")
    # The internal code is the public name: no "u"/"v" survives past the front door.
    assert channel.model.actuator.hold == v.model.actuator.hold == "channel"
    assert channel.kernel() is v.kernel()  # one compiled engine for both spellings (run_function is gone: segments)
    assert engine_for(short, "proposed").model.actuator.hold == "physical"  # the default


def test_controller_tick_accepts_both_hold_spellings_and_defaults_to_physical(manipulator):
    from ftcontrol.simulation import controller_tick
    from ftcontrol.simulation.actuator import ActuatorSettings

    default, physical = controller_tick(manipulator), controller_tick(manipulator, hold="physical")
    with pytest.warns(FutureWarning, match=r"controller_tick\(\) argument: hold: 'u' is deprecated; write hold='physical'"):
        old = controller_tick(manipulator, hold="u")
    channel = controller_tick(manipulator, hold="channel")
    rng = np.random.default_rng(3)
    args = [rng.uniform(0.1, 1.0, default.size_in(i)) for i in range(default.n_in())]
    outs = {name: [np.asarray(o) for o in f.call(args)] for name, f in
            (("default", default), ("physical", physical), ("old", old))}
    for name in ("physical", "old"):  # the same Function, whatever the spelling
        for a, b in zip(outs["default"], outs[name]):
            np.testing.assert_array_equal(a, b)
    # and "channel" is another one (the manipulator's computed-torque map makes them differ)
    assert any(not np.array_equal(a, np.asarray(b)) for a, b in zip(outs["default"], channel.call(args)))
    with pytest.warns(FutureWarning, match=r"ActuatorSettings.hold: 'v' is deprecated; write hold='channel'"):
        assert ActuatorSettings(hold="v").hold == "channel"
    with pytest.raises(ValueError, match="must be 'physical' or 'channel'"):
        ActuatorSettings(hold="torque")
