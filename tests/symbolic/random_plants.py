"""Seeded random strict-feedback plants of any order, for tests of the derivation.

`random_plant(n, seed, gains=True)` returns a `StrictFeedbackPlant` whose drifts mix
polynomial, trigonometric and explicit-time terms in ``x_1..x_i`` (and a parameter
``a``), and whose input gains are either all one or drawn from positive functions
such as ``2 + sin(x_i)`` and ``3/2 + x_1^2`` (provably nonzero).
`random_reference(seed)` returns a smooth reference ``y_r(t)``.
"""
from __future__ import annotations

import numpy as np
import sympy as sp

from symbolic.problem.plant import TIME, StrictFeedbackPlant

A = sp.Symbol("a", real=True)


def random_plant(n: int, seed: int, gains: bool = True) -> StrictFeedbackPlant:
    """A random chain of order ``n`` (same seed, same plant).

    Parameters
    ----------
    n : int
        Order, ``n >= 1``.
    seed : int
        Seed of `numpy.random.default_rng`.
    gains : bool
        Draw nonconstant positive gains ``g_i`` (else all ones, the paper's case).
    """
    rng = np.random.default_rng(seed)
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    f, g = [], []
    for i in range(n):
        xi = xs[i]
        xj = xs[int(rng.integers(0, i + 1))]
        menu = [
            A * xi**2,
            sp.sin(xj) - xi,
            xi * xj / 2,
            -xi + sp.cos(TIME) * xj / 3,
            A * sp.tanh(xj),
            xj**3 / 10 - sp.cos(xi),
        ]
        picks = rng.choice(len(menu), size=2, replace=False)
        coef = np.round(rng.uniform(0.2, 1.0, size=2), 2)
        f.append(sum(sp.Float(c) * menu[int(k)] for c, k in zip(coef, picks)))
        if gains:
            gmenu = [2 + sp.sin(xi), sp.Rational(3, 2) + xs[0] ** 2, 1 + xj**2 / 4, sp.Rational(3, 2), 3 + sp.cos(xj)]
            g.append(gmenu[int(rng.integers(len(gmenu)))])
        else:
            g.append(sp.Integer(1))
    return StrictFeedbackPlant(xs, sp.Symbol("u", real=True), f, g, {A: 0.3}, name=f"random{n}_{seed}")


def random_reference(seed: int) -> sp.Expr:
    """A smooth reference ``b sin(w t) + c cos(t/2)`` with seeded ``b, w, c``."""
    rng = np.random.default_rng(seed + 10_000)
    b, w, c = np.round(rng.uniform([0.2, 0.5, -0.3], [0.8, 2.0, 0.3]), 2)
    return sp.Float(b) * sp.sin(sp.Float(w) * TIME) + sp.Float(c) * sp.cos(TIME / 2)


__all__ = ["random_plant", "random_reference"]
