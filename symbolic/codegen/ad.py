"""The CasADi-AD derivation route: the law of Eqs. (18)-(25) without SymPy ``diff``.

An implementation independent of `symbolic.design.backstepping`: only ``f_i``, ``g_i``
and ``y_r`` are converted from SymPy; the recursion, ``K_i``, the sig patch (a Hermite
construction, not `symbolic.design.sig`'s Taylor one) and all derivatives are CasADi, so
the two routes check each other. The result is the same `LawFunctions` as the SymPy
route's `symbolic.codegen.laws.law_functions`.
"""
from __future__ import annotations

from typing import Optional, Union

import casadi as ca
import sympy as sp

from ..design.rules import patch_plan
from ..errors import DerivationError
from ..problem.expressions import as_sympy
from ..problem.plant import StrictFeedbackPlant
from ..problem.settings import ControllerSettings
from ..problem.smoothness import check_law_derivatives
from .convert import SympyToCasadi
from .laws import LawFunctions, _assemble, _parameter_values


def _sig_raw(e: ca.SX, a: float) -> ca.SX:
    """``sig(e, a) = |e|^a sgn(e)``; never a fractional power of a negative number."""
    return ca.sign(e) * ca.constpow(ca.fabs(e), a)


def _falling(a: float, d: int) -> float:
    out = 1.0
    for j in range(d):
        out *= a - j
    return out


def patch_coefficients_hermite(a: float, w: float, smoothness: int) -> tuple:
    """Coefficients ``c_j`` of the odd patch ``s(e) = sum_{j<=m} c_j e^(2j+1)``.

    Solved as a Hermite interpolation problem: ``s^(d)(w) = sig^(d)(w, a)`` for
    ``d = 0..m`` (errata R5; ``m = 1`` is the errata's cubic, ``m = 2`` its
    quintic). Written with ``c_j = b_j w^(a - 2j - 1)``, the system for ``b`` is
    ``sum_j (2j+1)_d b_j = (a)_d`` with falling factorials, independent of ``w``.
    This is a separate construction from `symbolic.design.sig.patch_coefficients` (a Taylor
    polynomial in ``e^2``), so the two routes check each other.

    Parameters
    ----------
    a : float
        Exponent of ``sig(e, a) = |e|^a sgn(e)``.
    w : float
        Patch half-width ``varpi > 0`` (the matching point ``e = w``).
    smoothness : int
        ``m >= 1``: derivatives ``0..m`` match at ``w``, so the patched function is
        ``C^m``.

    Returns
    -------
    tuple of float
        ``c_0 .. c_m``.

    Raises
    ------
    ValueError
        If ``smoothness < 1``.
    """
    import numpy as np

    m = int(smoothness)
    if m < 1:
        raise ValueError(f"smoothness must be >= 1, got {smoothness}")
    A = np.array([[_falling(2 * j + 1, d) for j in range(m + 1)] for d in range(m + 1)])
    rhs = np.array([_falling(a, d) for d in range(m + 1)])
    b = np.linalg.solve(A, rhs)
    return tuple(float(b[j]) * w ** (a - 2 * j - 1) for j in range(m + 1))


def _patch_poly(e: ca.SX, a: float, w: float, smoothness: int) -> ca.SX:
    """The odd polynomial of `patch_coefficients_hermite`, evaluated at ``e``."""
    coeffs = patch_coefficients_hermite(a, w, smoothness)
    e2 = e * e
    acc = ca.SX(coeffs[-1])
    for cj in reversed(coeffs[:-1]):  # Horner in e^2
        acc = acc * e2 + cj
    return acc * e


def _sig_patched(e: ca.SX, a: float, w: float, smoothness: int) -> ca.SX:
    """``sig(e, a)`` outside ``|e| < w``, the polynomial patch inside.

    The outer branch is evaluated at ``w`` when unselected, so neither its value nor
    its derivatives can be infinite at ``e = 0`` (SX ``if_else`` evaluates both).
    """
    inside = ca.fabs(e) < w
    e_out = ca.if_else(inside, w, e)
    return ca.if_else(inside, _patch_poly(e, a, w, smoothness), _sig_raw(e_out, a))


def derive_ad(
    plant: StrictFeedbackPlant,
    reference: Union[sp.Expr, float],
    settings: Optional[ControllerSettings] = None,
    patch_smoothness: Optional[int] = None,
) -> LawFunctions:
    """Derive the law with CasADi: ``alpha_{i-1}'`` by forward-mode AD.

    An implementation independent of `symbolic.design.backstepping`: only ``f_i``, ``g_i``
    and ``y_r`` are converted from SymPy; the recursion, ``K_i``, the sig patch and
    all derivatives are CasADi. With ``e_1 = x_1 - y_r``, ``e_i = x_i - alpha_{i-1}``::

        alpha_i = (-f_i + alpha_{i-1}' - K_i(e_i) - c g_{i-1} e_{i-1}) / g_i
        u*      = (-f_n + alpha_{n-1}' - dhat - K_n(e_n) - c g_{n-1} e_{n-1}) / g_n

    (Eqs. (21)-(25) with input gains; ``c = 1`` for ``coupling = "standard"``,
    ``0`` for ``"paper"``), and ``alpha_{i-1}' = d alpha_{i-1}/d(x, r, t) . (x_known',
    r_{k+1}, 1)``, the exact total derivative along the known dynamics.

    Parameters
    ----------
    plant : StrictFeedbackPlant
        The channel; parameters are replaced by their nominal values.
    reference : sympy.Expr or float
        ``y_r(t)`` in ``plant.time``; its derivatives are taken by CasADi AD as well.
    settings : ControllerSettings, optional
        Gains, exponents, coupling and singularity handling; default
        ``ControllerSettings()``.
    patch_smoothness : int, optional
        ``m`` of the ``C^m`` patch; default `default_patch_smoothness`.

    Returns
    -------
    LawFunctions
        ``route = "ad"``, without filter Functions.

    Raises
    ------
    DerivationError
        For ``singularity = "filter"`` (it has no ``alpha'`` to differentiate; use
        the SymPy route), an unknown coupling, ``patch_width <= 0`` in patched mode,
        or a ``gamma2 >= 3`` that would need a patch (`patch_plan`).
    ValueError
        If a gain tuple is too short for the channel order
        (`ControllerSettings.gains_for`).
    """
    settings = settings or ControllerSettings()
    reference_expr, plan = _checked_plan(plant, reference, settings, patch_smoothness)
    n = plant.n
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    r = ca.SX.sym("r", n + 1)
    dhat = ca.SX.sym("dhat")
    alphas, u, errors = _recursion(plant, settings, plan, t, x, r, dhat)
    r_of_t = _reference_derivatives(plant, reference_expr, t)
    return _assemble("ad", t, r, x, dhat, None, r_of_t, alphas, u, ca.vertcat(*errors))


