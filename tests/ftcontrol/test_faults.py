"""A faulty run names its cause: the field, the time and the state at the first non-finite value.

Each case was reported generically before (``the control law returned a non-finite
u*``, ``the plant state became NaN``, ``a disturbance became NaN``); the tests pin the
field named, the time against the analytic onset, and, for the stiff plant, that the
remedy the message names really removes the divergence.
"""
from __future__ import annotations

import re

from ftcontrol.simulation import simulate
from symbolic.problem.file import loads_problem

CHAIN = """
[plant]
states = ["x1", "x2"]
input = "u"
f = ["0", "{f2}"]
[reference]
y = "{ref}"
[simulation]
duration = {T}
x0 = [{x0}, 0.0]
{extra}
"""


def run(f2="0", ref="sin(t)", T=2.0, x0=0.0, extra=""):
    return simulate(loads_problem(CHAIN.format(f2=f2, ref=ref, T=T, x0=x0, extra=extra), "c.toml"), verify=False)


def test_a_non_finite_reference_is_named():
    # A reference whose value is not finite within the run is refused at set-up
    # (symbolic.problem.setup_values samples [0, duration]) ...
    import pytest

    from symbolic.errors import InputError

    with pytest.raises(InputError, match=r"reference\.y: 'log\(1\.5 - t\)' is not finite at t = 1\.5 s"):
        run(ref="log(1.5 - t)")
    # ... one with finite values but a derivative that is not (atan(inf) = pi/2 at t = 1.5 s,
    # its derivative inf/inf) runs into it and the fault names the reference and the order.
    res = run(ref="atan(1/(1.5 - t))")
    assert res.status == "non-finite"
    assert res.message.startswith("reference.y = 'atan(1/(1.5 - t))' (its derivative of order 1) is nan at t = 1.5 s")


def test_a_non_finite_plant_field_is_named_with_time_and_state():
    # x1 tracks y = t, so log(2 - x1) is undefined from t ~ 2 on.
    res = run(f2="log(2 - x1)", ref="t", T=3.0)
    assert res.status == "non-finite"
    assert res.message.startswith("plant.f[1] = 'log(2 - x1)'")
    x1 = float(re.search(r"x1: ([0-9.e+-]+)", res.message).group(1))
    assert x1 > 2.0 and 2.0 <= res.status_time <= 2.01


def test_a_blow_up_is_diverged_not_a_disturbance_fault():
    # u is saturated at 1, d = x1^9 escapes in finite time; the disturbance overflows only
    # after the state has left the divergence bound.
    res = run(T=3.0, x0=2.0, extra='saturation = 1.0\ndisturbance = "x1**9"')
    assert res.status == "diverged"
    assert "divergence_bound = 1e+06" in res.message and "stiff" not in res.message


def test_a_stable_stiff_plant_gets_a_hint_whose_remedy_works():
    res = run(f2="-20000*x2", T=1.0)
    assert res.status == "diverged"
    need = int(re.search(r"try simulation.substeps >= (\d+)", res.message).group(1))
    assert "simulation.integrator = 'rk4'" in res.message and "|lambda| = 2e+04" in res.message
    assert need == 8  # ceil(1e-3 * 2e4 / 2.785)
    assert run(f2="-20000*x2", T=1.0, extra=f"substeps = {need}").status == "ok"
