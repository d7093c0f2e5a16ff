"""SymPy -> CasADi conversion, the AD derivation route and C emission.

References used: SymPy's own numeric evaluation (an independent implementation of
every operation), central finite differences along the nominal closed loop, the
analytic error dynamics ``e_i' = g_i e_{i+1} - K_i(e_i) - c g_{i-1} e_{i-1}``, and
the patch's matching conditions from errata R5.
"""
from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from _random_plants import random_plant
from symbolic.codegen.ad import derive_ad, patch_coefficients_hermite
from symbolic.codegen.emit import emit_c
from symbolic.codegen.laws import LawFunctions, check_identifier, expr_function, stacked_u_star
from symbolic.design.rules import patch_plan
from symbolic.codegen.convert import ConversionError, SympyToCasadi, convert, convert_cse
from symbolic.codegen.compiler import find_compiler
from symbolic.errors import DerivationError, InputError
from symbolic.problem.plant import TIME, MultiChannelPlant, StrictFeedbackPlant
from symbolic.problem.settings import ControllerSettings

x, y = sp.symbols("x y", real=True)
X, Y = ca.SX.sym("x"), ca.SX.sym("y")


def _casadi_eval(expr, point):
    f = ca.Function("f", [X, Y], [convert(expr, {x: X, y: Y})])
    return float(f(*point))


# ---------------------------------------------------------------------------- converter
CASES = [
    x * y / (1 + x**2) - 3 * x**3 + y**-2,
    sp.sin(x) * sp.cos(y) + sp.tan(x / 3) + sp.exp(-(x**2)) + sp.log(1 + y**2),
    sp.sqrt(1 + x**2) + sp.tanh(x) + sp.sinh(y / 2) + sp.cosh(x / 2),
    sp.atan(x) + sp.asin(x / 10) + sp.acos(y / 10) + sp.atan2(y, x),
    sp.Abs(x) * sp.sign(y) + sp.Min(x, y, 0.5) - sp.Max(x, 2 * y),
    sp.Piecewise((x**2, x < -0.5), (y, sp.And(x >= -0.5, y > 0)), (sp.pi * x, True)),
    (x**2 + 1) ** sp.Rational(1, 3) + sp.Abs(y) ** 1.7 + sp.Rational(7, 3) * sp.E,
    sp.Piecewise((1, sp.Or(x > 1, sp.Not(y < 2))), (0, True)) + x**7,
]


@pytest.mark.parametrize("k", range(len(CASES)))
def test_converter_matches_sympy_at_random_points(k):
    rng = np.random.default_rng(k)
    expr = CASES[k]
    for _ in range(8):
        px, py = rng.uniform(-2, 2, size=2)
        ref = float(expr.subs({x: px, y: py}).evalf(30))
        assert _casadi_eval(expr, (px, py)) == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_integer_power_of_negative_base_is_exact():
    f = ca.Function("f", [X], [convert(x**5 - x**-3, {x: X})])
    assert float(f(-2.0)) == pytest.approx(-32.0 + 1 / 8, rel=1e-15)


@pytest.mark.parametrize(
    "expr, match",
    [
        (x ** sp.Rational(1, 3), "not provably nonnegative"),
        (sp.Symbol("q") * x, "unknown symbol q"),
        (sp.DiracDelta(x), "no numeric counterpart"),
        (sp.gamma(x), "unsupported operation gamma"),
        (x**100, "larger than 64"),
        (x * sp.oo, "finite"),
        (sp.Piecewise((x, x > 0)), "final `True` branch"),
    ],
)
def test_converter_rejects_unsafe_or_unknown(expr, match):
    with pytest.raises(ConversionError, match=match) as info:
        convert(expr, {x: X}, field="plant.f[1]")
    assert info.value.field == "plant.f[1]"


