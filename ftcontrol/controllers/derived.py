"""The derived fixed-time backstepping law of every channel, stacked into one CasADi Function.

``fixed_time_law(problem, settings)`` runs `symbolic.design.backstepping.derive_channels`
(Eqs. (18)-(25)) with the given controller settings, converts each channel's law
to CasADi (`symbolic.codegen.laws.law_functions`) and stacks the channels as
``law(t, x, dhat, c) -> (u*, e1, e_n, c')`` over the physical state.
"""
from __future__ import annotations

import casadi as ca


def stack_channels(problem, per_channel: list, nc_list: list, name: str) -> ca.Function:
    """Stack channel laws ``(t, xs, dhat_j, c_j) -> (u, e1, en, cdot)`` into one Function.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    per_channel : list of callable
        One law per channel, on the channel's own states ``xs``.
    nc_list : list of int
        Filter states of each channel.
    name : str
        Name of the stacked Function.

    Returns
    -------
    casadi.Function
        ``(t, x, dhat, c) -> (u_star, e1, e_n, c_dot)`` over the physical state.
    """
    plant = problem.plant
    m = len(plant.channels)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", len(plant.states))
    dhat = ca.SX.sym("dhat", m)
    nc = sum(nc_list)
    c = ca.SX.sym("c", nc)
    us, e1s, ens, cds, k = [], [], [], [], 0
    for j, (fn, idx) in enumerate(zip(per_channel, plant.channel_state_index)):
        xs = ca.vertcat(*[x[i] for i in idx])
        u, e1, en, cd = fn(t, xs, dhat[j], c[k : k + nc_list[j]])
        k += nc_list[j]
        us.append(u); e1s.append(e1); ens.append(en); cds.append(cd)
    return ca.Function(name, [t, x, dhat, c], [ca.vertcat(*us), ca.vertcat(*e1s), ca.vertcat(*ens), ca.vertcat(*cds)],
                       ["t", "x", "dhat", "c"], ["u_star", "e1", "e_n", "c_dot"])


def fixed_time_law(problem, controller_settings, name: str) -> tuple:
    """Derived fixed-time laws of every channel, stacked (SymPy derivation -> CasADi).

    Parameters
    ----------
    problem : symbolic.problem.Problem
    controller_settings : symbolic.problem.settings.ControllerSettings
        Gains and exponents to derive with.
    name : str
        Name of the stacked Function.

    Returns
    -------
    (casadi.Function, casadi.Function or None, tuple of str)
        The stacked law, the filter initialiser and the derivation warnings.
    """
    from symbolic.design.backstepping import derive_channels
    from symbolic.codegen.laws import law_functions

    from symbolic.problem.setup_values import check_law

    laws = derive_channels(problem.replace(controller=controller_settings))
    funcs = [law_functions(law) for law in laws]
    x_start = problem.simulation.x0 or (0.0,) * len(problem.plant.states)
    for law, lf, idx in zip(laws, funcs, problem.plant.channel_state_index):  # before compiling: a singular u* at x0
        check_law(lf, [x_start[i] for i in idx], law.plant.name, problem.source, law.plant.states)
    per_channel, nc_list, warns = [], [], []
    x0 = ca.SX.sym("x0", len(problem.plant.states))
    c0 = []
    for law, lf, idx in zip(laws, funcs, problem.plant.channel_state_index):
        nzj = int(lf.n_filter)
        if nzj:
            c0.append(lf.filter_initial(0.0, ca.vertcat(*[x0[i] for i in idx])))

        def channel(t, xs, dh, cz, lf=lf, n=law.plant.n, nzj=nzj):
            args = [t, xs, dh] + ([cz] if nzj else [])
            e = lf.errors(*args)
            u = lf.u_star(*args)
            cd = lf.filter_rhs(*args) if nzj else ca.SX(0, 1)
            return u, e[0], e[n - 1], cd

        per_channel.append(channel)
        nc_list.append(nzj)
        warns.extend(law.warnings)
    c_init = ca.Function("c_init", [x0], [ca.vertcat(*c0)], ["x0"], ["c0"]) if c0 else None
    return stack_channels(problem, per_channel, nc_list, name), c_init, tuple(warns)



__all__ = ["fixed_time_law", "stack_channels"]
