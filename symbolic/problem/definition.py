"""A complete control problem: plant, references and every design setting.

`Problem` is what a TOML problem file (``symbolic.problem.file``) or a built-in
model (``symbolic.models``) becomes. It is immutable; `Problem.replace` returns a
modified copy (used by sweeps and by ``ftcontrol tune``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import sympy as sp

from .plant import MultiChannelPlant
from .settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings


@dataclass(frozen=True, eq=False)
class Problem:
    """Plant, references and settings of one fixed-time control problem.

    Attributes
    ----------
    name : str
        Label used in reports and output files.
    plant : MultiChannelPlant
        The plant (a single channel is a one-channel `MultiChannelPlant`).
    references : tuple of sympy.Expr
        Reference ``y_r(t)`` of each channel, expressions in `plant.time`.
    controller, observer, trigger, simulation : settings dataclasses
        See `symbolic.problem.settings`.
    source : str or None
        The file the problem was read from (for messages).
    raw : mapping
        The parsed file content (for hashing and write-back), or ``{}``.
    disturbance_exprs : tuple of sympy.Expr
        The parsed ``simulation.disturbance`` expressions, one per physical
        disturbance input (in ``t``, physical states and parameters), or ``()``.
        Always derived from ``simulation.disturbance`` on construction (a value
        passed in is replaced), so it cannot go stale.
    """

    name: str
    plant: MultiChannelPlant
    references: tuple
    controller: ControllerSettings = field(default_factory=ControllerSettings)
    observer: ObserverSettings = field(default_factory=ObserverSettings)
    trigger: TriggerSettings = field(default_factory=TriggerSettings)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    source: Optional[str] = None
    raw: Mapping[str, Any] = field(default_factory=dict)
    disturbance_exprs: tuple = ()

    def __post_init__(self) -> None:
        from .expressions import as_sympy

        # A reference string may use t and the parameters, as in a problem file's reference.y.
        names = {str(p): p for p in dict(getattr(self.plant, "parameters", {})) if isinstance(p, sp.Symbol)}
        names["t"] = getattr(self.plant, "time", sp.Symbol("t", real=True))
        refs = tuple(as_sympy(r, f"reference.y[{j}]", names) for j, r in enumerate(self.references))
        if len(refs) == 1 and len(self.plant.channels) > 1:
            refs = refs * len(self.plant.channels)
        object.__setattr__(self, "references", refs)
        # The parsed disturbance is derived from simulation.disturbance here, so that a copy
        # made by dataclasses.replace(problem, simulation=...) cannot keep the old signal.
        object.__setattr__(self, "disturbance_exprs", self._disturbance_exprs())

    def _disturbance_exprs(self) -> tuple:
        if getattr(self.simulation, "disturbance", None) is None:
            return ()
        from .file import settings_to_raw
        from .reader import _Reader

        params = {str(s): s for s in self.plant.parameters}
        return _Reader(self.source or "<problem>").disturbances(settings_to_raw(self.simulation), self.plant, params)

    @property
    def channel_orders(self) -> tuple:
        """Order ``n_j`` of each channel."""
        return self.plant.orders

    @property
    def n_channels(self) -> int:
        """Number of channels ``m``."""
        return len(self.plant.channels)

    def replace(self, **changes) -> "Problem":
        """Return a copy with whole sections replaced (``controller=...`` etc.).

        Parameters
        ----------
        **changes
            Field names of `Problem` and their new values, passed to
            :func:`dataclasses.replace` (so ``__post_init__`` runs again).

        Returns
        -------
        Problem
            The modified copy.

        Raises
        ------
        TypeError
            If a name is not a field of `Problem`.
        """
        return dataclasses.replace(self, **changes)


__all__ = ["Problem"]