def test_shared_subtrees_convert_once():
    big = sp.sin(x * y + sp.exp(x)) * (1 + y**2)
    expr = big**2 + sp.cos(big) + big / (3 + x**2)
    conv = SympyToCasadi({x: X, y: Y})
    seen: dict = {}
    dispatch = conv._dispatch

    def counting(node, guard):
        seen[node] = seen.get(node, 0) + 1
        return dispatch(node, guard)

    conv._dispatch = counting
    conv(expr)
    assert seen[big] == 1 and max(seen.values()) == 1  # `big` occurs three times
    assert conv.cache_size <= len(set(sp.preorder_traversal(expr)))


def _patched_sig_derivative(e, a, w):
    """d/de of the C1-patched sig, written as a SymPy Piecewise whose outer branch
    contains |e|^(a-1), infinite at e = 0 (the hazardous pattern of derived laws)."""
    inner = (3 - a) / 2 * w ** (a - 1) - 3 * (1 - a) / 2 * w ** (a - 3) * e**2
    return sp.Piecewise((inner, sp.Abs(e) < w), (a * sp.Abs(e) ** (a - 1), True))


def test_unselected_singular_branch_leaks_no_nan_into_values_gradients_hessians():
    a, w = sp.Float(0.6), sp.Float(0.02)
    # A product and a quotient around the singular branch, like alpha' in u*.
    expr = y * _patched_sig_derivative(x, a, w) + sp.Piecewise((x, sp.Abs(x) < w), (1 / x, True))
    v = ca.vertcat(X, Y)
    val = convert(expr, {x: X, y: Y})
    fun = ca.Function("f", [v], [val, ca.gradient(val, v), ca.hessian(val, v)[0]])
    for px in (-1.0, 0.0, 1.0):
        out = [np.array(o, dtype=float) for o in fun([px, 2.0])]
        assert all(np.all(np.isfinite(o)) for o in out), (px, out)
        ref = float(expr.subs({x: px, y: 2.0}))
        assert out[0].item() == pytest.approx(ref, rel=1e-13)
    # At 0 the inner branch is selected: value 0 + 0, d/dx = y*0 + 1, d/dy = inner(0).
    val0, grad0, _ = (np.array(o, dtype=float) for o in fun([0.0, 2.0]))
    inner0 = float((3 - a) / 2 * w ** (a - 1))
    assert grad0.ravel() == pytest.approx([1.0, inner0], rel=1e-13)


def test_cse_path_equals_plain_path_and_stays_guarded():
    w = sp.Float(0.02)
    hazard = sp.Piecewise((0, sp.Abs(x) < w), (sp.Abs(x) ** sp.Float(-0.4), True))
    exprs = [
        y * _patched_sig_derivative(x, sp.Float(0.6), w) + sp.sin(x * y) ** 2,
        sp.sin(x * y) * hazard + x * sp.Abs(x) ** sp.Float(-0.4) * 0 + sp.Abs(x),
    ]
    reps, reduced = sp.cse(exprs)
    assert reps, "the case must exercise hoisted subexpressions"
    plain = ca.Function("p", [X, Y], [convert(exprs, {x: X, y: Y})])
    fast = ca.Function("c", [X, Y], [convert_cse(reps, reduced, {x: X, y: Y})])
    rng = np.random.default_rng(3)
    for px, py in rng.uniform(-1, 1, size=(6, 2)):
        np.testing.assert_allclose(np.array(fast(px, py)), np.array(plain(px, py)), rtol=1e-14)
    v = ca.vertcat(X, Y)
    first = convert_cse(reps, reduced, {x: v[0], y: v[1]})[0]
    at_zero = ca.Function("h", [v], [first, ca.gradient(first, v)])([0.0, 2.0])
    assert all(np.all(np.isfinite(np.array(o, dtype=float))) for o in at_zero)


# ---------------------------------------------------------------------------- names, expr_function
@pytest.mark.parametrize("bad", ["a*/ int injected = 1; /*", 'x"', "__x", "1x", "double", "lambda", "", "x" * 40, "name\n", "x\n/* */"])
def test_identifiers_are_validated(bad):
    with pytest.raises(InputError, match="not allowed|keyword"):
        check_identifier(bad, "io")


