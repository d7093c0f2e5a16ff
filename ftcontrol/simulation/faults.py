"""Why a run stopped: the field, the time and the state at the first non-finite value.

The compiled step only latches a fault code per tick (`ftcontrol.simulation.layout.FAULTS`);
naming the cause is done here, once, after the run and only for a faulty one. The
engine state at the start of the faulty tick is recomputed on the CasADi VM
(`replay`: the same step, so the same numbers), then the tick is evaluated again
piece by piece in floats (the law, the references, the plant's right-hand side at
every integrator stage, the observer, trigger and filter updates) until the first
non-finite value is found:

* a right-hand side that is NaN or infinite at a finite stage state inside the
  divergence bound is ``non-finite`` and names the plant field (``plant.f[1]`` and
  its expression) with the stage time and state;
* a state that leaves the bound, or overflows while every right-hand-side value on
  the way was finite, is ``diverged``; when the plant's fastest mode at the last
  state is beyond the integrator's stability limit for the step ``dt / substeps``,
  the message says so and names ``simulation.substeps`` and ``simulation.integrator``.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .integrators import get_integrator
from .layout import StateLayout

#: Largest number of ticks replayed per VM call (memory of the stacked record).
_REPLAY_SLICE = 50_000


def replay(model, x0, p, j: int) -> dict:
    """The engine state at the start of tick ``j`` (blocks of `StateLayout`), recomputed on the VM.

    Parameters
    ----------
    model : LoopModel
    x0 : array_like
        Initial physical state of the run.
    p : array_like or None
        Plant parameters of the run (``model.p0`` when None).
    j : int
        Tick index.
    """
    from .runner import initial_state
    from .tick import build_step

    step = build_step(model)
    z = ca.DM(initial_state(model, x0, p))
    k = 0
    while k < j:
        n = min(j - k, _REPLAY_SLICE)
        z = step.fold(n)(z, ca.DM(np.arange(k, k + n, dtype=float)).T)[0]
        k += n
    return StateLayout.of(model).split(np.asarray(z, dtype=float).reshape(-1))


def _vec(value) -> np.ndarray:
    return np.asarray(value, dtype=float).reshape(-1)


def _state_text(problem, x) -> str:
    return "{" + ", ".join(f"{s}: {v:.6g}" for s, v in zip(problem.plant.states, np.asarray(x, dtype=float))) + "}"


def _equation(problem, i: int, t: float, x) -> str:
    """The plant field behind the dynamics of physical state ``i`` that is non-finite at ``(t, x)``."""
    from symbolic.codegen.laws import expr_function

    plant = problem.plant
    text = f"the dynamics {plant.states[i]}' = '{plant.rhs[i]}'"
    for jc, (ch, idx) in enumerate(zip(plant.channels, plant.channel_state_index)):
        if i not in idx:
            continue
        k = list(idx).index(i)
        where = "plant" if len(plant.channels) == 1 else f"plant.channel[{jc}]"
        for name, exprs in (("f", ch.f), ("g", ch.g)):
            if k < len(exprs):
                fn = expr_function("e", [exprs[k]], {"t": [plant.time], "x": list(plant.states)}, plant.parameters)
                val = float(_vec(fn(t, x))[0])
                if not math.isfinite(val):
                    return f"{where}.{name}[{k}] = '{exprs[k]}' (in {text[4:]})"
    return text


def stiffness_hint(model, t: float, x, u, p) -> str:
    """A hint when the plant's fastest mode at ``x`` is beyond the integrator's stability limit.

    Parameters
    ----------
    model : LoopModel
    t : float
    x, u, p : array_like
        State, applied input and plant parameters.

    Returns
    -------
    str
        Empty when the step is within the limit (or the Jacobian is not finite).
    """
    method = get_integrator(model.integrator)
    xs = ca.SX.sym("x", model.nx)
    d = model.disturbance(t, x)
    jac = ca.Function("plant_jacobian", [xs], [ca.jacobian(model.rhs(t, xs, ca.DM(u), d, ca.DM(p)), xs)])
    A = np.asarray(jac(ca.DM(x)), dtype=float)
    if not np.all(np.isfinite(A)):
        return ""
    rate = float(np.max(np.abs(np.linalg.eigvals(A))))
    h = model.sample_time / model.substeps
    if rate * h <= method.stability_limit:
        return ""
    need = math.ceil(model.sample_time * rate / method.stability_limit)
    return (f"; the plant's fastest mode at that state, |lambda| = {rate:.3g} 1/s, needs an integrator step below "
            f"{method.stability_limit / rate:.3g} s for simulation.integrator = '{model.integrator}' (the step is "
            f"{h:.3g} s): this may be a numerical instability of a stable stiff plant; try simulation.substeps >= {need}")


def _stage_fault(model, t_j: float, x, received, p) -> tuple:
    """Walk the integrator's stages over the sample: ``(kind, stage time, stage state, index)`` of the first fault.

    ``kind`` is ``"grew"`` (a stage state non-finite or beyond the divergence bound,
    every value before it finite), ``"dist"`` (disturbance entry ``index`` non-finite at
    a stage state inside the bound) or ``"rhs"`` (right-hand-side row ``index``).
    """
    from .tick import applied_input

    method = get_integrator(model.integrator)
    rec = ca.SX.sym("r", received.size)
    ts, xs = ca.SX.sym("t"), ca.SX.sym("x", model.nx)
    d = model.disturbance(ts, xs)
    both = ca.Function("rhs", [ts, xs, rec], [d, model.rhs(ts, xs, applied_input(model, ts, xs, rec), d, ca.DM(p))])
    found = []

    def f(tt, xx):
        dist, val = (_vec(v) for v in both(tt, xx, received))
        if not found:
            if not np.all(np.isfinite(xx)) or np.max(np.abs(xx)) > model.divergence_bound:
                found.append(("grew", tt, xx, None))
            elif not np.all(np.isfinite(dist)):
                found.append(("dist", tt, xx, int(np.flatnonzero(~np.isfinite(dist))[0])))
            elif not np.all(np.isfinite(val)):
                found.append(("rhs", tt, xx, int(np.flatnonzero(~np.isfinite(val))[0])))
        return np.nan_to_num(val)

    h = model.sample_time / model.substeps
    xk = np.asarray(x, dtype=float)
    for i in range(model.substeps):
        xk = method.numpy_step(f, t_j + i * h, xk, h)
        if found:
            break
    return found[0] if found else ("grew", t_j + model.sample_time, xk, None)


def _controller_fault(problem, model, t_j: float, z: dict) -> str:
    """What made ``u*`` non-finite: a reference, a plant field at the state, or the law itself."""
    import sympy as sp

    from symbolic.codegen.laws import expr_function

    plant, x = problem.plant, z["x"]
    t = plant.time
    for k, r in enumerate(problem.references):
        for order in range(max(ch.n for ch in plant.channels) + 1):
            expr = sp.diff(r, t, order) if order else r
            val = float(np.asarray(expr_function("r", [expr], {"t": [t]}, plant.parameters)(t_j)).reshape(-1)[0])
            if not math.isfinite(val):
                what = "reference.y" + (f"[{k}]" if len(problem.references) > 1 else "")
                return f"{what} = '{r}'{f' (its derivative of order {order})' if order else ''} is {val} at t = {t_j:.6g} s"
    for jc, ch in enumerate(plant.channels):
        where = "plant" if len(plant.channels) == 1 else f"plant.channel[{jc}]"
        for name, exprs in (("f", ch.f), ("g", ch.g)):
            fn = expr_function("e", list(exprs), {"t": [t], "x": list(plant.states)}, plant.parameters)
            vals = _vec(fn(t_j, x))
            for k in np.flatnonzero(~np.isfinite(vals)):
                return f"{where}.{name}[{k}] = '{exprs[k]}' is {vals[k]} at t = {t_j:.6g} s, x = {_state_text(problem, x)}"
    u = _vec(model.law(t_j, x, z["dhat"], z["c"])[0])
    k = int(np.flatnonzero(~np.isfinite(u))[0]) if np.any(~np.isfinite(u)) else 0
    return (f"the control law returned u*[{k}] = {u[k]} at t = {t_j:.6g} s, x = {_state_text(problem, x)} (a singular "
            f"law, e.g. controller.singularity = 'raw' at e1 = 0)")


def _internal_fault(problem, model, t_j: float, z: dict) -> str:
    """Which observer, trigger or filter state became non-finite."""
    from .tick import build_controller_tick

    tick = build_controller_tick(model, runtime_gains=False)
    d = model.actuator.delay_samples
    args = {n: z[n] for n in ("x", "xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "c", "started")}
    args.update(j=t_j / model.sample_time, arrived=z["fifo"][: model.width] if d > 0 else np.zeros(0), gains=np.zeros(0))
    out = tick.call({k: ca.DM(v) for k, v in args.items()})
    labels = {"xi_next": "observer state xi", "dhat_next": "observer estimate Dhat", "theta_next": "trigger state theta",
              "c_next": "command-filter state"}
    for name, label in labels.items():
        vals = _vec(out[name])
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            return f"the {label}[{bad[0]}] became {vals[bad[0]]} in the step from t = {t_j:.6g} s, x = {_state_text(problem, z['x'])}"
    return f"an observer, trigger or filter state became NaN or infinite in the step from t = {t_j:.6g} s"


def diagnose(problem, model, rec: dict, j: int, code: int, p=None) -> tuple:
    """``(status, message, time)`` of the first fault of a run.

    Parameters
    ----------
    problem : Problem
    model : LoopModel
        The loop that ran.
    rec : dict
        Its record (`Engine.run`).
    j : int
        First faulty tick.
    code : int
        Its fault code (`ftcontrol.simulation.layout.FAULTS`).
    p : array_like, optional
        The run's plant parameters (default ``model.p0``).
    """
    from .tick import applied_input

    dt = model.sample_time
    t_j = j * dt
    p = np.asarray(model.p0 if p is None else p, dtype=float)
    z = replay(model, rec["x"][:, 0], p, j)
    x = z["x"]
    if code == 2:
        return "non-finite", _controller_fault(problem, model, t_j, z), t_j
    if code == 5:
        return "non-finite", _internal_fault(problem, model, t_j, z), t_j + dt
    received = z["fifo"][: model.width] if model.actuator.delay_samples > 0 else _sent(model, j, z)
    kind, ts, xs, row = _stage_fault(model, t_j, x, received, p) if code in (1, 3) else ("grew", t_j + dt, x, None)
    where = f"at t = {ts:.6g} s, x = {_state_text(problem, xs)} (an integrator stage of the sample from t = {t_j:.6g} s)"
    if kind == "dist":
        texts = problem.simulation.disturbance or tuple(str(e) for e in problem.disturbance_exprs)
        which = f"d[{row}] = {texts[row]!r}" if row < len(texts) else f"d[{row}]"
        return "non-finite", f"simulation.disturbance: {which} became NaN or infinite {where}", ts
    if kind == "rhs":
        return "non-finite", f"{_equation(problem, row, ts, xs)} is NaN or infinite {where}", ts
    u = _vec(applied_input(model, t_j, x, ca.DM(received)))
    hint = stiffness_hint(model, t_j, x, u, p)
    return "diverged", (f"the plant state left |x| <= simulation.divergence_bound = {model.divergence_bound:g} "
                        f"in the sample from t = {t_j:.6g} s to {t_j + dt:.6g} s (last finite state "
                        f"{_state_text(problem, x)}){hint}"), t_j + dt


def _sent(model, j: int, z: dict) -> np.ndarray:
    """The command the controller transmits at tick ``j`` (no delay: what the actuator holds)."""
    from .tick import build_controller_tick

    tick = build_controller_tick(model, runtime_gains=False)
    args = {n: z[n] for n in ("x", "xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "c", "started")}
    args.update(j=float(j), arrived=np.zeros(0), gains=np.zeros(0))
    return _vec(tick.call({k: ca.DM(v) for k, v in args.items()})["sent"])


__all__ = ["diagnose", "replay", "stiffness_hint"]
