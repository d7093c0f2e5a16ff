"""One sample of the loop as two CasADi Functions: the controller tick and the plant step.

`docs/timing.md` fixes what happens in one sample. The controller side of it,

    measure -> observer output -> u* -> trigger (with theta) -> hold -> saturate
            -> observer, theta and filter updates with the applied command,

is `build_controller_tick`, a Function of the measurement and the controller's own
state only (every block an explicit input and output, `CONTROLLER_TICK_INPUTS` and
`CONTROLLER_TICK_OUTPUTS`): this is the code a controller board runs, and what
`ftcontrol.export` generates C from. The plant side,

    delay FIFO -> actuator (saturation, ``Phi`` for ``hold = "channel"``)
            -> integrate the plant over the sample (`ftcontrol.simulation.integrators`),

is `build_plant_step`. `build_step` composes the two into the engine's
``sample_step(z, j) -> (z_next, y)`` over the state layout of
`ftcontrol.simulation.layout`; SX calls inline, so the composed step is the same
expression graph as one hand-written tick, and common-subexpression elimination
merges what both sides evaluate (the applied command at ``t_j``).
"""
from __future__ import annotations

import casadi as ca

from .actuator import all_finite, delay_fifo
from .integrators import get_integrator
from .layout import StateLayout, any_of, record_sizes
from .runtime import gain_names, symbolic_model

#: ``(name, size)`` of the inputs of `build_controller_tick`, in order (sizes as
#: attribute names of `LoopModel`; ``arrived`` has ``width`` rows when
#: ``delay_samples > 0`` and none otherwise; ``gains`` has one row per
#: `ftcontrol.simulation.runtime.gain_names`, or none with ``runtime_gains=False``).
CONTROLLER_TICK_INPUTS = (
    ("j", "1"), ("x", "nx"), ("xi", "m"), ("dhat", "m"), ("theta", "m"), ("v_held", "m"), ("u_cmd", "nu"),
    ("k_last", "m"), ("c", "nc"), ("started", "1"), ("arrived", "width if delay else 0"), ("gains", "ng"),
)

#: ``(name, size)`` of the outputs of `build_controller_tick`, in order.
CONTROLLER_TICK_OUTPUTS = (
    ("xi_next", "m"), ("dhat_next", "m"), ("theta_next", "m"), ("v_held_next", "m"), ("u_cmd_next", "nu"),
    ("k_last_next", "m"), ("c_next", "nc"), ("started_next", "1"), ("sent", "width"), ("u_applied", "nu"),
    ("u_star", "m"), ("e1", "m"), ("event", "m"), ("clipped", "m"), ("fault", "1"),
)


def _inverse(model, t, x, u):
    """``Phi^{-1}(t, x, u)``, skipped for an identity input map."""
    return u if model.identity_map else model.inverse_input_map(t, x, u)


def applied_input(model, t, x, received):
    """The physical input the actuator applies at ``(t, x)`` while holding ``received``.

    With ``hold = "physical"`` the received command is the physical one; with ``hold = "channel"``
    the actuator evaluates ``Phi(t, x, v)`` itself. Saturation last (`ActuatorSettings.apply`).

    Parameters
    ----------
    model : LoopModel
    t, x : casadi.SX
        Time and plant state.
    received : casadi.SX
        The command the actuator holds (``width`` entries).

    Returns
    -------
    casadi.SX
    """
    u = received if model.actuator.hold == "physical" else model.input_map(t, x, received)
    return model.actuator.apply(u)


def trigger_error(model, t, x, v, u_star):
    """The hold error the trigger sees: ``v - u*`` (channel units) or ``Phi(v) - Phi(u*)`` (physical).

    Parameters
    ----------
    model : LoopModel
    t, x : casadi.SX
        Time and plant state.
    v, u_star : casadi.SX
        Held and ideal channel inputs (``m`` entries).

    Raises
    ------
    ValueError
        For ``trigger.error_units = "physical"`` when inputs and channels differ in number.
    """
    if model.trigger.settings.error_units != "physical":
        return v - u_star
    if model.nu != model.m:
        raise ValueError(f"trigger.error_units = 'physical' needs one input per channel (nu = {model.nu}, m = {model.m})")
    return model.input_map(t, x, v) - model.input_map(t, x, u_star)


def _decide(model, j, eps, e_n, theta, k_last, started):
    """Which channels transmit at tick ``j`` (trigger, dwell, first tick, scope)."""
    trig = model.trigger
    want = trig.rule.event(trig, eps, e_n, theta)  # the registered rule (ftcontrol.triggers)
    if trig.dwell_samples > 0:
        want = ca.logic_and(want, (j - k_last) >= trig.dwell_samples)
    fire = ca.logic_or(want, started == 0)  # t = 0 always transmits
    if trig.settings.scope == "vector":
        fire = ca.repmat(any_of(fire), model.m, 1)
    return fire


