"""Controllers selectable by name, each as a stacked CasADi law plus its trigger and observer.

Every controller produces one `ControllerParts`: a Function
``law(t, x, dhat, c) -> (u*, e1, e_n, c')`` over the *physical* state ``x`` with one
entry per channel, the trigger it runs with and the observer that feeds ``dhat``.

- ``proposed``: derived fixed-time backstepping (Eqs. (18)-(25)) + FTDO; the problem's trigger.
- ``ft-cont``: the same law and FTDO; periodic (every sample).
- ``finite-time``: the same derivation with ``k_i2 = 0`` (gamma1 and linear terms only)
  + FTDO; periodic.
- ``set-ft``: the same law as ``proposed`` + FTDO; static trigger.
- ``smc-do``: boundary-layer sliding mode + linear disturbance observer; periodic.

``set-ft`` keeps the problem's ``eta``, ``m``, dwell and scope and drops ``theta``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Optional

import casadi as ca
import sympy as sp

from symbolic.errors import InputError
from symbolic.settings import TriggerSettings

from .observer import ObserverGains

#: The registered controller names, in the order reports list them.
CONTROLLERS = ("proposed", "ft-cont", "finite-time", "set-ft", "smc-do")


@dataclass(frozen=True, eq=False)
class ControllerParts:
    """What a controller contributes to the loop.

    Attributes
    ----------
    name : str
    law : casadi.Function
        ``(t, x, dhat, c) -> (u_star, e1, e_n, c_dot)``, channels stacked.
    c_init : casadi.Function or None
        ``(x0) -> c0``: initial controller-internal states (command filters) for the
        physical initial state; ``None`` when there are none.
    trigger : TriggerSettings
    observer : ObserverGains
    warnings : tuple of str
        Derivation warnings.
    """

    name: str
    law: ca.Function
    c_init: Optional[ca.Function]
    trigger: TriggerSettings
    observer: ObserverGains
    warnings: tuple = ()


def check_controller_name(name: object) -> str:
    """Return ``name`` if it is registered, else raise `InputError` listing the allowed names.

    Parameters
    ----------
    name : object
        The requested controller name.
    """
    if not isinstance(name, str) or name not in CONTROLLERS:
        raise InputError("controller", f"unknown controller {name!r}; allowed: {', '.join(CONTROLLERS)}")
    return name


def _stack(problem, per_channel: list, nc_list: list, name: str) -> ca.Function:
    """Stack channel laws ``(t, xs, dhat_j, c_j) -> (u, e1, en, cdot)`` into one Function."""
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


def _derived(problem, controller_settings, name: str):
    """Derived fixed-time laws of every channel, stacked (SymPy derivation -> CasADi)."""
    from symbolic.backstepping import derive_channels
    from symbolic.casadi_codegen import law_functions

    laws = derive_channels(problem.replace(controller=controller_settings))
    funcs = [law_functions(law) for law in laws]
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
    return _stack(problem, per_channel, nc_list, name), c_init, tuple(warns)


# ---------------------------------------------------------------------------- SMC-DO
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
        from symbolic.casadi_codegen import expr_function

        dh = sp.Symbol("dhat_smc", real=True)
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
    return _stack(problem, per_channel, [0] * len(per_channel), "smc_do"), None, ()


def build_controller(problem, name: str = "proposed") -> ControllerParts:
    """Build a registered controller for ``problem``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    name : str
        One of `CONTROLLERS`.

    Raises
    ------
    InputError
        ``controller``: an unknown name (the message lists the allowed names).
    """
    check_controller_name(name)
    trig = problem.trigger
    ftdo = ObserverGains.from_settings(problem.observer)
    if name == "smc-do":
        law, c_init, warns = smc_do(problem)
        return ControllerParts(name, law, c_init, dataclasses.replace(trig, kind="periodic"),
                               ObserverGains.linear(SMC_GAINS["observer_bandwidth"]), warns)
    settings = problem.controller
    if name == "finite-time":
        settings = dataclasses.replace(settings, k2=(0.0,))
    law, c_init, warns = _derived(problem, settings, name.replace("-", "_"))
    if name == "proposed":
        trigger = trig
    elif name == "set-ft":
        trigger = dataclasses.replace(trig, kind="static")
    else:
        trigger = dataclasses.replace(trig, kind="periodic")
    return ControllerParts(name, law, c_init, trigger, ftdo, warns)


#: name -> builder, for callers that want to list or extend the registry.
REGISTRY: dict[str, Callable] = {n: (lambda problem, n=n: build_controller(problem, n)) for n in CONTROLLERS}

__all__ = ["CONTROLLERS", "REGISTRY", "ControllerParts", "SMC_GAINS", "build_controller", "check_controller_name", "smc_do"]
