"""The actuator side of the network: zero-order hold, delay FIFO, saturation.

These are CasADi SX building blocks used inside the engine's sample-step
function (`ftcontrol.simulation.tick`); none of them runs per-step Python.

What is held
------------
The controller *transmits* a command at each event and the actuator holds the
last command it received (zero-order hold, Eq. (29)). For a plant whose channels
are coupled to the physical inputs through an input map ``u = Phi(t, x, v)``
(computed-torque pre-compensation of a manipulator, for instance) two choices
exist:

``hold = "physical"`` (default)
    The controller evaluates ``u = Phi(t_k, x(t_k), v)`` at the event and sends
    the *physical* command (the torque). The actuator holds that torque. This is
    what a networked drive does: it receives a torque set-point over the bus and
    has no model of the arm. Between events the channel input the plant actually
    sees, ``Phi^{-1}(t, x(t), u_held)``, drifts as ``M(q)`` changes; the trigger
    measures exactly that drift (see `ftcontrol.triggers`).
``hold = "channel"``
    The controller sends the channel commands ``v`` and the actuator node runs the
    pre-compensation ``u(t) = Phi(t, x(t), v_held)`` continuously. This matches
    the channel-wise theory exactly (each channel sees a piecewise-constant
    ``v_j``) but needs the model at the actuator.

For a single chain (``Phi(t, x, v) = v``) both choices are the same.

Delay
-----
Section 6.5.1: "at step k the actuator receives ``u^cmd_{k-d}``". The FIFO holds
the last ``d`` transmitted commands. Before the first command has arrived the
actuator outputs zero (nothing has been received yet); `docs/timing.md` states it.

Saturation
----------
``sat(u) = min(max(u, -u_max), u_max)`` per input, but only for finite ``u``.
CasADi's ``fmax(nan, 0)`` is 0 (reliability anchors, section 3), so a NaN command
would silently become a bound. `saturate` checks finiteness first and passes a
non-finite command through unchanged, so the engine's fault detection sees it.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal, Optional, Sequence

import casadi as ca

HoldMode = Literal["physical", "channel"]
#: Every hold mode, and the actuator codes of releases before 0.2 -> their names.
HOLD_MODES = ("physical", "channel")
OLD_HOLD_CODES = {"u": "physical", "v": "channel"}


@dataclass(frozen=True)
class ActuatorSettings:
    """Zero-order hold, network delay and saturation of the actuator.

    Attributes
    ----------
    hold : {"physical", "channel"}
        Which command is transmitted and held (see the module docstring); the old
        codes ``"u"``/``"v"`` are accepted with a `FutureWarning`.
    delay_samples : int
        FIFO length ``d >= 0``: the actuator applies the command sent ``d``
        samples earlier (Section 6.5.1).
    saturation : tuple of float or None
        Symmetric limit per physical input; ``None`` disables saturation.
    saturation_kind : {"componentwise", "norm", "thrust-tilt"}
        ``"norm"`` limits ``||u||`` to ``saturation[0]`` instead (a thrust vector);
        ``"thrust-tilt"`` limits the thrust to ``saturation[0]`` and the roll/pitch
        commands to ``tilt_limit`` (see `saturate_thrust_tilt`).
    tilt_limit : float or None
        Roll/pitch limit in rad (``"thrust-tilt"`` only).
    """

    hold: HoldMode = "physical"
    delay_samples: int = 0
    saturation: Optional[tuple[float, ...]] = None
    saturation_kind: Literal["componentwise", "norm", "thrust-tilt"] = "componentwise"
    tilt_limit: Optional[float] = None

    def __post_init__(self) -> None:
        if self.hold in OLD_HOLD_CODES:
            new = OLD_HOLD_CODES[self.hold]
            warnings.warn(f"ActuatorSettings.hold: {self.hold!r} is deprecated; write hold={new!r}", FutureWarning, stacklevel=3)
            object.__setattr__(self, "hold", new)
        # Any other value would silently act as "channel" wherever the code tests hold == "physical".
        if self.hold not in HOLD_MODES:
            raise ValueError(f"ActuatorSettings.hold: must be 'physical' or 'channel', got {self.hold!r}")

    def apply(self, u: ca.SX) -> ca.SX:
        """Saturate a physical command (see `saturate` and `saturate_norm`).

        Parameters
        ----------
        u : casadi.SX
            Column of physical commands.
        """
        if self.saturation is None:
            return u
        if self.saturation_kind == "norm":
            return saturate_norm(u, self.saturation[0])
        if self.saturation_kind == "thrust-tilt":
            return saturate_thrust_tilt(u, self.saturation[0], self.tilt_limit)
        return saturate(u, self.saturation)


def is_finite(x: ca.SX) -> ca.SX:
    """Elementwise 1 where ``x`` is finite (not NaN, not +-inf), else 0.

    Parameters
    ----------
    x : casadi.SX
    """
    # x == x is false only for NaN; fabs(x) < inf is false for +-inf and NaN.
    return ca.logic_and(x == x, ca.fabs(x) < ca.inf)


def all_finite(x: ca.SX) -> ca.SX:
    """Scalar 1 when every entry of ``x`` is finite.

    Parameters
    ----------
    x : casadi.SX
    """
    flags = is_finite(x)
    out = ca.SX(1)
    for k in range(flags.numel()):
        out = ca.logic_and(out, flags[k])
    return out


def saturate(u: ca.SX, limits: Optional[Sequence[float]]) -> ca.SX:
    """Clip ``u`` to ``[-limit, limit]`` per entry, never hiding a NaN.

    Parameters
    ----------
    u : casadi.SX
        Column of physical commands.
    limits : sequence of float or None
        One positive limit per entry (``inf`` allowed); ``None`` returns ``u``.

    Returns
    -------
    casadi.SX
        The saturated command. A non-finite entry is returned unchanged (NaN stays
        NaN, and ``+-inf`` stays infinite) instead of becoming a bound.
    """
    if limits is None:
        return u
    if len(limits) != u.numel():
        raise ValueError(f"saturation has {len(limits)} limits for {u.numel()} inputs")
    out = []
    for k, lim in enumerate(limits):
        uk = u[k]
        clipped = ca.fmin(ca.fmax(uk, -float(lim)), float(lim))
        out.append(ca.if_else(is_finite(uk), clipped, uk))
    return ca.vertcat(*out)


def saturate_norm(u: ca.SX, limit: float) -> ca.SX:
    """Scale ``u`` onto the ball ``||u|| <= limit`` (a thrust vector), never hiding a NaN.

    Parameters
    ----------
    u : casadi.SX
        Column of physical commands.
    limit : float
        Positive bound on the Euclidean norm.

    Returns
    -------
    casadi.SX
        ``u`` scaled by ``min(1, limit/||u||)``; a non-finite ``u`` unchanged.
    """
    norm = ca.norm_2(u)
    scale = ca.if_else(norm > float(limit), float(limit) / ca.if_else(norm > 0, norm, 1), 1)
    return ca.if_else(all_finite(u), u * scale, u)


def saturate_thrust_tilt(u: ca.SX, thrust_limit: float, tilt_limit: Optional[float]) -> ca.SX:
    """Limit a force vector's thrust and tilt, as an attitude loop can realise it.

    The force is ``u = T (cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta))`` (zero
    yaw, ZYX angles; `symbolic.models.thrust_and_tilt`). The thrust ``T = ||u||`` is
    clipped to ``[0, thrust_limit]`` and ``phi = asin(-u_y / T)``,
    ``theta = atan2(u_x, u_z)`` to ``[-tilt_limit, tilt_limit]``; the force is then
    rebuilt from the clipped values. A force that already satisfies both limits is
    returned exactly (the rebuild is skipped), so no rounding is added.

    Parameters
    ----------
    u : casadi.SX
        The 3-vector force command (N).
    thrust_limit : float
        Largest thrust (N).
    tilt_limit : float or None
        Largest roll/pitch command (rad); ``None`` limits the thrust only.

    Returns
    -------
    casadi.SX
        The realisable force; a non-finite ``u`` unchanged (NaN is never hidden).
    """
    if u.numel() != 3:
        raise ValueError(f"thrust-tilt saturation needs a 3-vector force, got {u.numel()} inputs")
    if tilt_limit is None:
        return saturate_norm(u, thrust_limit)
    thrust = ca.norm_2(u)
    safe = ca.if_else(thrust > 0, thrust, 1)
    phi = ca.asin(ca.fmin(ca.fmax(-u[1] / safe, -1), 1))
    theta = ca.atan2(u[0], u[2])
    lim = float(tilt_limit)
    phi_c = ca.fmin(ca.fmax(phi, -lim), lim)
    theta_c = ca.fmin(ca.fmax(theta, -lim), lim)
    thrust_c = ca.fmin(thrust, float(thrust_limit))
    rebuilt = thrust_c * ca.vertcat(ca.cos(phi_c) * ca.sin(theta_c), -ca.sin(phi_c), ca.cos(phi_c) * ca.cos(theta_c))
    inside = ca.logic_and(ca.logic_and(thrust <= float(thrust_limit), ca.fabs(phi) <= lim), ca.fabs(theta) <= lim)
    out = ca.if_else(ca.logic_or(inside, thrust == 0), u, rebuilt)
    return ca.if_else(all_finite(u), out, u)


def delay_fifo(buffer: ca.SX, command: ca.SX, width: int, depth: int) -> tuple[ca.SX, ca.SX]:
    """Push ``command`` into a FIFO of ``depth`` commands and pop the oldest.

    Parameters
    ----------
    buffer : casadi.SX
        ``depth * width`` entries, oldest command first.
    command : casadi.SX
        The command transmitted at this tick (``width`` entries).
    width, depth : int
        Entries per command; number of samples of delay ``d``.

    Returns
    -------
    applied : casadi.SX
        What reaches the actuator now: the command sent ``depth`` ticks ago
        (``command`` itself when ``depth == 0``).
    new_buffer : casadi.SX
        The FIFO after the push.
    """
    if depth == 0:
        return command, buffer
    applied = buffer[0:width]
    # Explicit bounds: an open slice of a one-command buffer would not be empty.
    new_buffer = command if depth == 1 else ca.vertcat(buffer[width : depth * width], command)
    return applied, new_buffer


__all__ = ["HoldMode", "HOLD_MODES", "OLD_HOLD_CODES", "ActuatorSettings", "is_finite", "all_finite", "saturate", "saturate_norm", "saturate_thrust_tilt", "delay_fifo"]