def test_expr_function_evaluates_and_rejects_injected_names():
    a = sp.Symbol("a")
    f = expr_function("dyn", {"xdot": [y, a * sp.sin(x)], "energy": [x**2 + y**2]}, {"t": [TIME], "x": [x, y]}, {a: 2.0})
    assert f.name_in() == ["t", "x"] and f.name_out() == ["xdot", "energy"]
    out = f(t=0.0, x=[0.5, -1.0])
    np.testing.assert_allclose(np.array(out["xdot"]).ravel(), [-1.0, 2 * np.sin(0.5)], rtol=1e-15)
    with pytest.raises(InputError, match="not allowed"):
        expr_function("dyn", [x], {"x*/ evil /*": [x]})


# ---------------------------------------------------------------------------- AD route
def _sig_np(e, a, w, smooth):
    """Reference sig / patch in NumPy (errata R5 formulas; m = 1, 2 only)."""
    if smooth is None or abs(e) >= w:
        return np.sign(e) * abs(e) ** a
    if smooth == 1:
        return (3 - a) / 2 * w ** (a - 1) * e - (1 - a) / 2 * w ** (a - 3) * e**3
    if smooth == 2:
        return (3 - a) * (5 - a) / 8 * w ** (a - 1) * e - (5 - a) * (1 - a) / 4 * w ** (a - 3) * e**3 + (3 - a) * (1 - a) / 8 * w ** (a - 5) * e**5
    coeffs = patch_coefficients_hermite(a, w, smooth)
    return sum(c * e ** (2 * j + 1) for j, c in enumerate(coeffs))


def _closed_loop_residual(plant, law: LawFunctions, settings, t0, x0, dhat, h=1e-6):
    """Max relative mismatch between FD e' along the nominal loop and the target dynamics."""
    n = plant.n
    params = plant.parameters
    u_val = float(law.u_star(t0, x0, dhat))
    rhs = [sp.lambdify((TIME, plant.states), e.subs(params), "numpy") for e in plant.rhs(u=u_val, D=dhat)]
    xdot = np.array([float(fn(t0, x0)) for fn in rhs])
    gs = [float(sp.lambdify((TIME, plant.states), gi.subs(params))(t0, x0)) for gi in plant.g]
    e = lambda tt, xx: np.array(law.errors(tt, xx, dhat), dtype=float).ravel()
    e_dot = (e(t0 + h, x0 + h * xdot) - e(t0 - h, x0 - h * xdot)) / (2 * h)
    e0 = e(t0, x0)
    k1, k2, k3 = settings.gains_for(n)
    plan = patch_plan(n, settings.gamma1, settings.gamma2) if settings.singularity == "patched" else ((None, None),) * n
    c = 1.0 if settings.coupling == "standard" else 0.0
    target = np.empty(n)
    for i in range(n):
        s1, s2 = plan[i]
        K = k1[i] * _sig_np(e0[i], settings.gamma1, settings.patch_width, s1)
        K += k2[i] * _sig_np(e0[i], settings.gamma2, settings.patch_width, s2) + k3[i] * e0[i]
        target[i] = -K - (c * gs[i - 1] * e0[i - 1] if i else 0.0) + (gs[i] * e0[i + 1] if i < n - 1 else 0.0)
    scale = np.maximum(1.0, np.abs(target))
    return float(np.max(np.abs(e_dot - target) / scale))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("coupling", ["standard", "paper"])
def test_ad_route_gives_the_designed_error_dynamics(n, coupling):
    rng = np.random.default_rng(100 + n)
    for gains, mode in ((True, "patched"), (False, "raw")):
        plant = random_plant(n, seed=n + 7 * gains, gains=gains)
        settings = ControllerSettings(k1=(2.0, 3.0, 1.5, 2.5, 2.0), k2=(1.0,), k3=(1.5,), coupling=coupling, singularity=mode)
        law = derive_ad(plant, 0.5 * sp.sin(TIME) + 0.1 * TIME, settings)
        for _ in range(3):
            x0 = rng.uniform(-1, 1, size=n)
            # Keep every e_i away from the patch boundary |e| = w and from 0 (raw mode).
            e = np.array(law.errors(0.4, x0, 0.0), dtype=float).ravel()
            if np.any(np.abs(np.abs(e) - settings.patch_width) < 1e-3) or np.any(np.abs(e) < 1e-3):
                continue
            assert _closed_loop_residual(plant, law, settings, 0.4, x0, dhat=0.2) < 2e-6


