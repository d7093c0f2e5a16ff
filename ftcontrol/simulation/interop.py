"""python-control interop: plants and the continuous-time FT-Cont loop as `control.nlsys`.

python-control cannot mix timebases or handle events (its issues #399 and #754),
so the *sampled* event-triggered loop stays in `ftcontrol.simulation`; what goes to
python-control is

* `to_nlsys(plant)`: the open-loop plant ``x' = F(t, x, u, d)`` with inputs
  ``u`` and ``d`` and outputs ``y_j`` (each channel's ``x_1``);
* `ft_cont_nlsys(problem)`: the continuous-time limit of ``ft-cont`` (no hold, no
  trigger): ``u = sat(Phi(t, x, u*(t, x, Dhat)))``, the FTDO as an ODE
  (Eqs. (8)-(9)) driven by the applied input, the disturbance of the problem.

Both evaluate compiled-free CasADi Functions numerically inside ``updfcn``; they
are for python-control's tools (linearisation, ``input_output_response``), not for
speed.
"""
from __future__ import annotations

import numpy as np

from symbolic.problem.plant import MultiChannelPlant


def to_nlsys(plant: MultiChannelPlant, name: str = None):
    """The plant as a `control.NonlinearIOSystem`.

    Parameters
    ----------
    plant : MultiChannelPlant
    name : str, optional
        System name (default ``plant.name``).

    Returns
    -------
    control.NonlinearIOSystem
        States ``plant.states``; inputs ``plant.inputs`` then ``plant.disturbances``;
        outputs the channel outputs; nominal parameters substituted.
    """
    import control
    from symbolic.codegen.laws import expr_function

    t = plant.time
    xs, us, ds = list(plant.states), list(plant.inputs), list(plant.disturbances)
    rhs = expr_function("plant_rhs", list(plant.rhs), {"t": [t], "x": xs, "u": us, "d": ds}, plant.parameters, output="x_dot")
    nu = len(us)
    out_idx = [idx[0] for idx in plant.channel_state_index]

    def updfcn(tt, x, u, params):
        u = np.asarray(u, dtype=float).reshape(-1)
        return np.asarray(rhs(tt, x, u[:nu], u[nu:])).reshape(-1)

    def outfcn(tt, x, u, params):
        return np.asarray(x, dtype=float)[out_idx]

    return control.nlsys(
        updfcn, outfcn, name=name or plant.name.replace(":", "_"), states=[str(s) for s in xs],
        inputs=[str(s) for s in us + ds], outputs=[str(plant.states[i]) for i in out_idx],
    )


def ft_cont_nlsys(problem, controller: str = "ft-cont"):
    """The continuous-time closed loop of a periodic controller as a `control.nlsys`.

    State ``(x, xi, Dhat, c)``; no inputs (the disturbance is the problem's
    ``simulation.disturbance`` as a function of ``t`` and ``x``); outputs the
    tracking errors ``e1``. The input is saturated as in the sampled loop.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    controller : str
        A periodic controller (``"ft-cont"``, ``"finite-time"``, ``"smc-do"``).

    Returns
    -------
    control.NonlinearIOSystem
    x0 : ndarray
        The initial state matching the sampled engine's (``xi(0) = x_n(0)``,
        ``Dhat(0) = 0``).
    """
    import casadi as ca
    import control

    from .api import build_loop

    model = build_loop(problem, controller, hold="physical")
    nx, m, nc = model.nx, model.m, model.nc
    t = ca.SX.sym("t")
    s = ca.SX.sym("s", nx + 2 * m + nc)
    x, xi, dhat, c = s[:nx], s[nx : nx + m], s[nx + m : nx + 2 * m], s[nx + 2 * m :]
    u_star, e1, _, c_dot = model.law(t, x, dhat, c)
    u = model.actuator.apply(model.input_map(t, x, u_star))
    d = model.disturbance(t, x)
    x_dot = model.rhs(t, x, u, d, ca.DM(model.p0))
    x_n, f_n, g_n = model.observer_terms(t, x)
    v_app = model.inverse_input_map(t, x, u)
    xi_dot, dhat_dot = model.observer.rates(x_n - xi, v_app, f_n, g_n, dhat)
    f = ca.Function("closed_loop", [t, s], [ca.vertcat(x_dot, xi_dot, dhat_dot, c_dot), e1])

    def updfcn(tt, st, uu, params):
        return np.asarray(f(tt, st)[0]).reshape(-1)

    def outfcn(tt, st, uu, params):
        return np.asarray(f(tt, st)[1]).reshape(-1)

    names = [f"x[{k}]" for k in range(nx)] + [f"xi[{k}]" for k in range(m)] + [f"dhat[{k}]" for k in range(m)] + [f"c[{k}]" for k in range(nc)]
    sys = control.nlsys(updfcn, outfcn, name=f"{controller.replace('-', '_')}_continuous", states=names, inputs=0,
                        outputs=[f"e1[{k}]" for k in range(m)])
    x0 = np.asarray(model.x0, dtype=float)
    x_n0 = np.asarray(model.observer_terms(0.0, x0)[0]).reshape(-1)
    c0 = np.asarray(model.c_init(x0), dtype=float).reshape(-1) if model.c_init is not None else np.zeros(0)
    return sys, np.concatenate([x0, x_n0, np.zeros(m), c0])


__all__ = ["to_nlsys", "ft_cont_nlsys"]
