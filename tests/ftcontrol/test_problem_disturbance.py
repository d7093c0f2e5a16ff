"""A problem copied with ``dataclasses.replace`` simulates the disturbance it says.

``Problem.disturbance_exprs`` is derived from ``simulation.disturbance``; a copy with
a new ``simulation`` must not keep the parsed expressions of the old one (the plant
would then be driven by a disturbance its settings no longer mention).
"""
import dataclasses

import numpy as np
import sympy as sp

import ftcontrol
from ftcontrol.simulation.api import build_loop


def _with_disturbance(problem, texts):
    return dataclasses.replace(problem, simulation=dataclasses.replace(problem.simulation, disturbance=texts))


def test_replaced_disturbance_is_the_one_simulated():
    p = ftcontrol.load_problem("manipulator")
    x = np.array([0.3, -0.2, 1.1, 0.4])
    t = 0.7
    quiet = _with_disturbance(p, ("0", "0"))
    assert quiet.disturbance_exprs == (sp.S.Zero, sp.S.Zero)
    assert np.all(np.asarray(build_loop(quiet, "ft-cont").disturbance(t, x)) == 0.0)
    # And back: an explicit signal is parsed and evaluated as written (Eq. 48 at t).
    loud = _with_disturbance(quiet, ("0.5*sin(3*t) + 0.2*cos(5*t)", "0.3*cos(2*t)"))
    d = np.asarray(build_loop(loud, "ft-cont").disturbance(t, x)).ravel()
    np.testing.assert_allclose(d, [0.5 * np.sin(3 * t) + 0.2 * np.cos(5 * t), 0.3 * np.cos(2 * t)], rtol=1e-14)
    # Dropping the text drops the signal.
    assert _with_disturbance(p, None).disturbance_exprs == ()
