"""Derivation and compile time of the fixed-time law for n = 2..6, both routes.

Usage::

    .venv/bin/python benchmarks/derive.py            # n = 2..6, gcc -O1
    .venv/bin/python benchmarks/derive.py --orders 2 3 4 --opt -O2

For each order a representative chain (nonlinear drifts, non-unit state-dependent
gains, explicit time dependence, a parameter) is derived in "patched" mode by

* ``sympy``: `symbolic.design.backstepping.derive` + `symbolic.codegen.laws.law_functions`;
* ``ad``: `symbolic.codegen.ad.derive_ad`;

then ``u_star`` is compiled with gcc (`symbolic.codegen.compiler.compile_function`). The
two routes' ``u_star`` are compared at a seeded random point (relative difference).
Goals: n = 4 under 2 s, n = 6 under 20 s, derivation plus compilation.
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import sympy as sp

from symbolic.design.backstepping import derive
from symbolic.codegen.ad import derive_ad
from symbolic.codegen.laws import law_functions
from symbolic.codegen.compiler import compile_function
from symbolic.problem.plant import TIME, StrictFeedbackPlant
from symbolic.problem.settings import ControllerSettings


def representative_plant(n: int) -> StrictFeedbackPlant:
    """A chain of order ``n`` with every feature the derivation must handle."""
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    a = sp.Symbol("a", real=True)
    f, g = [], []
    for i in range(n):
        xi, prev = xs[i], xs[max(i - 1, 0)]
        f.append([a * xi**2, sp.sin(prev) - xi, xi * prev / 2 + sp.cos(TIME) * xi / 5][i % 3])
        g.append([sp.Integer(1), 2 + sp.sin(xi), 1 + xi**2 / 4][i % 3])
    return StrictFeedbackPlant(xs, sp.Symbol("u", real=True), f, g, {a: 0.3}, name=f"chain{n}")


def _timed(fn, *args):
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


def main() -> None:
    """Print one row per order and route."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--orders", type=int, nargs="+", default=[2, 3, 4, 5, 6])
    parser.add_argument("--opt", choices=("-O0", "-O1", "-O2", "-O3"), default="-O1")
    args = parser.parse_args()
    settings = ControllerSettings()
    ref = 0.5 * sp.sin(TIME)
    rng = np.random.default_rng(0)
    print(f"{'n':>2} {'route':>6} {'derive [s]':>11} {'compile [s]':>12} {'total [s]':>10} {'instr':>8} {'rel diff':>9}")
    for n in args.orders:
        plant = representative_plant(n)
        point = (0.3, rng.uniform(-1, 1, size=n), 0.2)
        values = {}
        for route in ("sympy", "ad"):
            if route == "sympy":
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    start = time.perf_counter()
                    fns = law_functions(derive(plant, ref, settings))
                    t_derive = time.perf_counter() - start
            else:
                fns, t_derive = _timed(derive_ad, plant, ref, settings)
            compiled, t_compile = _timed(compile_function, fns.u_star, args.opt)
            values[route] = float(compiled(*point))
            diff = abs(values[route] - values["sympy"]) / max(1.0, abs(values["sympy"]))
            print(f"{n:>2} {route:>6} {t_derive:>11.3f} {t_compile:>12.3f} {t_derive + t_compile:>10.3f} "
                  f"{fns.u_star.n_instructions():>8} {diff:>9.1e}", flush=True)


if __name__ == "__main__":
    main()