def test_hermite_patch_equals_the_audit_cubic_quintic_and_sig_module_coefficients():
    from symbolic.design.patch import patch_coefficients

    for a, w in ((0.6, 0.02), (1.4, 0.05), (0.3, 0.1)):
        cubic = ((3 - a) / 2 * w ** (a - 1), -(1 - a) / 2 * w ** (a - 3))
        quintic = ((3 - a) * (5 - a) / 8 * w ** (a - 1), -(5 - a) * (1 - a) / 4 * w ** (a - 3), (3 - a) * (1 - a) / 8 * w ** (a - 5))
        np.testing.assert_allclose(patch_coefficients_hermite(a, w, 1), cubic, rtol=1e-12)
        np.testing.assert_allclose(patch_coefficients_hermite(a, w, 2), quintic, rtol=1e-12)
        for m in (3, 4):
            ref = [float(c) for c in patch_coefficients(sp.Float(a), sp.Float(w), m)]
            np.testing.assert_allclose(patch_coefficients_hermite(a, w, m), ref, rtol=1e-10)


def test_patch_matches_sig_at_the_band_edge():
    from symbolic.codegen.ad import _patch_poly, _sig_raw

    e = ca.SX.sym("e")
    for smooth in (1, 2, 3, 4):
        for a in (0.3, 0.6, 1.4):
            poly, sig = _patch_poly(e, a, 0.05, smooth), _sig_raw(e, a)
            d_poly, d_sig = [poly], [sig]
            for _ in range(smooth):
                d_poly.append(ca.jacobian(d_poly[-1], e))
                d_sig.append(ca.jacobian(d_sig[-1], e))
            f = ca.Function("f", [e], [ca.vertcat(*d_poly) - ca.vertcat(*d_sig)])
            for edge in (0.05, -0.05):
                assert np.max(np.abs(np.array(f(edge)))) < 1e-9 * 0.05 ** (a - smooth)


@pytest.mark.parametrize("n, gamma2, orders", [(2, 3.0, 3), (3, 3.0, 3), (3, 1.4, 2)])
def test_patched_ad_law_is_finite_with_finite_derivatives_at_zero_error(n, gamma2, orders):
    """Values, gradients (and Hessians where the law is C^2) stay finite at e = 0.

    gamma2 = 3 makes sig(e, gamma2) = e^3 a polynomial, so only the gamma1 patch
    matters and u* is smooth at e = 0. With gamma2 = 1.4 and n = 3, K_n(e_n) keeps an
    unpatched sig(e_n, 1.4) (the policy patches gamma2 only in steps i < n), whose
    second derivative is genuinely unbounded at e_n = 0: only values and gradients.
    """
    plant = random_plant(n, seed=5)
    law = derive_ad(plant, sp.Integer(0), ControllerSettings(gamma2=gamma2))
    xs = ca.SX.sym("x", n)
    u = law.u_star(0.0, xs, 0.0)
    outs = [u, ca.gradient(u, xs), ca.hessian(u, xs)[0]][:orders]
    f = ca.Function("f", [xs], outs)
    for v in (-1.0, 0.0, 1.0):
        point = np.zeros(n)
        point[0] = v  # e_1 = x_1 - 0 passes through 0, the singular set of the raw law
        assert all(np.all(np.isfinite(np.array(o, dtype=float))) for o in f(point)), v


def test_raw_ad_law_is_singular_at_zero_error_as_the_audit_says():
    plant = random_plant(2, seed=1, gains=False)
    law = derive_ad(plant, sp.Integer(0), ControllerSettings(singularity="raw"))
    assert not np.isfinite(float(law.u_star(0.0, [0.0, 1.0], 0.0)))


