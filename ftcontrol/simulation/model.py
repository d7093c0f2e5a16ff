"""`LoopModel`: everything the engine needs about one closed loop, as CasADi Functions and numbers.

A `LoopModel` is built from a `Problem` by `ftcontrol.simulation.build_loop` (or by
hand in the tests); `ftcontrol.simulation.tick` turns it into the controller tick
and the plant step, `ftcontrol.simulation.runner.Engine` into a compiled run.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import casadi as ca

from ..observers import ObserverGains
from ..triggers import TriggerSpec
from .actuator import ActuatorSettings


@dataclass(frozen=True, eq=False)
class LoopModel:
    """Everything the engine needs, as CasADi Functions and numbers.

    Attributes
    ----------
    name : str
    rhs : casadi.Function
        ``(t, x, u, d, p) -> x'``: the true plant ``F``.
    disturbance : casadi.Function
        ``(t, x) -> d``: the physical disturbance signals.
    input_map, inverse_input_map : casadi.Function
        ``(t, x, v) -> u`` and ``(t, x, u) -> v`` (``Phi`` and ``Phi^{-1}``).
    law : casadi.Function
        ``(t, x, dhat, c) -> (u*, e1, e_n, c')`` for all channels stacked.
    observer_terms : casadi.Function
        ``(t, x) -> (x_n, f_n, g_n)`` of every channel's last equation.
    lumped : casadi.Function or None
        ``(t, x, u, d, p) -> D``: the true lumped disturbance (for metrics only).
    observer : ObserverGains
    trigger : TriggerSpec
    actuator : ActuatorSettings
    sample_time : float
    substeps : int
    divergence_bound : float
    x0, p0 : tuple of float
        Default initial state and plant parameters.
    c_init : casadi.Function or None
        ``(x0) -> c0``: controller-internal states at ``t = 0`` (none if ``None``).
    identity_map : bool
        True when ``Phi(t, x, v) = v`` (skips the inverse map).
    integrator : str
        Name of the plant integrator (`ftcontrol.simulation.integrators.INTEGRATORS`).
    """

    name: str
    rhs: ca.Function
    disturbance: ca.Function
    input_map: ca.Function
    inverse_input_map: ca.Function
    law: ca.Function
    observer_terms: ca.Function
    lumped: Optional[ca.Function]
    observer: ObserverGains
    trigger: TriggerSpec
    actuator: ActuatorSettings
    sample_time: float
    substeps: int
    divergence_bound: float
    x0: tuple
    p0: tuple = ()
    c_init: Optional[ca.Function] = None
    identity_map: bool = False
    integrator: str = "rk4"

    @property
    def nx(self) -> int:
        """Number of physical states."""
        return self.rhs.size1_in(1)

    @property
    def nu(self) -> int:
        """Number of physical inputs."""
        return self.rhs.size1_in(2)

    @property
    def nd(self) -> int:
        """Number of physical disturbance inputs."""
        return self.rhs.size1_in(3)

    @property
    def np(self) -> int:
        """Number of plant parameters carried in ``p``."""
        return self.rhs.size1_in(4)

    @property
    def m(self) -> int:
        """Number of channels."""
        return self.law.size1_out(0)

    @property
    def nc(self) -> int:
        """Number of controller-internal states."""
        return self.law.size1_in(3)

    @property
    def width(self) -> int:
        """Entries of one transmitted command."""
        return self.nu if self.actuator.hold == "physical" else self.m


__all__ = ["LoopModel"]
