"""Settling-time lemmas against independent computations (quadrature, ODE integration)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import quad, solve_ivp

from verification.lemmas import aggregation_constants, patch_residual, residual_level, t_l1, t_phi, t_star


def _quad_time(a, b, p, q, v0=math.inf):
    """``int_0^v0 dV/(a V^p + b V^q)``, split at 1 so both ends are integrable singularities."""
    f = lambda v: 1.0 / (a * v ** p + b * v ** q)  # noqa: E731
    lo = quad(f, 0, min(1.0, v0), limit=200, epsabs=1e-13, epsrel=1e-12)[0]
    # above 1, integrate in s = ln V (smooth integrand, no long flat tail for quad to miss)
    # e^s/(a e^(ps) + b e^(qs)) = 1/(a e^((p-1)s) + b e^((q-1)s)), overflow-free
    g = lambda s: 1.0 / (a * math.exp((p - 1) * s) + b * math.exp(min((q - 1) * s, 700.0)))  # noqa: E731
    hi = quad(g, 0.0, math.log(v0) if math.isfinite(v0) else math.inf, limit=200, epsabs=1e-13, epsrel=1e-12)[0] if v0 > 1 else 0.0
    return lo + hi


@pytest.mark.parametrize("a,b,p,q", [(8.705505632961241, 6.0, 0.8, 1.2), (1.0, 1.0, 0.5, 1.5), (0.3, 7.0, 0.2, 1.9), (5.0, 0.05, 0.9, 3.0)])
def test_t_star_equals_quadrature(a, b, p, q):
    assert t_star(a, b, p, q) == pytest.approx(_quad_time(a, b, p, q), rel=1e-7)


def test_t_star_symmetric_case_closed_form():
    # errata A2: p = 1 - s, q = 1 + s gives pi/(2 s sqrt(ab))
    a, b, s = 2.0, 3.0, 0.25
    assert t_star(a, b, 1 - s, 1 + s) == pytest.approx(math.pi / (2 * s * math.sqrt(a * b)), rel=1e-12)


@settings(derandomize=True, max_examples=200, deadline=None, database=None)
@given(a=st.floats(1e-3, 1e3), b=st.floats(1e-3, 1e3), p=st.floats(0.01, 0.99), q=st.floats(1.01, 5.0))
def test_t_star_never_exceeds_t_l1(a, b, p, q):
    assert t_star(a, b, p, q) <= t_l1(a, b, p, q) * (1 + 1e-12)


@pytest.mark.parametrize("v0", [1e-6, 1.0, 1e4, 1e8])
def test_scalar_system_settles_before_t_star(v0):
    """V' = -a V^p - b V^q from V(0) = v0 reaches 0 before T* (two independent ways)."""
    a, b, p, q = 8.705505632961241, 6.0, 0.8, 1.2
    T = t_star(a, b, p, q)
    # 1) time as the integral of dt = -dV/(...) from v0 down to 0
    assert _quad_time(a, b, p, q, v0) < T
    # 2) integrate the ODE in log V (smooth, no non-Lipschitz point) until V = 1e-12,
    #    then add the exact remaining time bound 1e-12^(1-p)/(a(1-p)) of the V^p phase
    def rhs(t, y):
        v = math.exp(y[0])
        return [-(a * v ** p + b * v ** q) / v]

    ev = lambda t, y: y[0] - math.log(1e-12)  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(rhs, (0, 10 * T), [math.log(v0)], events=ev, rtol=1e-10, atol=1e-12, method="LSODA")
    t_end = sol.t_events[0][0] + (1e-12) ** (1 - p) / (a * (1 - p))
    assert t_end < T
    assert t_end == pytest.approx(_quad_time(a, b, p, q, v0), rel=1e-5, abs=1e-6)


def test_practical_bound_and_residual_set():
    a, b, p, q, phi, delta = 8.705505632961241, 6.0, 0.8, 1.2, 0.9, 1e-3
    assert t_phi(a, b, p, q, phi) == pytest.approx(t_l1(a, b, p, q) / phi)
    lvl = residual_level(a, b, p, q, phi, delta)
    # errata R7: V_e <= 2.115e-4 for delta = 1e-3, 3.761e-3 for 1e-2
    assert lvl == pytest.approx(2.115e-4, rel=1e-3)
    assert residual_level(a, b, p, q, phi, 1e-2) == pytest.approx(3.761e-3, rel=1e-3)
    # defining property: on the boundary (1 - phi)(a V^p + b V^q) >= delta
    assert (1 - phi) * (a * lvl ** p + b * lvl ** q) >= delta * (1 - 1e-12)


def test_patch_residual_matches_symbolic_sig_and_audit():
    from symbolic.design.patch import patch_residual_bound

    for w, g_ref in ((0.01, 5.17e-5), (0.02, 1.57e-4), (0.05, 6.79e-4)):  # errata R5, gamma = 0.6
        assert patch_residual(w, 0.6) == pytest.approx(g_ref, rel=2e-3)
        assert patch_residual(w, 0.6) == pytest.approx(float(patch_residual_bound(0.6, w)), rel=1e-12)
    # g(w) is the max over e of |e|^(1+g) - w^(g-1) e^2 (the bound on e s(e)), checked on a grid
    e = np.linspace(0, 0.02, 200001)
    assert patch_residual(0.02, 0.6) == pytest.approx(np.max(e ** 1.6 - 0.02 ** (-0.4) * e ** 2), rel=1e-6)


def test_aggregation_constants_power_mean():
    # a2 = 2^q N^(1-q) k2 comes from sum x_i^q >= N^(1-q) (sum x_i)^q; equality at equal x_i
    p, q, a1, a2 = aggregation_constants(5.0, 3.0, 0.6, 1.4, 2)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 3, size=(1000, 2))
    lhs = 3.0 * np.sum(np.abs(x) ** (2 * q), axis=1)  # sum k2 |e_i|^(1+gamma2)
    V = np.sum(x ** 2, axis=1) / 2
    assert np.all(lhs >= a2 * V ** q * (1 - 1e-12))
    assert a1 == pytest.approx(8.70551, abs=1e-5) and a2 == pytest.approx(6.0, abs=1e-12)