def _checked_plan(
    plant: StrictFeedbackPlant, reference: Union[sp.Expr, float], settings: ControllerSettings, patch_smoothness: Optional[int]
) -> tuple:
    """The reference as SymPy and the patch plan, after every check `derive_ad` documents."""
    if settings.singularity == "filter":
        raise DerivationError("the AD route derives 'patched' and 'raw' laws; use route='sympy' for 'filter'")
    if settings.coupling not in ("standard", "paper"):
        raise DerivationError(f"unknown coupling {settings.coupling!r}")
    n = plant.n
    settings.gains_for(n)  # a gain tuple too short for the order fails here, before any work
    reference_expr = as_sympy(reference, "reference", {"t": plant.time, **{str(p): p for p in plant.parameters}})
    # CasADi's AD would differentiate fabs/sign silently (sign, then 0): refuse at the field
    check_law_derivatives(plant, reference_expr, settings.singularity)
    if settings.singularity != "patched":
        return reference_expr, ((None, None),) * n
    if not settings.patch_width > 0:
        raise DerivationError(f"controller.patch_width: must be positive, got {settings.patch_width}")
    return reference_expr, patch_plan(n, settings.gamma1, settings.gamma2, patch_smoothness)


def _recursion(
    plant: StrictFeedbackPlant, settings: ControllerSettings, plan: tuple, t: ca.SX, x: ca.SX, r: ca.SX, dhat: ca.SX
) -> tuple:
    """``(alphas, u, errors)`` of Eqs. (18)-(25), every ``alpha_{i-1}'`` by forward-mode AD."""
    n = plant.n
    k1, k2, k3 = settings.gains_for(n)
    g1, g2, w = settings.gamma1, settings.gamma2, settings.patch_width
    c = 1.0 if settings.coupling == "standard" else 0.0

    def sig(e: ca.SX, a: float, smooth: Optional[int]) -> ca.SX:
        return _sig_raw(e, a) if smooth is None else _sig_patched(e, a, w, smooth)

    def K(i: int, e: ca.SX) -> ca.SX:
        m1, m2 = plan[i]
        return k1[i] * sig(e, g1, m1) + k2[i] * sig(e, g2, m2) + k3[i] * e

    mapping: dict = {plant.time: t, **_parameter_values(plant)}
    mapping.update({s: x[k] for k, s in enumerate(plant.states)})
    conv = SympyToCasadi(mapping, "plant")
    f = [conv(e, f"plant.f[{i}]") for i, e in enumerate(plant.f)]
    g = [conv(e, f"plant.g[{i}]") for i, e in enumerate(plant.g)]
    # Known rates x_j' = g_j x_{j+1} + f_j (j < n); alpha_{i-1} never depends on x_n.
    xdot = ca.vertcat(*[g[j] * x[j + 1] + f[j] for j in range(n - 1)], ca.SX(0.0))
    rdot = ca.vertcat(r[1:], ca.SX(0.0))
    z_all = ca.vertcat(x, r, t)
    seed = ca.vertcat(xdot, rdot, ca.SX(1.0))

    alphas: list = []
    errors: list = []
    prev = r[0]  # alpha_0 = y_r, so e_1 = x_1 - y_r and alpha_0' = y_r'
    for i in range(n):
        e = x[i] - prev
        errors.append(e)
        prev_dot = ca.jtimes(prev, z_all, seed)
        coupling = c * g[i - 1] * errors[i - 1] if i > 0 else 0.0
        num = -f[i] + prev_dot - K(i, e) - coupling
        if i == n - 1:
            u = (num - dhat) / g[i]
        else:
            prev = num / g[i]
            alphas.append(prev)
    return alphas, u, errors


def _reference_derivatives(plant: StrictFeedbackPlant, reference: sp.Expr, t: ca.SX) -> ca.SX:
    """``r(t) = (y_r, y_r', ..., y_r^(n))`` in ``t``, the derivatives by CasADi AD."""
    tr = ca.SX.sym("t")
    ref_conv = SympyToCasadi({plant.time: tr, **_parameter_values(plant)}, "reference")
    ref = [ref_conv(reference)]
    for _ in range(plant.n):
        ref.append(ca.jacobian(ref[-1], tr))
    return ca.substitute(ca.vertcat(*ref), tr, t)


__all__ = ["patch_coefficients_hermite", "derive_ad"]
