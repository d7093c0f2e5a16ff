"""Tests of the backstepping derivation (symbolic/design/backstepping.py, Eqs. (18)-(25)).

Numerical evaluation goes through the derivation graph (one small lambdified
function per named intermediate); the explicit expressions are checked against it
for small n, and against the independent ``cse=False`` route (direct differentiation).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from random_plants import random_plant, random_reference
from symbolic.design.backstepping import SingularityWarning, derive, derive_channels
from symbolic.errors import DerivationError
from symbolic.problem.plant import MultiChannelPlant
from symbolic.problem import Problem
from symbolic.problem.settings import ControllerSettings
from symbolic.design.patch import PatchedSig, patched_sig
from symbolic.design.sig import sig

STANDARD = ControllerSettings()
PAPER = ControllerSettings(coupling="paper")
RAW = ControllerSettings(singularity="raw")


class Evaluator:
    """Evaluate a law's expressions numerically at one point, through its graph."""

    def __init__(self, law, exprs):
        self.law = law
        par = {k: sp.Float(v) for k, v in law.parameters.items()}
        self.base = [*law.plant.states, *law.ref_symbols, law.dhat, law.time, *law.filter_states]
        slots = self.base + [it.symbol for it in law.intermediates]
        plain = {s: sp.Symbol(f"z{k}", real=True) for k, s in enumerate(slots)}
        index = {s: k for k, s in enumerate(slots)}

        def compile_(expr):
            expr = sp.sympify(expr).xreplace(par)
            used = sorted(expr.free_symbols, key=lambda s: index[s])
            return [index[s] for s in used], sp.lambdify([plain[s] for s in used], expr.xreplace(plain), "numpy")

        self.steps = [compile_(it.definition) for it in law.intermediates]
        self.outs = [compile_(e) for e in exprs]
        self.n_nodes = len(law.intermediates)

    def __call__(self, x, r, dhat=0.0, t=0.0, filt=()):
        vals = [*x, *r, dhat, t, *filt] + [0.0] * self.n_nodes
        k0 = len(self.base)
        for k, (idx, fn) in enumerate(self.steps):
            vals[k0 + k] = fn(*(vals[j] for j in idx))
        return np.array([fn(*(vals[j] for j in idx)) for idx, fn in self.outs], dtype=float)


def _compact(law, kind):
    """The graph form (in named intermediates) of ``law.<kind>`` -- cheap to lambdify."""
    if kind == "u_star":
        return [law.compact["u_star"]]
    count = {"errors": law.n, "alphas": law.n - 1, "alpha_dots": law.n - 1}[kind]
    key = {"errors": "e", "alphas": "alpha", "alpha_dots": "alpha_dot"}[kind]
    return [law.compact[f"{key}_{i + 1}"] for i in range(count)]


def _ddt(fun, t, h):
    """Richardson-extrapolated central difference: error O(h^4) for smooth ``fun``."""
    d1 = (fun(t + h) - fun(t - h)) / (2 * h)
    d2 = (fun(t + h / 2) - fun(t - h / 2)) / h
    return (4 * d2 - d1) / 3


def _reference_fn(law):
    fns = [sp.lambdify(law.time, d, "numpy") for d in law.ref_derivatives]
    return lambda t: np.array([float(fn(t)) for fn in fns])


def _plant_fns(plant):
    par = {k: sp.Float(v) for k, v in plant.parameters.items()}
    u, D = sp.Symbol("u_in", real=True), sp.Symbol("D_in", real=True)
    rhs = [e.xreplace(par) for e in plant.rhs(u=u, D=D)]
    return sp.lambdify([plant.time, plant.states, u, D], rhs, "numpy")


