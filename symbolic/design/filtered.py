"""Command-filtered backstepping: the ``singularity = "filter"`` mode of `symbolic.design.backstepping`.

Filters replace every ``alpha_{i-1}'``, so no derivative of a virtual control is taken
and ``u*`` is bounded; the price is an ``O(tau)`` residual (errata R5, remedy 2).
"""
from __future__ import annotations

from typing import Dict

import sympy as sp

from ..errors import DerivationError
from .law import DerivedLaw, _fresh_symbol, _Setup


def derive_filtered(s: _Setup) -> DerivedLaw:
    """Command-filtered backstepping (Farrell, Polycarpou, Sharma, Dong 2009), ``n`` steps.

    Filters ``tau alpha^c_i' = alpha^0_i - alpha^c_i`` replace ``alpha_{i-1}'`` by
    ``(alpha^0_{i-1} - alpha^c_{i-1})/tau``; compensation ``xi_i' = -k_i3 xi_i + g_i xi_{i+1}
    + g_i (alpha^c_i - alpha^0_i)`` (``xi_n = 0``), ``v_i = e_i - xi_i``. With the
    nonlinear terms on ``v_i`` and the linear one on ``e_i``,
    ``alpha^0_i = (-f_i + alpha^c_{i-1}' - k_i1 sig(v_i) - k_i2 sig(v_i) - k_i3 e_i - c g_{i-1} v_{i-1}) / g_i``
    gives exactly ``v_i' = -K_i(v_i) - c g_{i-1} v_{i-1} + g_i v_{i+1}`` (docs/derivation.md).

    Parameters
    ----------
    s : _Setup
        The shared set-up of `symbolic.design.law` (settings, ``Dhat``, ``r_k``, ``K_i``).

    Returns
    -------
    DerivedLaw
        With ``filter_states = (alpha^c_1.., xi_1..)``, their rates and initial values.
    """
    plant, settings, c, dhat, refs, K = s.plant, s.settings, s.coupling, s.dhat, s.refs, s.K
    n, x, f, g, t = plant.n, plant.states, plant.f, plant.g, plant.time
    k1, k2, k3 = settings.gains_for(n)
    tau = sp.Float(settings.filter_time_constant)
    if not tau > 0:
        raise DerivationError(f"controller.filter_time_constant: must be positive, got {settings.filter_time_constant}")
    ac = tuple(_fresh_symbol(f"alpha_c_{i + 1}", s.taken) for i in range(n - 1))
    xi = tuple(_fresh_symbol(f"xi_{i + 1}", s.taken) for i in range(n - 1))
    errors, v, a0, acdot = [], [], [], []
    prev_alpha, prev_rate = refs[0], refs[1]
    for i in range(n):
        e_i = x[i] - prev_alpha
        v_i = e_i - xi[i] if i < n - 1 else e_i
        errors.append(e_i)
        v.append(v_i)
        cross = c * g[i - 1] * v[i - 1] if i > 0 else sp.S.Zero
        if i == n - 1:
            u_star = (-f[i] + prev_rate - dhat - K(i, v_i, lin=e_i) - cross) / g[i]
            break
        a_i = (-f[i] + prev_rate - K(i, v_i, lin=e_i) - cross) / g[i]
        a0.append(a_i)
        rate = (a_i - ac[i]) / tau
        acdot.append(rate)
        prev_alpha, prev_rate = ac[i], rate
    rhs_ac = tuple(acdot)
    rhs_xi = tuple(
        -k3[i] * xi[i] + (g[i] * xi[i + 1] if i + 1 < n - 1 else 0) + g[i] * (ac[i] - a0[i]) for i in range(n - 1)
    )
    # t = 0: xi = 0 and each filter starts on its command, so alpha^c_{i-1}'(0) = 0.
    init: Dict[sp.Symbol, sp.Expr] = {s: sp.S.Zero for s in xi}
    init[t] = sp.S.Zero
    ac0 = []
    for i in range(n - 1):
        val = a0[i].xreplace(init)
        init[ac[i]] = val
        ac0.append(val)
    s.notes.append(
        f"singularity='filter': alpha_i' is replaced by the command filter (tau = {float(tau):g}); the tracking "
        "error carries an O(tau sup|alpha_i^0'|) residual (errata R5, remedy 2)"
    )
    return s.law(
        errors=tuple(errors),
        alphas=tuple(a0),
        alpha_dots=tuple(acdot),
        u_star=u_star,
        filter_states=ac + xi,
        filter_rhs=rhs_ac + rhs_xi,
        filter_initial=tuple(ac0) + (sp.S.Zero,) * (n - 1),
        compensated_errors=tuple(v),
    )


__all__ = ["derive_filtered"]
