"""Settling-time lemmas: Lemma 1 (Eq. 2), the tight bound T*, the practical bound.

All functions take the constants of ``V' <= -a V^p - b V^q (+ delta)`` with
``0 < p < 1 < q`` and ``a, b > 0`` and return plain floats (pure `math`, so that
``ftcontrol check`` starts fast).
"""
from __future__ import annotations

import math

from symbolic.design import lyapunov_exponents


def _check(a: float, b: float, p: float, q: float) -> None:
    if not (a > 0 and b > 0):
        raise ValueError(f"need a > 0 and b > 0, got a={a}, b={b}")
    if not (0 < p < 1 < q):
        raise ValueError(f"need 0 < p < 1 < q, got p={p}, q={q}")


def t_l1(a: float, b: float, p: float, q: float) -> float:
    """Lemma 1's bound ``1/(a(1-p)) + 1/(b(q-1))`` (Eq. 2; Polyakov 2012).

    Parameters
    ----------
    a, b : float
        Decay constants, ``a, b > 0``.
    p, q : float
        Exponents, ``0 < p < 1 < q``.

    Returns
    -------
    float
        ``T_L1``, in the time unit of ``V'``.

    Raises
    ------
    ValueError
        If ``a <= 0``, ``b <= 0`` or not ``0 < p < 1 < q``.
    """
    _check(a, b, p, q)
    return 1.0 / (a * (1.0 - p)) + 1.0 / (b * (q - 1.0))


def t_star(a: float, b: float, p: float, q: float) -> float:
    """Least settling-time bound implied by ``V' <= -a V^p - b V^q`` (errata A2).

    ``T* = int_0^inf dV/(a V^p + b V^q) = pi/sin(pi m) (a/b)^m / (a (q-p))`` with
    ``m = (1-p)/(q-p)`` (Aldana-Lopez et al., IJRNC 2019). Always ``T* <= T_L1``.

    Parameters
    ----------
    a, b : float
        Decay constants, ``a, b > 0``.
    p, q : float
        Exponents, ``0 < p < 1 < q``.

    Returns
    -------
    float
        ``T*``.

    Raises
    ------
    ValueError
        If ``a <= 0``, ``b <= 0`` or not ``0 < p < 1 < q``.
    """
    _check(a, b, p, q)
    m = (1.0 - p) / (q - p)
    return math.pi / math.sin(math.pi * m) * (a / b) ** m / (a * (q - p))


def t_phi(a: float, b: float, p: float, q: float, phi: float) -> float:
    """Practical bound ``T(phi) = T_L1(phi a, phi b)`` (errata A1, R1), ``0 < phi < 1``.

    For ``V' <= -a V^p - b V^q + delta``: the time to reach `residual_level`.

    Parameters
    ----------
    a, b : float
        Decay constants, ``a, b > 0``.
    p, q : float
        Exponents, ``0 < p < 1 < q``.
    phi : float
        Share of the decay kept for convergence, ``0 < phi < 1``.

    Returns
    -------
    float
        ``T(phi) = T_L1 / phi``.

    Raises
    ------
    ValueError
        If ``phi`` is outside ``(0, 1)`` or the other arguments as for `t_l1`.
    """
    if not (0.0 < phi < 1.0):
        raise ValueError(f"phi must lie in (0, 1), got {phi}")
    return t_l1(phi * a, phi * b, p, q)


