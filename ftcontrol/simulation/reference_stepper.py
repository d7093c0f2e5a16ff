"""A plain Python/NumPy stepper of the same sampled-data loop, for cross-checks in tests only.

It re-implements the tick of `docs/timing.md` line by line with ordinary ``if``
statements and floats, independently of `ftcontrol.simulation.tick` (which composes CasADi
expressions with ``if_else``). It costs one Python iteration per sample, so it
is only for short runs; the default path never uses it.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from symbolic.models import thrust_and_tilt
from symbolic.problem.settings import TriggerSettings

from ..triggers import TriggerSpec
from .actuator import ActuatorSettings
from .integrators import get_integrator
from ..observers import ObserverGains


def sig(x: np.ndarray, a: float) -> np.ndarray:
    """``|x|^a sgn(x)`` on arrays (no fractional power of a negative number).

    Parameters
    ----------
    x : array_like
    a : float
    """
    return np.sign(x) * np.abs(x) ** a


@dataclass
class NumericLoop:
    """The loop's parts as NumPy callables (same signatures as `ftcontrol.simulation.model.LoopModel`).

    Attributes
    ----------
    rhs, disturbance, input_map, inverse_input_map, law, observer_terms : callable
        ``rhs(t, x, u, d, p)``, ``disturbance(t, x)``, ``input_map(t, x, v)``,
        ``inverse_input_map(t, x, u)``, ``law(t, x, dhat, c) -> (u*, e1, e_n, c')``,
        ``observer_terms(t, x) -> (x_n, f_n, g_n)``, all on 1-D arrays.
    observer : ObserverGains
    trigger : TriggerSettings
    dwell_samples : int
    actuator : ActuatorSettings
    sample_time : float
    substeps : int
    p_exp, q_exp : float
        FT-DETM exponents.
    integrator : str
        Plant integrator (its NumPy twin, `ExplicitRK.numpy_step`).
    """

    rhs: Callable
    disturbance: Callable
    input_map: Callable
    inverse_input_map: Callable
    law: Callable
    observer_terms: Callable
    observer: ObserverGains
    trigger: TriggerSettings
    dwell_samples: int
    actuator: ActuatorSettings
    sample_time: float
    substeps: int
    p_exp: float = 0.8
    q_exp: float = 1.2
    integrator: str = "rk4"


def from_loop_model(model) -> NumericLoop:
    """Wrap a `LoopModel`'s CasADi Functions as NumPy callables (numeric calls only).

    Parameters
    ----------
    model : ftcontrol.simulation.model.LoopModel
    """

    def vec(fn):
        def call(*args):
            out = fn(*args)
            if isinstance(out, (list, tuple)):
                return tuple(np.asarray(o, dtype=float).reshape(-1) for o in out)
            return np.asarray(out, dtype=float).reshape(-1)
        return call

    return NumericLoop(
        rhs=vec(model.rhs), disturbance=vec(model.disturbance), input_map=vec(model.input_map),
        inverse_input_map=vec(model.inverse_input_map), law=vec(model.law), observer_terms=vec(model.observer_terms),
        observer=model.observer, trigger=model.trigger.settings, dwell_samples=model.trigger.dwell_samples,
        actuator=model.actuator, sample_time=model.sample_time, substeps=model.substeps,
        p_exp=model.trigger.p, q_exp=model.trigger.q, integrator=model.integrator,
    )


def _saturate(u: np.ndarray, act: ActuatorSettings) -> np.ndarray:
    if act.saturation is None or not np.all(np.isfinite(u)):
        return u
    if act.saturation_kind == "norm" or (act.saturation_kind == "thrust-tilt" and act.tilt_limit is None):
        n = float(np.linalg.norm(u))
        lim = act.saturation[0]
        return u * (lim / n) if n > lim else u
    if act.saturation_kind == "thrust-tilt":
        thrust, phi, theta = thrust_and_tilt(u)
        lim = act.tilt_limit
        if thrust == 0 or (thrust <= act.saturation[0] and abs(phi) <= lim and abs(theta) <= lim):
            return u
        T = min(float(thrust), act.saturation[0])
        p, q = float(np.clip(phi, -lim, lim)), float(np.clip(theta, -lim, lim))
        return T * np.array([np.cos(p) * np.sin(q), -np.sin(p), np.cos(p) * np.cos(q)])
    lim = np.asarray(act.saturation, dtype=float)
    return np.minimum(np.maximum(u, -lim), lim)


def _error(loop: NumericLoop, t: float, x, v, u_star) -> np.ndarray:
    """Hold error in channel units, or in the input's units (``trigger.error_units``)."""
    if loop.trigger.error_units == "physical":
        return np.asarray(loop.input_map(t, x, v), dtype=float) - np.asarray(loop.input_map(t, x, u_star), dtype=float)
    return v - u_star


def _fire(loop: NumericLoop, j: int, eps, e_n, theta, last: list) -> np.ndarray:
    """Which channels transmit at tick ``j``: first tick, trigger, dwell, scope."""
    m = len(eps)
    fire = np.zeros(m, dtype=bool)
    for i in range(m):
        if j == 0:
            fire[i] = True
            continue
        want = _spec(loop).rule.event_np(_spec(loop), eps[i], e_n[i], theta[i])
        if want and loop.dwell_samples > 0 and last[i] is not None and j - last[i] < loop.dwell_samples:
            want = False
        fire[i] = want
    if loop.trigger.scope == "vector" and fire.any():
        fire[:] = True
    return fire


def _hold(loop: NumericLoop, t: float, x, fire, v_held, u_cmd) -> tuple:
    """``(u_cmd, v_eff, sent)`` after the transmitting channels refreshed ``v_held``."""
    if loop.actuator.hold == "physical":
        if fire.any():
            u_cmd = loop.input_map(t, x, v_held)
        return u_cmd, loop.inverse_input_map(t, x, u_cmd), u_cmd.copy()
    return u_cmd, v_held.copy(), v_held.copy()


def _spec(loop: NumericLoop) -> TriggerSpec:
    """The trigger settings as the rules take them (their NumPy twins run here)."""
    return TriggerSpec(loop.trigger, loop.dwell_samples, loop.p_exp, loop.q_exp)


def simulate_reference(loop: NumericLoop, x0, samples: int, p=(), c0=(), theta0: Optional[float] = None) -> dict:
    """Run ``samples`` ticks of the loop from ``x0``.

    Parameters
    ----------
    loop : NumericLoop
    x0 : array_like
        Physical initial state.
    samples : int
    p : array_like
        Plant parameters passed to ``rhs``.
    c0 : array_like
        Initial controller-internal states.
    theta0 : float, optional
        Overrides ``trigger.theta0``.

    Returns
    -------
    dict
        ``x, u, u_star, dhat, theta, event, e1`` shaped ``(rows, N)``.
    """
    dt, act, trg, obs = loop.sample_time, loop.actuator, loop.trigger, loop.observer
    method = get_integrator(loop.integrator)
    x = np.asarray(x0, dtype=float).copy()
    p = np.asarray(p, dtype=float)
    c = np.asarray(c0, dtype=float).copy()
    x_n0 = loop.observer_terms(0.0, x)[0]
    m = x_n0.size
    xi = x_n0.copy()
    dhat = np.zeros(m)
    rule = _spec(loop).rule
    theta = np.full(m, theta0 if theta0 is not None and rule.declaration.theta else rule.theta0(trg))
    v_held = np.zeros(m)
    u_cmd = None
    last = [None] * m
    fifo: deque = deque()
    zero_cmd = None
    rec = {k: [] for k in ("x", "u", "u_star", "dhat", "theta", "event", "e1")}
    for j in range(samples):
        t = j * dt
        x_n, f_n, g_n = loop.observer_terms(t, x)
        u_star, e1, e_n, c_dot = loop.law(t, x, dhat, c)
        if u_cmd is None:
            u_cmd = np.zeros_like(loop.input_map(t, x, v_held))
        v_eff = loop.inverse_input_map(t, x, u_cmd) if act.hold == "physical" else v_held
        fire = _fire(loop, j, _error(loop, t, x, v_eff, u_star), e_n, theta, last)
        for i in range(m):
            if fire[i]:
                v_held[i] = u_star[i]
                last[i] = j
        u_cmd, v_eff_new, sent = _hold(loop, t, x, fire, v_held, u_cmd)
        eps_post = np.where(fire, 0.0, _error(loop, t, x, v_eff_new, u_star))
        if zero_cmd is None:
            zero_cmd = np.zeros_like(sent)
            fifo.extend([zero_cmd.copy() for _ in range(act.delay_samples)])
        fifo.append(sent)
        received = fifo.popleft()

        def applied(tt, xx):
            u = received if act.hold == "physical" else loop.input_map(tt, xx, received)
            return _saturate(u, act)

        u_app = applied(t, x)
        rec["x"].append(x.copy()); rec["u"].append(u_app); rec["u_star"].append(u_star); rec["dhat"].append(dhat.copy())
        rec["theta"].append(theta.copy()); rec["event"].append(fire.astype(float)); rec["e1"].append(e1)
        # plant: the integrator's NumPy twin, with substeps
        h = dt / loop.substeps
        xk = x.copy()
        f = lambda tt, xx: loop.rhs(tt, xx, applied(tt, xx), loop.disturbance(tt, xx), p)  # noqa: E731
        for s in range(loop.substeps):
            xk = method.numpy_step(f, t + s * h, xk, h)
        # observer (Euler, this tick's data)
        v_obs = u_star if obs.input == "commanded" else loop.inverse_input_map(t, x, u_app)
        xi, dhat = obs.numpy_step(dt, xi, dhat, x_n, v_obs, f_n, g_n)
        c = c + dt * c_dot
        theta = np.array([rule.update_np(_spec(loop), dt, theta[i], e_n[i], eps_post[i], bool(fire[i])) for i in range(m)])
        x = xk
    return {k: np.array(v, dtype=float).T for k, v in rec.items()}


__all__ = ["NumericLoop", "from_loop_model", "simulate_reference", "sig"]