def _hold(model, t, x, fire, u_star, v_held, u_cmd):
    """Refresh the transmitted channels; ``(v_held', u_cmd', sent, eps_post)``."""
    v_held_new = ca.if_else(fire, u_star, v_held)
    if model.actuator.hold == "physical":
        u_cmd_new = ca.if_else(any_of(fire), model.input_map(t, x, v_held_new), u_cmd)
        v_eff_new = _inverse(model, t, x, u_cmd_new)
        sent = u_cmd_new
    else:
        u_cmd_new = u_cmd
        v_eff_new = v_held_new
        sent = v_held_new
    eps_post = ca.if_else(fire, 0, trigger_error(model, t, x, v_eff_new, u_star))  # Algorithm 1, line 9: eps = 0
    return v_held_new, u_cmd_new, sent, eps_post


def _tick_symbols(model, runtime_gains: bool) -> dict:
    sizes = {"1": 1, "nx": model.nx, "m": model.m, "nu": model.nu, "nc": model.nc,
             "ng": len(gain_names(model)) if runtime_gains else 0,
             "width if delay else 0": model.width if model.actuator.delay_samples > 0 else 0}
    return {name: ca.SX.sym(name, sizes[size]) for name, size in CONTROLLER_TICK_INPUTS}


def build_controller_tick(model, runtime_gains: bool = True) -> ca.Function:
    """The controller side of one sample as a CasADi Function (`docs/timing.md`, steps 1-5, 8, 9).

    Parameters
    ----------
    model : LoopModel
    runtime_gains : bool
        Read the trigger and observer gains from the ``gains`` input (default; see
        `ftcontrol.simulation.runtime`) or compile the model's values in (``gains``
        then has no rows).

    Returns
    -------
    casadi.Function
        ``controller_tick`` with the named inputs of `CONTROLLER_TICK_INPUTS` and
        outputs of `CONTROLLER_TICK_OUTPUTS` (see `ftcontrol.simulation.controller_tick`
        for their meaning).
    """
    a = _tick_symbols(model, runtime_gains)
    if runtime_gains:
        model = symbolic_model(model, a["gains"])
    j, x, xi, dhat, theta, c, started = a["j"], a["x"], a["xi"], a["dhat"], a["theta"], a["c"], a["started"]
    dt = float(model.sample_time)
    t = j * dt
    # 1-2. measure; observer output at this tick (its state was advanced last tick).
    x_n, f_n, g_n = model.observer_terms(t, x)
    # 3. ideal control, Eq. (25).
    u_star, e1, e_n, c_dot = model.law(t, x, dhat, c)
    # 4. trigger. eps is the channel input the held command produces now, minus u*, Eq. (26).
    v_eff = _inverse(model, t, x, a["u_cmd"]) if model.actuator.hold == "physical" else a["v_held"]
    fire = _decide(model, j, trigger_error(model, t, x, v_eff, u_star), e_n, theta, a["k_last"], started)
    # 5. hold.
    v_held_new, u_cmd_new, sent, eps_post = _hold(model, t, x, fire, u_star, a["v_held"], a["u_cmd"])
    # 6-7. the command the actuator applies now: sent d ticks ago (or now), saturated.
    received = a["arrived"] if model.actuator.delay_samples > 0 else sent
    u_app = applied_input(model, t, x, received)
    # 8. observer: Euler step with this tick's measurement and applied input (or, as an
    # ablation, observer.input = "commanded": the law's u* before hold and saturation).
    v_obs = u_star if model.observer.input == "commanded" else _inverse(model, t, x, u_app)
    xi_new, dhat_new = model.observer.step(dt, xi, dhat, x_n, v_obs, f_n, g_n)
    c_new = c + dt * c_dot
    # 9. theta, with the post-reset eps.
    theta_new, clipped = model.trigger.rule.update(model.trigger, dt, theta, e_n, eps_post, fire)
    k_last_new = ca.if_else(fire, j, a["k_last"])
    internal_ok = all_finite(ca.vertcat(xi_new, dhat_new, theta_new, c_new))
    fault = ca.if_else(all_finite(u_star) == 0, 2, ca.if_else(internal_ok == 0, 5, 0))
    outs = [xi_new, dhat_new, theta_new, v_held_new, u_cmd_new, k_last_new, c_new, ca.SX(1), sent, u_app,
            u_star, e1, fire, clipped, fault]
    return ca.Function("controller_tick", list(a.values()), outs, list(a), [n for n, _ in CONTROLLER_TICK_OUTPUTS])


