"""The ``smc-do`` baseline: boundary-layer sliding-mode control (its law; the observer is ``"linear"``)."""
from __future__ import annotations

import casadi as ca
import sympy as sp

from symbolic.errors import InputError

from .derived import stack_channels



#: Gains of the ``smc-do`` baseline (see `smc_do`).
SMC_GAINS = {"lam": 5.0, "k": 5.0, "K": 2.0, "phi": 0.05, "observer_bandwidth": 20.0}


def smc_do(problem) -> tuple:
    """Boundary-layer sliding-mode control with a linear disturbance observer (second-order channels).

    Design, per channel ``x1' = g1 x2 + f1``, ``x2' = g2 v + f2 + D``, ``y = x1``:

    * tracking error ``e1 = x1 - y_r``, its rate ``e1' = g1 x2 + f1 - y_r'`` (known);
    * sliding variable ``s = e1' + lam e1``;
    * ``s' = phi_x (g1 x2 + f1) + phi_t + g1 (g2 v + f2 + D) - y_r'' + lam e1'`` with
      ``phi = g1 x2 + f1`` (so ``phi_x = d phi / d x1``, ``phi_t`` its explicit time
      derivative);
    * control: ``v = [y_r'' - lam e1' - phi_x phi - phi_t - g1 (f2 + Dhat) - k s
      - K sat(s / width)] / (g1 g2)``, which gives ``s' = -k s - K sat(s/width) +
      g1 (D - Dhat)``;
    * ``Dhat`` from Eqs. (8)-(9) with all exponents 1 (a linear extended-state
      observer, `ObserverGains.linear`), double pole at ``-observer_bandwidth``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        Every channel must be of order 2.

    Gains (`SMC_GAINS`): ``lam = 5``, ``k = 5``, ``K = 2``, boundary layer ``width =
    0.05``, observer bandwidth 20 rad/s. Inside the boundary layer the loop is linear
    with ``s`` decaying at rate ``k + K/width = 45``; ``e1`` then follows ``e1' = -lam
    e1 + s``. Periodic updates (every sample), as in the paper's Table 4.

    Returns
    -------
    (casadi.Function, tuple, tuple)
        The stacked law, no filter initialiser (``None``) and warnings.

    Raises
    ------
    InputError
        ``controller``: a channel is not of order 2.
    """
    plant = problem.plant
    t = plant.time
    g = SMC_GAINS
    per_channel = []
    for j, (ch, yr) in enumerate(zip(plant.channels, problem.references)):
        if ch.n != 2:
            raise InputError("controller", f"smc-do covers second-order channels only; channel {j} ({ch.name}) has order {ch.n}")
        x1, x2 = ch.states
        phi = ch.g[0] * x2 + ch.f[0]
        phi_x = sp.diff(phi, x1) * phi
        phi_t = sp.diff(phi, t)
        r1, r2 = sp.diff(yr, t), sp.diff(yr, t, 2)
        from symbolic.codegen.laws import expr_function

        # A Dummy equals no user symbol: a parameter named dhat_smc (or anything) keeps its meaning.
        dh = sp.Dummy("dhat", real=True)
        outs = {
            "e1": [ch.states[0] - yr],
            "e1d": [phi - r1],
            "drift": [r2 - phi_x - phi_t - ch.g[0] * (ch.f[1] + dh)],
            "gain": [ch.g[0] * ch.g[1]],
        }
        fn = expr_function(f"smc_{j}", outs, {"t": [t], "x": list(ch.states), "dhat": [dh]}, ch.parameters)

        def channel(tt, xs, dhj, cz, fn=fn):
            e1, e1d, drift, gain = fn(tt, xs, dhj)
            s = e1d + g["lam"] * e1
            sat = ca.fmin(ca.fmax(s / g["phi"], -1), 1)
            v = (drift - g["lam"] * e1d - g["k"] * s - g["K"] * sat) / gain
            return v, e1, s, ca.SX(0, 1)

        per_channel.append(channel)
    return stack_channels(problem, per_channel, [0] * len(per_channel), "smc_do"), None, ()



__all__ = ["SMC_GAINS", "smc_do"]