def test_reference_variant_agrees_with_time_variant():
    plant = random_plant(3, seed=2)
    law = derive_ad(plant, sp.sin(2 * TIME) * sp.exp(-TIME / 5), ControllerSettings())
    t0 = 0.7
    r = np.array(law.reference(t0), dtype=float).ravel()
    yr = sp.sin(2 * TIME) * sp.exp(-TIME / 5)
    np.testing.assert_allclose(r, [float(sp.diff(yr, TIME, k).subs(TIME, t0)) for k in range(4)], rtol=1e-13)
    x0 = [0.3, -0.2, 0.5]
    assert float(law.u_star_r(t0, r, x0, 0.1)) == pytest.approx(float(law.u_star(t0, x0, 0.1)), rel=1e-13)


def test_ad_route_refuses_filter_mode():
    with pytest.raises(DerivationError, match="filter"):
        derive_ad(random_plant(2, 0), 0, ControllerSettings(singularity="filter"))


# ---------------------------------------------------------------------------- SymPy route vs AD route
@pytest.mark.filterwarnings("ignore:singularity='raw'")
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_sympy_route_and_ad_route_agree(n):
    import symbolic.design.backstepping as backstepping
    from symbolic.codegen.laws import law_functions

    rng = np.random.default_rng(200 + n)
    for gains, mode, coupling in ((True, "patched", "standard"), (False, "raw", "paper"), (True, "raw", "standard"), (False, "patched", "paper")):
        plant = random_plant(n, seed=3 * n + gains, gains=gains)
        settings = ControllerSettings(k1=(2.0,), k2=(1.5,), k3=(1.0, 2.0, 1.5, 1.0, 2.0), coupling=coupling, singularity=mode)
        ref = 0.5 * sp.sin(TIME)
        sym = law_functions(backstepping.derive(plant, ref, settings))
        ad = derive_ad(plant, ref, settings)
        for _ in range(4):
            t0, x0, dh = rng.uniform(0, 2), rng.uniform(-1, 1, size=n), rng.uniform(-1, 1)
            a = float(sym.u_star(t0, x0, dh))
            b = float(ad.u_star(t0, x0, dh))
            assert a == pytest.approx(b, rel=1e-10, abs=1e-10), (n, gains, mode, coupling)
            for fa, fb in zip(sym.alphas, ad.alphas):
                assert float(fa(t0, x0, dh)) == pytest.approx(float(fb(t0, x0, dh)), rel=1e-10, abs=1e-10)


# ---------------------------------------------------------------------------- C emission
needs_gcc = pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")


@needs_gcc
def test_emitted_c_compiles_loads_and_matches_the_vm(tmp_path):
    plant = random_plant(3, seed=11)
    law = derive_ad(plant, 0.5 * sp.sin(TIME), ControllerSettings())
    path = emit_c(law, tmp_path / "out")
    assert path.name == "u_star.c" and (tmp_path / "out" / "u_star.h").exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["u_star.c", "u_star.h"]
    lib = tmp_path / "libu_star.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-o", str(lib), str(path), "-lm"], check=True)
    ext = ca.external("u_star", str(lib))
    assert ext.name_in() == ["t", "x", "dhat"] and ext.name_out() == ["u"]
    assert ext.size_in(1) == (3, 1) and ext.size_in(0) == (1, 1) and ext.size_in(2) == (1, 1)
    rng = np.random.default_rng(0)
    for _ in range(20):
        t0, x0, dh = rng.uniform(0, 5), rng.uniform(-2, 2, size=3), rng.uniform(-1, 1)
        vm, c = float(law.u_star(t0, x0, dh)), float(ext(t0, x0, dh))
        assert c == pytest.approx(vm, rel=1e-12, abs=1e-12)


def test_emit_c_leaves_nothing_on_error(tmp_path):
    law = derive_ad(random_plant(2, seed=1), 0, ControllerSettings())
    with pytest.raises(InputError, match="not allowed"):
        emit_c(law, tmp_path / "out", name="u*/evil/*")
    assert not (tmp_path / "out").exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        emit_c(law, tmp_path / "file")
    assert (tmp_path / "file").read_text() == "x"


