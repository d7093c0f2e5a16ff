"""Seeded random strict-feedback plants for the code-generation tests."""
from __future__ import annotations

import numpy as np
import sympy as sp

from symbolic.problem.plant import TIME, StrictFeedbackPlant


def random_plant(n: int, seed: int, gains: bool = True) -> StrictFeedbackPlant:
    """A random chain of order ``n``: drifts and (optionally) nonconstant positive gains.

    Drifts mix polynomial, trigonometric and explicit-time terms and a parameter
    ``a``; gains are proven positive (``2 + sin``, ``1 + x^2``, constants).
    """
    rng = np.random.default_rng(seed)
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    a = sp.Symbol("a", real=True)
    f, g = [], []
    for i in range(n):
        xi, xj = xs[i], xs[int(rng.integers(0, i + 1))]
        menu = [a * xi**2, sp.sin(xj) - xi, xi * xj / 2, -xi + sp.cos(TIME) * xj / 3, sp.tanh(xj) * a]
        f.append(menu[int(rng.integers(len(menu)))])
        if gains:
            gmenu = [sp.Integer(1), 2 + sp.sin(xj), 1 + xj**2 / 4, sp.Rational(3, 2)]
            g.append(gmenu[int(rng.integers(len(gmenu)))])
        else:
            g.append(sp.Integer(1))
    return StrictFeedbackPlant(xs, sp.Symbol("u", real=True), f, g, {a: 0.3}, name=f"random{n}_{seed}")