def _K_expr(law, i, e):
    """K_i of the spec, rebuilt here from the settings (patch rule of the issue / errata R3)."""
    s, n = law.settings, law.n
    k1, k2, k3 = s.gains_for(n)
    if s.singularity == "patched":
        m, w = law.patch_smoothness, s.patch_width
        s1 = patched_sig(e, s.gamma1, w, m)
        s2 = patched_sig(e, s.gamma2, w, m) if (n >= 3 and i < n and s.gamma2 < n - i + 1) else sig(e, s.gamma2)
    else:
        s1, s2 = sig(e, s.gamma1), sig(e, s.gamma2)
    return k1[i - 1] * s1 + k2[i - 1] * s2 + k3[i - 1] * e


CASES = [
    pytest.param(n, gains, marks=[pytest.mark.slow] if n == 5 else [])
    for n in range(1, 6)
    for gains in (False, True)
]


@pytest.mark.parametrize("n,gains", CASES)
@pytest.mark.parametrize("settings", [STANDARD, PAPER], ids=["standard", "paper"])
def test_alpha_dot_is_the_time_derivative_along_the_known_dynamics(n, gains, settings):
    """d/dt alpha_i (central differences along an open-loop trajectory) equals alpha_dots[i]."""
    if n == 1:
        pytest.skip("no virtual control for n = 1")
    seed = 10 * n + gains
    plant = random_plant(n, seed, gains)
    law = derive(plant, random_reference(seed), settings)
    ev = Evaluator(law, _compact(law, "alphas") + _compact(law, "alpha_dots"))
    ref = _reference_fn(law)
    rhs = _plant_fns(plant)
    x0 = np.random.default_rng(seed).uniform(-0.8, 0.8, n)
    sol = solve_ivp(lambda t, x: rhs(t, x, np.sin(2 * t), 0.0), (0, 0.4), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success
    h = 1e-4
    for t in (0.1, 0.2, 0.3):
        vals = lambda tt: ev(sol.sol(tt), ref(tt), t=tt)  # noqa: E731
        fd = _ddt(vals, t, h)[: n - 1]
        exact = vals(t)[n - 1 :]
        # Truncation O(h^4) where alpha is smooth; O(h^2 |jump of alpha'''|) if a patch edge
        # |e| = w lies within h of t (measured ~1e-7 relative); dense-output noise ~1e-12/h.
        np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(exact).max()))


