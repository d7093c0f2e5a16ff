"""`ftcontrol.observers.ftdo.sig_shared`: one pow for the FTDO's four powers of |z|.

Checked against the plain formula ``sgn(z) |z|^a`` (NumPy, one ``pow`` per
exponent) on seeded values spanning many decades, and on the edge cases the
engine's fault detection relies on (0 exactly, -0, NaN, inf).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ftcontrol.observers.ftdo import _commensurate, sig_shared

TABLE3 = (0.8, 1.2, 0.6, 1.4)  # alpha1, beta1, alpha2, beta2 of the manipulator's FTDO


def _eval(exponents, values):
    z = ca.SX.sym("z")
    f = ca.Function("s", [z], sig_shared(z, exponents))
    return np.array([[float(f(v)[k]) for k in range(len(exponents))] for v in values])


def _plain(exponents, values):
    v = np.asarray(values, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # inf and NaN are expected results here
        return np.stack([np.sign(v) * np.abs(v) ** a for a in exponents], axis=1)


@pytest.mark.parametrize("exponents", [TABLE3, (0.5, 1.5, 0.7, 1.3), (0.75, 1.25, 0.5, 1.5), (0.6123, 1.2, 0.6, 1.4), (1, 1, 1, 1)])
def test_matches_plain_pow_to_a_few_ulp(exponents):
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.choice([-1, 1], 200) * 10.0 ** rng.uniform(-12, 6, 200), [1.0, -1.0]])
    np.testing.assert_allclose(_eval(exponents, values), _plain(exponents, values), rtol=1e-14, atol=0)
    # At the ends of the double range the exponents' own rounding shows: n * fl(0.2) and
    # fl(0.6) differ by ~5e-17, times |ln z| ~ 700, i.e. ~4e-14 relative; pow has the same
    # kind of error against the exact 3/5.
    extreme = np.array([1e-300, -1e-300, 1e300, -5e-324])
    np.testing.assert_allclose(_eval(exponents, extreme), _plain(exponents, extreme), rtol=2e-13, atol=0)


def test_zero_nan_and_inf_behave_as_pow():
    got = _eval(TABLE3, [0.0, -0.0, np.nan, np.inf, -np.inf])
    assert np.all(got[0] == 0) and np.all(got[1] == 0)  # exactly zero at z = 0 (the observer's first tick)
    assert np.all(np.isnan(got[2]))  # NaN propagates, so the engine's fault check still sees it
    assert np.all(got[3] == np.inf) and np.all(got[4] == -np.inf)


def test_one_pow_when_commensurate_else_plain():
    assert _commensurate(TABLE3) == (pytest.approx(0.2), [4, 6, 3, 7])
    z = ca.SX.sym("z")
    shared = ca.Function("s", [z], [ca.vertcat(*sig_shared(z, TABLE3))])
    ops = [shared.instruction_id(k) for k in range(shared.n_instructions())]
    assert ops.count(ca.OP_POW) + ops.count(ca.OP_CONSTPOW) == 1
    assert _commensurate((0.6123, 1.2, 0.6, 1.4)) is None  # no small common step: one pow each
    assert _commensurate((0.0, 1.2)) is None  # sig(z, 0) = sgn(z) is left to the plain formula
