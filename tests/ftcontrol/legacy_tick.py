"""The v0.1.0 engine tick and trigger functions, verbatim (one hand-written SX function), kept as a test oracle.

`ftcontrol.simulation.tick.build_step` composes the controller tick and the plant
step; `tests/ftcontrol/test_tick_split.py` requires its records to equal this
function's bit for bit (classical RK4 only: this is the tick before the integrator
registry). The only edit: v0.1.0's ``sign = "ft"`` is spelled ``kind = "fixed_time"`` now.
"""
from __future__ import annotations

import casadi as ca

from ftcontrol.observers.ftdo import ftdo_euler_step, sig
from ftcontrol.simulation.actuator import all_finite, delay_fifo


def wants_event(spec: TriggerSpec, eps, e_n, theta):
    """The per-channel triggering condition (without dwell and scope), Eq. (27).

    Parameters
    ----------
    spec : TriggerSpec
    eps : casadi.SX
        Measurement error ``eps`` per channel (pre-reset).
    e_n : casadi.SX
        Last backstepping error per channel.
    theta : casadi.SX
        Dynamic-trigger state per channel.

    Returns
    -------
    casadi.SX
        1 for "transmit", per channel.
    """
    s = spec.settings
    if s.kind == "periodic":
        return ca.SX.ones(eps.shape) if isinstance(eps, ca.SX) else eps * 0 + 1
    threshold = s.eta * e_n**2 + s.m
    if s.kind in ("dynamic", "fixed_time"):
        threshold = threshold + s.sigma * theta
    return eps**2 > threshold


def theta_step(spec: TriggerSpec, dt: float, theta, e_n, eps_post):
    """One explicit-Euler step of ``theta`` (Eq. (28) or its corrected forms).

    Parameters
    ----------
    spec : TriggerSpec
    dt : float
        Sample time.
    theta, e_n, eps_post : casadi.SX
        Current ``theta``, the last backstepping error and the post-reset
        measurement error.

    Returns
    -------
    theta_next : casadi.SX
        Unchanged for the periodic and static triggers.
    clipped : casadi.SX
        1 where the projection ``theta <- max(theta, 0)`` was active.
    """
    s = spec.settings
    if s.kind not in ("dynamic", "fixed_time"):
        return theta, theta * 0
    if s.kind == "fixed_time":
        rate = -s.mu * theta - s.mu1 * sig(theta, spec.p) - s.mu2 * sig(theta, spec.q) + s.eta * e_n**2 + s.m - eps_post**2
    elif s.sign == "girard":
        rate = -s.mu * theta + s.eta * e_n**2 + s.m - eps_post**2
    elif s.sign == "paper":
        rate = -s.mu * theta + eps_post**2 - s.eta * e_n**2
    else:  # pragma: no cover - TriggerSettings is validated by the loader
        raise ValueError(f"trigger.sign: unknown sign {s.sign!r}; allowed: girard, paper, ft")
    nxt = theta + dt * rate
    if spec.projects:
        return ca.fmax(nxt, 0), nxt < 0
    return nxt, theta * 0