@pytest.mark.parametrize("n,gains", CASES)
@pytest.mark.parametrize("settings", [STANDARD, PAPER, RAW], ids=["standard", "paper", "raw"])
def test_closed_loop_error_dynamics(n, gains, settings):
    """With u = u*, D = Dhat: e_i' = -K_i(e_i) - c g_{i-1} e_{i-1} + g_i e_{i+1} (finite differences)."""
    if settings is RAW and n > 3:
        pytest.skip("raw mode is exercised up to n = 3")
    seed = 10 * n + gains
    plant = random_plant(n, seed, gains)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        law = derive(plant, random_reference(seed), settings)
    c = law.coupling
    E = sp.symbols(f"E1:{n + 1}", real=True)
    targets = []
    for i in range(1, n + 1):
        expr = -_K_expr(law, i, E[i - 1])
        if i > 1:
            expr -= c * plant.g[i - 2] * E[i - 2]
        if i < n:
            expr += plant.g[i - 1] * E[i]
        targets.append(expr.xreplace({k: sp.Float(v) for k, v in plant.parameters.items()}))
    target = sp.lambdify([plant.states, E], targets, "numpy")
    ev = Evaluator(law, _compact(law, "u_star") + _compact(law, "errors"))
    ref = _reference_fn(law)
    rhs = _plant_fns(plant)
    dist = lambda t: 0.3 * np.sin(3 * t)  # noqa: E731  (D = Dhat: the nominal loop)

    def closed(t, x):
        u = ev(x, ref(t), dhat=dist(t), t=t)[0]
        return rhs(t, x, u, dist(t))

    x0 = np.random.default_rng(seed + 1).uniform(-0.6, 0.6, n)
    sol = solve_ivp(closed, (0, 0.08), x0, method="DOP853", rtol=1e-11, atol=1e-11, dense_output=True)
    assert sol.success
    h = 1e-4
    for t in (0.03, 0.07):
        err = lambda tt: ev(sol.sol(tt), ref(tt), dhat=dist(tt), t=tt)[1:]  # noqa: E731
        fd = _ddt(err, t, h)
        want = np.array(target(sol.sol(t), err(t)), dtype=float)
        np.testing.assert_allclose(fd, want, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize(
    "n,settings",
    [(2, STANDARD), (2, PAPER), (2, RAW), pytest.param(3, STANDARD, marks=pytest.mark.slow)],
    ids=["2-standard", "2-paper", "2-raw", "3-standard"],
)
def test_graph_route_equals_direct_differentiation(n, settings):
    """The structural-CSE graph and plain sp.diff on explicit expressions agree (two routes)."""
    plant = random_plant(n, 7 + n, True)
    yr = random_reference(3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        fast = derive(plant, yr, settings)
        slow = derive(plant, yr, settings, cse=False)
    par = {k: sp.Float(v) for k, v in plant.parameters.items()}
    args = [*plant.states, *fast.ref_symbols, fast.dhat, fast.time]
    exprs_fast = [fast.u_star, *fast.alphas, *fast.alpha_dots, *fast.errors]
    exprs_slow = [slow.u_star, *slow.alphas, *slow.alpha_dots, *slow.errors]
    f_fast = sp.lambdify(args, [e.xreplace(par) for e in exprs_fast], "numpy", cse=True)
    f_slow = sp.lambdify(args, [e.xreplace(par) for e in exprs_slow], "numpy")
    graph = Evaluator(fast, exprs_fast)
    rng = np.random.default_rng(n)
    for _ in range(10):
        p = rng.uniform(-1.5, 1.5, len(args))
        a, b = np.array(f_fast(*p)), np.array(f_slow(*p))
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
        g = graph(p[:n], p[n : 2 * n + 1], dhat=p[2 * n + 1], t=p[2 * n + 2])
        np.testing.assert_allclose(g, a, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_patched_law_is_finite_at_zero_error_and_has_no_dirac(n):
    plant = random_plant(n, 40 + n, True)
    law = derive(plant, random_reference(1), STANDARD)
    for it in law.intermediates:
        assert not it.definition.has(sp.DiracDelta, sp.sign, sp.Derivative), it.latex
    if n <= 3:
        assert not law.u_star.has(sp.DiracDelta, sp.sign, sp.Derivative)
    # the point where every e_i = 0: x_1 = r_0, x_{i+1} = alpha_i
    ev_alpha = Evaluator(law, sum((_compact(law, k) for k in ("alphas", "alpha_dots", "u_star", "errors")), []))
    r = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2][: n + 1])
    x = np.zeros(n)
    x[0] = r[0]
    for i in range(1, n):
        x[i] = ev_alpha(x, r)[i - 1]
    vals = ev_alpha(x, r, dhat=0.1)
    assert np.all(np.isfinite(vals))
    np.testing.assert_allclose(vals[-n:], 0.0, atol=1e-12)
    # For n = 3 (sig^gamma2 patched too) the gradient of u* is finite there: u* is Lipschitz.
    # (For n = 2 it is not: alpha_1' holds |e_1|^(gamma2-1), so u* is only Hoelder with
    # exponent gamma2 - 1, as errata R4 assumes; see docs/derivation.md.)
    if n == 3:
        par = {k: sp.Float(v) for k, v in law.parameters.items()}
        args = [*plant.states, *law.ref_symbols, law.dhat, law.time]
        grad = sp.lambdify(args, [sp.diff(law.u_star, s).xreplace(par) for s in plant.states], "numpy", cse=True)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            gvals = np.array(grad(*x, *r, 0.1, 0.0), dtype=float)
        assert np.all(np.isfinite(gvals))


def test_raw_mode_warns_and_is_singular_at_zero_error():
    plant = random_plant(2, 5, False)
    with pytest.warns(SingularityWarning, match="unbounded near e_1 = 0"):
        law = derive(plant, 0, RAW)
    assert any("unbounded" in w for w in law.warnings)
    par = {k: sp.Float(v) for k, v in law.parameters.items()}
    # e_1 = 0 with x_2 away from alpha_1, so e_1' != 0: |e_1|^(gamma1-1) blows up
    u = law.u_star.xreplace(par).subs({plant.states[0]: 0, plant.states[1]: 1, law.dhat: 0})
    u = u.subs({r: 0 for r in law.ref_symbols})
    assert not sp.sympify(u).is_finite
    patched = derive(plant, 0, STANDARD)
    assert patched.warnings == ()
    v = patched.u_star.xreplace(par).subs({plant.states[0]: 0, plant.states[1]: 1, patched.dhat: 0})
    assert sp.sympify(v.subs({r: 0 for r in patched.ref_symbols})).is_finite


@pytest.mark.parametrize("n,gains", [(2, False), (3, True), pytest.param(4, True, marks=pytest.mark.slow)])
def test_filter_mode_compensated_errors(n, gains):
    """v_i' = -K_i(v_i) - c g_{i-1} v_{i-1} + g_i v_{i+1} exactly, hence V = sum v_i^2/2 decreases."""
    plant = random_plant(n, 60 + n, gains)
    settings = ControllerSettings(singularity="filter", filter_time_constant=0.02)
    law = derive(plant, random_reference(2), settings)
    assert len(law.filter_states) == 2 * (n - 1) and len(law.filter_rhs) == 2 * (n - 1)
    v = law.compensated_errors
    # v_i' along the closed loop, computed symbolically from the plant and filter dynamics
    rates = dict(zip(plant.states, plant.rhs(u=law.u_star, D=law.dhat)))
    rates.update(zip(law.filter_states, law.filter_rhs))
    rates.update({law.ref_symbols[k]: law.ref_symbols[k + 1] for k in range(n)})
    rates[law.time] = 1
    k1, k2, k3 = settings.gains_for(n)
    par = {k: sp.Float(val) for k, val in law.parameters.items()}
    args = [*plant.states, *law.ref_symbols, law.dhat, law.time, *law.filter_states]
    lhs, rhs = [], []
    for i in range(n):
        lhs.append(sum(sp.diff(v[i], s) * r for s, r in rates.items()))
        want = -(k1[i] * sig(v[i], settings.gamma1) + k2[i] * sig(v[i], settings.gamma2) + k3[i] * v[i])
        if i > 0:
            want -= plant.g[i - 1] * v[i - 1]
        if i < n - 1:
            want += plant.g[i] * v[i + 1]
        rhs.append(want)
    f = sp.lambdify(args, [e.xreplace(par) for e in lhs + rhs], "numpy")
    rng = np.random.default_rng(n)
    for _ in range(8):
        vals = np.array(f(*rng.uniform(-1, 1, len(args))), dtype=float)
        np.testing.assert_allclose(vals[:n], vals[n:], rtol=1e-9, atol=1e-9)
    # brief closed-loop simulation: V decreases, e_1 shrinks
    state_syms = [*plant.states, *law.filter_states]
    flow_exprs = [law.with_reference(rates[s].subs(law.dhat, 0)).xreplace(par) for s in state_syms]  # D = Dhat = 0
    flow = sp.lambdify([law.time, state_syms], flow_exprs, "numpy")
    V = sp.lambdify([law.time, state_syms], law.with_reference(sum(vi**2 for vi in v) / 2).xreplace(par), "numpy")
    e1 = sp.lambdify([law.time, state_syms], law.with_reference(law.errors[0]).xreplace(par), "numpy")
    x0 = np.random.default_rng(n + 5).uniform(-0.8, 0.8, n)
    init = sp.lambdify([law.ref_symbols, plant.states], [e.xreplace(par) for e in law.filter_initial], "numpy")
    r0 = [float(d.subs(law.time, 0)) for d in law.ref_derivatives]
    z0 = np.concatenate([x0, np.array(init(r0, x0), dtype=float)])
    # fixed-step RK4 (the loop is only Hoelder at v = 0, which stalls adaptive solvers)
    dt, steps = 2e-4, 2500
    z, Vs = z0, [V(0.0, z0)]
    for k in range(steps):
        t = k * dt
        f1 = np.array(flow(t, z), dtype=float)
        f2 = np.array(flow(t + dt / 2, z + dt / 2 * f1), dtype=float)
        f3 = np.array(flow(t + dt / 2, z + dt / 2 * f2), dtype=float)
        f4 = np.array(flow(t + dt, z + dt * f3), dtype=float)
        z = z + dt / 6 * (f1 + 2 * f2 + 2 * f3 + f4)
        Vs.append(V(t + dt, z))
    Vs = np.array(Vs)
    live = Vs[:-1] > 1e-8  # below that, RK4 on the non-Lipschitz sig^gamma1 may chatter
    assert np.all(np.diff(Vs)[live] <= 1e-9 * Vs[0])
    assert Vs[-1] < 1e-3 * Vs[0] + 1e-8
    # e_1 = v_1 + xi_1: the compensation xi_1 decays only at rate k_13 once the filter has settled
    assert abs(e1(steps * dt, z)) < abs(e1(0.0, z0))


def test_structure_and_contract():
    plant = random_plant(3, 1, True)
    law = derive(plant, random_reference(0), STANDARD)
    assert len(law.ref_symbols) == 4 and len(law.ref_derivatives) == 4
    assert len(law.errors) == 3 and len(law.alphas) == 2 and len(law.alpha_dots) == 2
    assert law.time is plant.time and law.dhat == sp.Symbol("Dhat", real=True)
    assert law.filter_states == () and law.parameters == dict(plant.parameters)
    x1 = plant.states[0]
    assert sp.simplify(law.with_reference(law.errors[0]) - (x1 - law.reference)) == 0
    assert sp.diff(law.ref_derivatives[1] - sp.diff(law.reference, law.time), law.time) == 0
    # alpha_i depends on x_1..x_i only; u* on Dhat
    for i, a in enumerate(law.alphas):
        assert not (a.free_symbols & set(plant.states[i + 1 :]))
        assert law.dhat not in a.free_symbols
    assert law.dhat in law.u_star.free_symbols
    assert law.patch_smoothness == 2
    kinds = {type(f) for f in law.u_star.atoms(PatchedSig)}
    assert kinds == {PatchedSig}


def test_bad_arguments():
    plant = random_plant(2, 3, False)
    with pytest.raises(ValueError, match="route"):
        derive(plant, 0, STANDARD, route="magic")
    with pytest.raises(DerivationError, match="coupling"):
        derive(plant, 0, ControllerSettings(coupling="other"))
    with pytest.raises(DerivationError, match="singularity"):
        derive(plant, 0, ControllerSettings(singularity="other"))
    with pytest.raises(DerivationError, match="reference"):
        derive(plant, sp.Symbol("q"), STANDARD)
    with pytest.raises(DerivationError, match="gamma2"):
        derive(random_plant(4, 3, False), 0, ControllerSettings(gamma2=3.5))


def test_derive_channels_one_law_per_channel():
    plant = random_plant(2, 9, True)
    problem = Problem("p", MultiChannelPlant.from_channel(plant), (random_reference(4),))
    laws = derive_channels(problem)
    assert len(laws) == 1 and laws[0].plant is plant
    assert laws[0].reference == problem.references[0]
