"""The engine state ``z``, the per-sample record ``y`` and the fault codes.

Engine state ``z`` (one column, carried from tick to tick by ``mapaccum``)::

    x (nx) | xi (m) | Dhat (m) | theta (m) | v_held (m) | u_cmd (nu) | k_last (m)
    | FIFO (d * width) | c (nc) | p (np) | gains (ng) | started (1) | dead (1)

``x`` and the FIFO belong to the plant side (`ftcontrol.simulation.tick.build_plant_step`),
``xi .. k_last``, ``c`` and ``started`` to the controller side
(`ftcontrol.simulation.tick.build_controller_tick`, `CONTROLLER_STATE`). ``c`` are
controller-internal states (command filters), ``p`` plant parameters (constant,
carried so that `Engine.run_batch` can map over them), ``gains`` the runtime gains
(constant; `ftcontrol.simulation.runtime`), ``dead`` latches the first
fault: from then on the state is frozen, so a diverging plant costs no more than a
healthy one and never produces a hang; the Python side cuts the trajectory at the
first fault.

Per-sample record ``y`` (kept small): ``x, u_applied, u*, Dhat, theta, event, e1,
D, fault, clipped`` (see `RECORD`).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

#: Fault codes written per sample (0 = healthy).
FAULTS = {
    1: "disturbance",
    2: "control",
    3: "state",
    4: "bound",
    5: "internal",
}

#: Field name of the per-sample record, in order (sizes: `record_sizes`).
RECORD = ("x", "u", "u_star", "dhat", "theta", "event", "e1", "D", "fault", "clipped")

#: The controller's own state blocks, in the order `controller_tick` takes them.
CONTROLLER_STATE = ("xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "c", "started")


@dataclass(frozen=True)
class StateLayout:
    """Offsets of the engine state ``z`` (see the module docstring).

    Attributes
    ----------
    sizes : tuple of int
        Length of each block, in the order of `NAMES`.
    """

    sizes: tuple

    NAMES = ("x", "xi", "dhat", "theta", "v_held", "u_cmd", "k_last", "fifo", "c", "p", "gains", "started", "dead")

    @classmethod
    def of(cls, model) -> "StateLayout":
        """The layout of ``model``'s engine state.

        Parameters
        ----------
        model : LoopModel
        """
        from .runtime import gain_names

        m = model.m
        d = model.actuator.delay_samples
        ng = len(gain_names(model))
        return cls((model.nx, m, m, m, m, model.nu, m, d * model.width, model.nc, model.np, ng, 1, 1))

    @property
    def size(self) -> int:
        """Total length of ``z``."""
        return int(sum(self.sizes))

    def slices(self) -> dict:
        """Block name -> `slice` into ``z``."""
        out, k = {}, 0
        for name, n in zip(self.NAMES, self.sizes):
            out[name] = slice(k, k + n)
            k += n
        return out

    def split(self, z):
        """Block name -> the part of ``z`` (SX, MX or NumPy).

        Parameters
        ----------
        z : casadi.SX or numpy.ndarray
        """
        return {name: z[s] for name, s in self.slices().items()}


def record_sizes(model) -> dict:
    """Rows of each field of the per-sample record.

    Parameters
    ----------
    model : LoopModel
    """
    m = model.m
    return {"x": model.nx, "u": model.nu, "u_star": m, "dhat": m, "theta": m, "event": m, "e1": m, "D": m, "fault": 1, "clipped": m}


def record_slices(model) -> dict:
    """Field name -> `slice` of the per-sample record ``y``.

    Parameters
    ----------
    model : LoopModel
    """
    out, k = {}, 0
    for name, n in record_sizes(model).items():
        out[name] = slice(k, k + n)
        k += n
    return out


def any_of(flags) -> ca.SX:
    """Scalar logical or of the entries of ``flags`` (0 for an empty column).

    Parameters
    ----------
    flags : casadi.SX
    """
    out = ca.SX(0)
    for k in range(flags.numel()):
        out = ca.logic_or(out, flags[k])
    return out


__all__ = ["FAULTS", "RECORD", "CONTROLLER_STATE", "StateLayout", "record_sizes", "record_slices", "any_of"]