def build_plant_step(model) -> ca.Function:
    """The plant side of one sample: delay FIFO, actuator and integration over ``[t_j, t_j+1]``.

    Parameters
    ----------
    model : LoopModel

    Returns
    -------
    casadi.Function
        ``plant_step(j, x, fifo, sent, p) -> (x_next, fifo_next, u_applied, D, fault)``:
        ``j`` the tick index (``t_j = j * sample_time``); ``x`` (nx) the plant state at
        ``t_j``; ``fifo`` (``delay_samples * width``) the commands in flight, oldest
        first; ``sent`` (width) the command transmitted at this tick; ``p`` (np) the
        true plant parameters. ``x_next`` is ``x(t_j+1)`` from ``substeps`` steps of
        the model's integrator with the received command held (with ``hold = "channel"``
        the actuator re-evaluates ``Phi`` at every stage); ``u_applied`` (nu) the
        applied input at ``t_j``; ``D`` (m) the true lumped disturbance at ``t_j``
        (zeros without a ``lumped`` Function); ``fault`` 1 (non-finite disturbance at
        a stage), 3 (non-finite state), 4 (beyond ``divergence_bound``) or 0.
    """
    j = ca.SX.sym("j")
    x = ca.SX.sym("x", model.nx)
    fifo = ca.SX.sym("fifo", model.actuator.delay_samples * model.width)
    sent = ca.SX.sym("sent", model.width)
    p = ca.SX.sym("p", model.np)
    dt = float(model.sample_time)
    t = j * dt
    received, fifo_new = delay_fifo(fifo, sent, model.width, model.actuator.delay_samples)
    d_ok = [ca.SX(1)]

    def f(ts, xs):
        dist = model.disturbance(ts, xs)
        d_ok[0] = ca.logic_and(d_ok[0], all_finite(dist))
        return model.rhs(ts, xs, applied_input(model, ts, xs, received), dist, p)

    method = get_integrator(model.integrator)
    h = dt / model.substeps
    xk = x
    for i in range(model.substeps):
        xk = method.casadi_step(f, t + i * h, xk, h)
    u_app = applied_input(model, t, x, received)
    d_now = model.disturbance(t, x)
    lumped = model.lumped(t, x, u_app, d_now, p) if model.lumped is not None else ca.SX.zeros(model.m)
    over = any_of(ca.fabs(xk) > model.divergence_bound)
    fault = ca.if_else(d_ok[0] == 0, 1, ca.if_else(all_finite(xk) == 0, 3, ca.if_else(over, 4, 0)))
    return ca.Function("plant_step", [j, x, fifo, sent, p], [xk, fifo_new, u_app, lumped, fault],
                       ["j", "x", "fifo", "sent", "p"], ["x_next", "fifo_next", "u_applied", "D", "fault"])


def build_step(model, controller=None, plant=None) -> ca.Function:
    """The engine's sample step ``step(z, j) -> (z_next, y)``: controller tick, then plant step.

    Parameters
    ----------
    model : LoopModel
    controller, plant : casadi.Function, optional
        Prebuilt `build_controller_tick` and `build_plant_step` of ``model``.

    Returns
    -------
    casadi.Function
        ``sample_step``; ``z`` as `StateLayout`, ``y`` the per-sample record
        (`ftcontrol.simulation.layout.RECORD`). ``j`` is the sample index; the tick
        time is ``t_j = j * sample_time`` (computed, not accumulated, so it carries
        no round-off drift). The first fault latches ``dead`` and freezes ``z``.
    """
    ctick = controller if controller is not None else build_controller_tick(model)
    pstep = plant if plant is not None else build_plant_step(model)
    lay = StateLayout.of(model)
    z = ca.SX.sym("z", lay.size)
    j = ca.SX.sym("j")
    s = lay.split(z)
    d = model.actuator.delay_samples
    arrived = s["fifo"][0 : model.width] if d > 0 else ca.SX(0, 1)
    c_out = ctick(j, s["x"], s["xi"], s["dhat"], s["theta"], s["v_held"], s["u_cmd"], s["k_last"], s["c"], s["started"],
                  arrived, s["gains"])
    xi_n, dhat_n, theta_n, v_held_n, u_cmd_n, k_last_n, c_n, started_n, sent, _, u_star, e1, fire, clipped, c_fault = c_out
    xk, fifo_n, u_app, lumped, p_fault = pstep(j, s["x"], s["fifo"], sent, s["p"])
    # Faults, by priority: bad u*, bad disturbance, bad state, state beyond bound, bad internal state.
    fault = ca.if_else(c_fault == 2, 2, ca.if_else(p_fault > 0, p_fault, c_fault))
    dead_new = ca.logic_or(s["dead"], fault > 0)
    z_cand = ca.vertcat(xk, xi_n, dhat_n, theta_n, v_held_n, u_cmd_n, k_last_n, fifo_n, c_n, s["p"], s["gains"], started_n, ca.SX(0))
    z_next = ca.if_else(dead_new, ca.vertcat(z[:-1], ca.SX(1)), z_cand)
    y = ca.vertcat(s["x"], u_app, u_star, s["dhat"], s["theta"], fire, e1, lumped, fault, clipped)
    assert y.numel() == sum(record_sizes(model).values())
    # cse: common-subexpression elimination merges the repeated plant, map and
    # disturbance evaluations of the RK stages (3021 -> 2013 instructions on the
    # manipulator, about 25 % less CPU per run; identical values, no reassociation).
    return ca.Function("sample_step", [z, j], [z_next, y], ["z", "j"], ["z_next", "y"], {"cse": True})


__all__ = ["CONTROLLER_TICK_INPUTS", "CONTROLLER_TICK_OUTPUTS", "applied_input", "build_controller_tick",
           "build_plant_step", "build_step"]
