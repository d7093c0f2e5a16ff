"""Tests of the signed-power family and its patches (symbolic/design/sig.py, errata R5)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy as sp

from symbolic.design.patch import PatchedSig, expand_patches, patch_coefficients, patch_residual_bound, patched_sig
from symbolic.design.sig import abspow, sig

x = sp.Symbol("x", real=True)
GAMMAS = np.round(np.linspace(0.05, 0.95, 19), 4).tolist()


def _central(fn, z, h):
    return (fn(z + h) - fn(z - h)) / (2 * h)


# ---------------------------------------------------------------- sig, abspow
def test_simplifications_are_exact():
    assert sig(x, 1) == x
    assert sig(x, 3) == x**3
    assert abspow(x, 0) == 1
    assert abspow(x, 2) == x**2
    assert sig(-x, sp.Float(0.6)) == -sig(x, sp.Float(0.6))
    assert abspow(-x, sp.Float(0.5)) == abspow(x, sp.Float(0.5))
    assert sig(sp.Integer(-8), sp.Rational(1, 3)) == -2  # real cube root, not a complex one
    assert sig(sp.Integer(0), sp.Float(0.6)) == 0
    p = sp.Symbol("p", positive=True)
    assert sig(p, sp.Float(0.6)) == p ** sp.Float(0.6)
    # sig(x, 0) is sign(x) as a value, but stays in the family (no DiracDelta on diff)
    assert isinstance(sig(x, 0), sig)
    assert sig(x, 0).subs(x, -3) == -1 and sig(x, 0).subs(x, 0) == 0
    assert sp.diff(sig(x, 0), x) == 0


@pytest.mark.parametrize("a", [0.3, 0.6, 1.4, 2.0, 2.5])
def test_derivatives_match_finite_differences(a):
    rng = np.random.default_rng(1)
    pts = rng.uniform(0.2, 3.0, 8) * rng.choice([-1.0, 1.0], 8)
    for f in (sig(x, a), abspow(x, a)):
        for order in (1, 2, 3):
            exact = sp.lambdify(x, sp.diff(f, x, order), "numpy")(pts)
            lower = sp.lambdify(x, sp.diff(f, x, order - 1), "numpy")
            fd = _central(lower, pts, 1e-6)
            np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-7)


def test_real_and_odd_for_negative_arguments():
    half = np.linspace(0.0, 3.0, 31)
    z = np.concatenate([-half[::-1], half[1:]])  # exactly symmetric grid
    for a in (0.2, 0.6, 1.4):
        v = sp.lambdify(x, sig(x, a), "numpy")(z)
        assert np.isrealobj(v) and np.all(np.isfinite(v))
        np.testing.assert_array_equal(v, -v[::-1])
        np.testing.assert_allclose(v, np.sign(z) * np.abs(z) ** a, rtol=1e-15)
        assert float(sig(x, a).evalf(subs={x: -2})) == pytest.approx(-(2.0**a), rel=1e-14)
        assert float(sig(x, a).subs(x, sp.Float(-2))) == pytest.approx(-(2.0**a), rel=1e-14)
    # plain Python (math) printing is real too
    assert sp.lambdify(x, sig(x, 0.5), "math")(-4.0) == pytest.approx(-2.0)


def test_no_dirac_delta_in_derivatives():
    fams = [sig(x, 0.6), abspow(x, 1), sig(x, 2), patched_sig(x, 0.6, 0.02, 2)]
    for f in fams:
        for order in range(1, 5):
            d = sp.diff(f, x, order)
            assert not d.has(sp.DiracDelta) and not d.has(sp.sign), (f, order, d)


def test_latex_hooks():
    assert sp.latex(sig(x, sp.Float(0.6))) == r"\operatorname{sig}^{0.6}\left(x\right)"
    assert sp.latex(abspow(x, sp.Float(0.4))) == r"\left|x\right|^{0.4}"
    assert r"\operatorname{sig}_{\varpi=0.02}^{0.6}" in sp.latex(patched_sig(x, 0.6, 0.02))


# ---------------------------------------------------------------- patches
def test_cubic_and_quintic_are_the_audit_formulas():
    g, w = sp.symbols("gamma varpi", positive=True)
    cubic = ((3 - g) / 2 * w ** (g - 1), -(1 - g) / 2 * w ** (g - 3))
    quintic = (
        (3 - g) * (5 - g) / 8 * w ** (g - 1),
        -(5 - g) * (1 - g) / 4 * w ** (g - 3),
        (3 - g) * (1 - g) / 8 * w ** (g - 5),
    )
    for m, ref in ((1, cubic), (2, quintic)):
        got = patch_coefficients(g, w, m)
        assert len(got) == len(ref)
        for c, r in zip(got, ref):
            assert sp.simplify(sp.powsimp(sp.expand_func(c - r), force=True)) == 0


@pytest.mark.parametrize("m", [1, 2, 3])
def test_patch_is_exactly_c_m_at_the_band_edge(m):
    w = sp.Float(0.02)
    for g in (0.1, 0.6, 0.9, 1.4, 2.5):
        a = sp.Float(g)
        for d in range(m + 2):
            inner = float(PatchedSig._branch(w, a, w, m, d, inside=True))
            outer = float(PatchedSig._branch(w, a, w, m, d, inside=False))
            if d <= m:
                assert inner == pytest.approx(outer, rel=1e-9), (g, m, d)
            else:  # the next derivative jumps: the patch is C^m and no more
                assert abs(inner - outer) > 1e-6 * abs(outer), (g, m, d)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_patch_shape_properties(m):
    """Monotone, s(e)/e decreasing, e s(e) >= w^(g-1) e^2, residual <= g(w) (errata R5)."""
    w = 0.02
    e = np.linspace(-1.5 * w, 1.5 * w, 6001)
    e = e[e != 0.0]
    for g in GAMMAS:
        s_fn = sp.lambdify(x, patched_sig(x, g, w, m), "numpy")
        ds_fn = sp.lambdify(x, sp.diff(patched_sig(x, g, w, m), x), "numpy")
        s, ds = s_fn(e), ds_fn(e)
        assert np.all(ds > 0), g
        pos = e > 0
        ratio = s[pos] / e[pos]
        assert np.all(np.diff(ratio) <= 1e-12 * ratio[:-1]), g
        band = np.abs(e) <= w  # outside the band e s(e) = |e|^(1+g) < w^(g-1) e^2
        assert np.all(e[band] * s[band] >= w ** (g - 1) * e[band] ** 2 * (1 - 1e-12)), g
        resid = np.abs(e) ** (1 + g) - e * s
        assert resid.max() <= patch_residual_bound(g, w) * (1 + 1e-9), g
        assert resid.min() >= -1e-15


@pytest.mark.parametrize("m", [1, 2, 3])
def test_patch_of_fast_exponent_is_monotone(m):
    """The same construction for 1 < gamma2 < 3 (used for sig^gamma2 when n >= 3)."""
    w = 0.05
    e = np.linspace(-w, w, 2001)
    for g in (1.1, 1.4, 2.0, 2.9):
        ds = sp.lambdify(x, sp.diff(patched_sig(x, g, w, m), x), "numpy")(e)
        assert np.all(ds > 0), g


def test_residual_bound_values():
    # errata R5 (gamma = 0.6); recomputed independently by brute force
    for width, quoted in ((0.01, 5.17e-5), (0.02, 1.57e-4), (0.05, 6.79e-4)):
        z = np.linspace(0.0, width, 400_001)
        brute = np.max(z**1.6 - width ** (0.6 - 1) * z**2)
        assert patch_residual_bound(0.6, width) == pytest.approx(brute, rel=1e-8)
        assert patch_residual_bound(0.6, width) == pytest.approx(quoted, rel=5e-3)
    with pytest.raises(ValueError, match="0 < a < 1"):
        patch_residual_bound(1.4, 0.02)


def test_patched_derivatives_finite_at_zero_and_match_piecewise():
    z = np.array([-0.5, -0.02, -0.01, 0.0, 1e-9, 0.015, 0.02, 0.3])
    for m in (1, 2):
        f = patched_sig(x, 0.6, 0.02, m)
        for d in range(4):
            expr = sp.diff(f, x, d)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                v = sp.lambdify(x, expr, "numpy")(z)
            assert np.all(np.isfinite(v)), (m, d)
            pw = expand_patches(expr)
            assert not pw.has(PatchedSig)
            ref = np.array([float(pw.subs(x, float(zi))) for zi in z])
            np.testing.assert_allclose(v, ref, rtol=1e-12, atol=1e-12)


def test_patch_derivative_matches_finite_difference_inside_and_outside():
    f = patched_sig(x, 0.6, 0.02, 2)
    pts = np.array([-0.3, -0.015, -0.004, 0.003, 0.011, 0.019, 0.021, 0.4])
    for d in (1, 2):
        exact = sp.lambdify(x, sp.diff(f, x, d), "numpy")(pts)
        fd = _central(sp.lambdify(x, sp.diff(f, x, d - 1), "numpy"), pts, 1e-7)
        np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-3)


def test_bad_patch_arguments():
    with pytest.raises(ValueError, match="smoothness"):
        patch_coefficients(0.6, 0.02, 0)
    with pytest.raises(ValueError, match="width must be positive"):
        patched_sig(x, 0.6, -0.1)