class StateLayout:
    """The v0.1.0 engine state (no ``gains`` block: every gain was a literal)."""

    NAMES = ("x", "xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "fifo", "c", "p", "started", "dead")

    def __init__(self, sizes):
        self.sizes = sizes

    @classmethod
    def of(cls, model):
        m = model.m
        d = model.actuator.delay_samples
        return cls((model.nx, m, m, m, m, model.nu, m, d * model.width, model.nc, model.np, 1, 1))

    @property
    def size(self):
        return int(sum(self.sizes))

    def split(self, z):
        out, k = {}, 0
        for name, n in zip(self.NAMES, self.sizes):
            out[name] = z[k : k + n]
            k += n
        return out


def legacy_state(z0, model):
    """The v0.1.0 state of a current initial state: the same blocks without ``gains``."""
    from ftcontrol.simulation.layout import StateLayout as Current

    import numpy as np

    gains = Current.of(model).slices()["gains"]
    return np.delete(z0, np.arange(gains.start, gains.stop))


def _any(flags) -> ca.SX:
    out = ca.SX(0)
    for k in range(flags.numel()):
        out = ca.logic_or(out, flags[k])
    return out


def legacy_build_step(model) -> ca.Function:
    """Build the SX sample-step Function ``step(z, j) -> (z_next, y)``.

    Parameters
    ----------
    model : LoopModel

    ``j`` is the sample index; the tick time is ``t_j = j * sample_time`` (computed,
    not accumulated, so it carries no round-off drift).
    """
    lay = StateLayout.of(model)
    z = ca.SX.sym("z", lay.size)
    j = ca.SX.sym("j")
    s = lay.split(z)
    dt = float(model.sample_time)
    t = j * dt
    m, act = model.m, model.actuator
    x, xi, dhat, theta, v_held, u_cmd = s["x"], s["xi"], s["dhat"], s["theta"], s["v_held"], s["u_cmd"]
    k_last, fifo, c, p, started, dead = s["k_last"], s["fifo"], s["c"], s["p"], s["started"], s["dead"]

    def inverse(tt, xx, uu):
        return uu if model.identity_map else model.inverse_input_map(tt, xx, uu)

    # 1-2. measure; observer output at this tick (its state was advanced last tick).
    x_n, f_n, g_n = model.observer_terms(t, x)
    # 3. ideal control.
    u_star, e1, e_n, c_dot = model.law(t, x, dhat, c)
    # 4. trigger. eps is the channel input the held command produces now, minus u*.
    v_eff = inverse(t, x, u_cmd) if act.hold == "physical" else v_held
    eps = v_eff - u_star
    want = wants_event(model.trigger, eps, e_n, theta)
    if model.trigger.dwell_samples > 0:
        want = ca.logic_and(want, (j - k_last) >= model.trigger.dwell_samples)
    fire = ca.logic_or(want, started == 0)  # t = 0 always transmits
    if model.trigger.settings.scope == "vector":
        fire = ca.repmat(_any(fire), m, 1)
    any_fire = _any(fire)
    # 5. hold: refresh the transmitted channels, recompute the physical command.
    v_held_new = ca.if_else(fire, u_star, v_held)
    if act.hold == "physical":
        u_cmd_new = ca.if_else(any_fire, model.input_map(t, x, v_held_new), u_cmd)
        v_eff_new = inverse(t, x, u_cmd_new)
        sent = u_cmd_new
    else:
        u_cmd_new = u_cmd
        v_eff_new = v_held_new
        sent = v_held_new
    eps_post = ca.if_else(fire, 0, v_eff_new - u_star)  # Algorithm 1, line 9: eps = 0
    # 6. delay FIFO.
    received, fifo_new = delay_fifo(fifo, sent, model.width, act.delay_samples)

    # 7. saturation, as a function of (t, x) inside the sample (hold "channel" recomputes Phi).
    def applied(tt, xx):
        u = received if act.hold == "physical" else model.input_map(tt, xx, received)
        return act.apply(u)

    # 8. integrate the plant over one sample: RK4 with substeps, input held.
    h = dt / model.substeps
    d_ok = ca.SX(1)
    xk = x
    for i in range(model.substeps):
        ti = t + i * h
        ks = []
        for (dtau, w) in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
            xs = xk if w is None else xk + (dtau * h) * ks[w]
            ts = ti + dtau * h
            dist = model.disturbance(ts, xs)
            d_ok = ca.logic_and(d_ok, all_finite(dist))
            ks.append(model.rhs(ts, xs, applied(ts, xs), dist, p))
        xk = xk + (h / 6.0) * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])

    u_app = applied(t, x)
    d_now = model.disturbance(t, x)
    v_app = inverse(t, x, u_app)
    # Observer: Euler step with this tick's measurement and applied input.
    xi_new, dhat_new = ftdo_euler_step(model.observer, dt, xi, dhat, x_n, v_app, f_n, g_n)
    c_new = c + dt * c_dot
    # 9. theta, with the post-reset eps.
    theta_new, clipped = theta_step(model.trigger, dt, theta, e_n, eps_post)
    k_last_new = ca.if_else(fire, j, k_last)
    lumped = model.lumped(t, x, u_app, d_now, p) if model.lumped is not None else ca.SX.zeros(m)

    # Faults, by priority: bad u*, bad disturbance, bad state, state beyond bound, bad internal state.
    over = _any(ca.fabs(xk) > model.divergence_bound)
    internal_ok = all_finite(ca.vertcat(xi_new, dhat_new, theta_new, c_new))
    fault = ca.if_else(
        all_finite(u_star) == 0, 2,
        ca.if_else(d_ok == 0, 1,
                   ca.if_else(all_finite(xk) == 0, 3,
                              ca.if_else(over, 4, ca.if_else(internal_ok == 0, 5, 0)))),
    )
    dead_new = ca.logic_or(dead, fault > 0)
    z_cand = ca.vertcat(xk, xi_new, dhat_new, theta_new, v_held_new, u_cmd_new, k_last_new, fifo_new, c_new, p, ca.SX(1), ca.SX(0))
    z_frozen = ca.vertcat(z[:-1], ca.SX(1))
    z_next = ca.if_else(dead_new, z_frozen, z_cand)
    y = ca.vertcat(x, u_app, u_star, dhat, theta, fire, e1, lumped, fault, clipped)
    # cse: common-subexpression elimination merges the repeated plant, map and
    # disturbance evaluations of the RK stages (3021 -> 2013 instructions on the
    # manipulator, about 25 % less CPU per run; identical values, no reassociation).
    return ca.Function("sample_step", [z, j], [z_next, y], ["z", "j"], ["z_next", "y"], {"cse": True})