def residual_level(a: float, b: float, p: float, q: float, phi: float, delta: float) -> float:
    """Level of ``Omega_phi = {V <= min[(delta/((1-phi)a))^(1/p), (delta/((1-phi)b))^(1/q)]}``.

    Outside this set ``(1-phi)(a V^p + b V^q) >= delta`` (errata R1), so
    ``V' <= -phi(a V^p + b V^q)`` and the set is reached within `t_phi`.

    Parameters
    ----------
    a, b : float
        Decay constants, ``a, b > 0``.
    p, q : float
        Exponents, ``0 < p < 1 < q``.
        Not validated here.
    phi : float
        As for `t_phi`, ``0 < phi < 1`` (not validated here).
    delta : float
        Constant residual ``delta >= 0`` of the differential inequality.

    Returns
    -------
    float
        The level of ``V`` bounding ``Omega_phi``; 0 when ``delta = 0``.

    Raises
    ------
    ValueError
        If ``delta < 0``.
    """
    if delta < 0:
        raise ValueError(f"delta must be >= 0, got {delta}")
    if delta == 0:
        return 0.0
    return min((delta / ((1.0 - phi) * a)) ** (1.0 / p), (delta / ((1.0 - phi) * b)) ** (1.0 / q))


def patch_residual(width: float, gamma: float) -> float:
    """``g(w) = (1-g)/2 ((1+g)/2)^((1+g)/(1-g)) w^(1+g)`` (errata R5).

    Bounds ``|e|^(1+gamma) - e s(e)`` for the odd polynomial patch ``s`` of
    ``sig(e, gamma)`` on ``|e| < w``; each step contributes ``k_i1 g(w)`` to delta.

    Parameters
    ----------
    width : float
        Patch half-width ``w = varpi >= 0``.
    gamma : float
        Exponent ``0 < gamma < 1`` of the patched ``sig``.

    Returns
    -------
    float
        ``g(w)``.

    Raises
    ------
    ValueError
        If ``width < 0`` or ``gamma`` is outside ``(0, 1)``.
    """
    if width < 0 or not (0 < gamma < 1):
        raise ValueError(f"need width >= 0 and 0 < gamma < 1, got {width}, {gamma}")
    return (1 - gamma) / 2 * ((1 + gamma) / 2) ** ((1 + gamma) / (1 - gamma)) * width ** (1 + gamma)


def aggregation_constants(k1_min: float, k2_min: float, gamma1: float, gamma2: float, N: int) -> tuple[float, float, float, float]:
    """Return ``(p, q, a1, a2)`` of the corrected Eq. (40) (errata A3, C5).

    ``p = (1+gamma1)/2``, ``q = (1+gamma2)/2``, ``a1 = 2^p min k~_i1`` and
    ``a2 = 2^q N^(1-q) min k~_i2``: for ``r = q > 1`` the power-mean inequality
    ``sum x_i^r >= N^(1-r) (sum x_i)^r`` loses the factor ``N^(1-q)``.

    Parameters
    ----------
    k1_min, k2_min : float
        Smallest effective gains ``min k~_i1`` and ``min k~_i2``.
    gamma1, gamma2 : float
        Controller exponents.
    N : int
        Number of aggregated errors.

    Returns
    -------
    tuple of float
        ``(p, q, a1, a2)``; nothing is validated.
    """
    p, q = lyapunov_exponents(gamma1, gamma2)
    return p, q, 2.0 ** p * k1_min, 2.0 ** q * N ** (1.0 - q) * k2_min


def solve_increasing(f, target: float, lo: float = 0.0, hi: float = 1.0, iters: int = 200) -> float:
    """Solve ``f(x) = target`` for increasing ``f`` with ``f(lo) <= target`` by bisection.

    ``hi`` is doubled until ``f(hi) >= target`` first.

    Parameters
    ----------
    f : callable
        Increasing function of one float.
    target : float
        The value to reach.
    lo, hi : float
        Initial bracket; ``f(lo) <= target`` is assumed, not checked.
    iters : int
        Number of bisection steps.

    Returns
    -------
    float
        The midpoint of the final bracket; ``inf`` if ``f`` stays below
        ``target`` up to ``hi > 1e300``.
    """
    while f(hi) < target:
        hi *= 2.0
        if hi > 1e300:
            return math.inf
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


__all__ = ["t_l1", "t_star", "t_phi", "residual_level", "patch_residual", "aggregation_constants", "solve_increasing"]