def test_stacked_u_star_applies_the_input_map():
    q1, q2, w1, w2 = sp.symbols("q1 q2 w1 w2", real=True)
    v1, v2 = sp.symbols("v1 v2", real=True)
    ch1 = StrictFeedbackPlant((q1, w1), v1, (0, 0))
    ch2 = StrictFeedbackPlant((q2, w2), v2, (0, 0))
    m = sp.Symbol("m")
    u1, u2, d1, d2 = sp.symbols("u1 u2 d1 d2")
    plant = MultiChannelPlant(
        name="two",
        channels=(ch1, ch2),
        states=(q1, w1, q2, w2),
        inputs=(u1, u2),
        disturbances=(d1, d2),
        rhs=(w1, (u1 + d1) / m, w2, (u2 + d2) / m),
        input_map=(m * v1, m * v2 + q1),
        inverse_input_map=(u1 / m, (u2 - q1) / m),
        lumped_disturbance=(d1 / m, d2 / m),
        parameters={m: 2.0},
    )
    s = ControllerSettings()
    laws = [derive_ad(ch, sp.sin(TIME), s) for ch in plant.channels]
    f = stacked_u_star(plant, laws)
    assert f.name_in() == ["t", "x", "dhat"] and f.name_out() == ["u"]
    xv, dh = np.array([0.1, 0.2, -0.3, 0.4]), np.array([0.5, -0.5])
    u = np.array(f(0.3, xv, dh), dtype=float).ravel()
    v1n = float(laws[0].u_star(0.3, xv[:2], dh[0]))
    v2n = float(laws[1].u_star(0.3, xv[2:], dh[1]))
    np.testing.assert_allclose(u, [2.0 * v1n, 2.0 * v2n + 0.1], rtol=1e-14)


# ---------------------------------------------------------------------------- converter on real derived laws
@pytest.mark.parametrize("mode", ["patched", "filter"])
def test_law_functions_match_sympy_evaluation_of_the_derived_law(mode):
    import symbolic.design.backstepping as backstepping
    from symbolic.codegen.laws import law_functions

    plant = random_plant(3, seed=1)
    law = backstepping.derive(plant, 0.5 * sp.sin(TIME), ControllerSettings(singularity=mode))
    fns = law_functions(law)
    assert fns.n_filter == len(law.filter_states)
    rng = np.random.default_rng(9)
    for _ in range(4):
        t0, x0, dh = rng.uniform(0, 2), rng.uniform(-1, 1, size=3), rng.uniform(-1, 1)
        z0 = rng.uniform(-1, 1, size=fns.n_filter)
        subs = {law.time: t0, law.dhat: dh, **law.parameters}
        subs.update(dict(zip(plant.states, x0)))
        subs.update(dict(zip(law.filter_states, z0)))
        ref = float(law.with_reference(law.u_star).subs(subs).evalf(30))
        args = (t0, x0, dh, z0) if fns.has_filter else (t0, x0, dh)
        assert float(fns.u_star(*args)) == pytest.approx(ref, rel=1e-11, abs=1e-11)
        if fns.has_filter:
            zdot = [float(law.with_reference(e).subs(subs).evalf(30)) for e in law.filter_rhs]
            np.testing.assert_allclose(np.array(fns.filter_rhs(*args)).ravel(), zdot, rtol=1e-11, atol=1e-11)


def test_converted_patched_law_has_finite_gradient_at_zero_error():
    import symbolic.design.backstepping as backstepping
    from symbolic.codegen.laws import law_functions

    plant = random_plant(3, seed=5)
    fns = law_functions(backstepping.derive(plant, sp.Integer(0), ControllerSettings(gamma2=3.0)))
    xs = ca.SX.sym("x", 3)
    u = fns.u_star(0.0, xs, 0.0)
    f = ca.Function("f", [xs], [u, ca.gradient(u, xs), ca.hessian(u, xs)[0]])
    for v in (-1.0, 0.0, 1.0):
        assert all(np.all(np.isfinite(np.array(o, dtype=float))) for o in f([v, 0.0, 0.0])), v
