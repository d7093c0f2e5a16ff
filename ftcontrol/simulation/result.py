"""`SimulationResult`: the labelled record of one sampled-data run.

Shaped like python-control's `TimeResponseData` (signals are ``(rows, N)`` arrays,
one column per tick) and convertible to it. A run that diverged keeps its
partial trajectory up to the last healthy tick and says so in `status`/`message`.
"""
from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Optional, Sequence

import numpy as np

from symbolic.files import atomic_write

from . import metrics as _metrics

Status = Literal["ok", "diverged", "non-finite"]


@dataclass(eq=False)
class SimulationResult:
    """Signals, events and status of one run.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Tick times ``t_j = j Delta t``.
    states : ndarray, shape (nx, N)
        Physical state at each tick.
    inputs : ndarray, shape (nu, N)
        Physical input actually applied at each tick (held, delayed, saturated).
    u_star : ndarray, shape (m, N)
        Ideal channel control ``u*`` (Eq. (25)) computed at each tick.
    dhat : ndarray, shape (m, N)
        Observer estimates.
    disturbance : ndarray, shape (m, N)
        True lumped disturbance ``D_j`` at each tick (for the observer metric).
    theta : ndarray, shape (m, N)
        Dynamic-trigger state (zeros for other triggers).
    events : ndarray of bool, shape (m, N)
        Transmissions per channel.
    e1 : ndarray, shape (m, N)
        Tracking errors ``y_j - y_{r,j}``.
    state_labels, input_labels, channel_labels : list of str
    state_units, input_units, output_units : list of str
    disturbance_units : list of str
        Unit of each channel's lumped disturbance ``D_j`` (that of the derivative of
        the channel's last state); ``""`` where the problem declares no unit.
    status : {"ok", "diverged", "non-finite"}
    message : str
    status_time : float or None
        When the fault happened (None when ``status == "ok"``).
    sample_time, settle_band, metrics_from : float
    planned_samples : int or None
        Ticks the run was meant to have (more than ``time.size`` if it stopped early).
    name, controller : str
    problem_hash : str
    seed : int or None
    info : dict
        Extra metadata written by `save` (engine mode, trigger, ...).
    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    u_star: np.ndarray
    dhat: np.ndarray
    disturbance: np.ndarray
    theta: np.ndarray
    events: np.ndarray
    e1: np.ndarray
    state_labels: list
    input_labels: list
    channel_labels: list
    state_units: list = field(default_factory=list)
    input_units: list = field(default_factory=list)
    output_units: list = field(default_factory=list)
    disturbance_units: list = field(default_factory=list)
    status: Status = "ok"
    message: str = "completed"
    status_time: Optional[float] = None
    sample_time: float = 1e-3
    settle_band: float = 0.01
    metrics_from: float = 3.0
    planned_samples: Optional[int] = None
    name: str = "run"
    controller: str = "proposed"
    problem_hash: str = ""
    seed: Optional[int] = None
    info: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ views
    @property
    def success(self) -> bool:
        """True when the run completed without a fault."""
        return self.status == "ok"

    @property
    def event_times(self) -> list:
        """Transmission times of each channel (list of arrays)."""
        return [self.time[np.asarray(row, dtype=bool)] for row in self.events]

    def metrics(self) -> dict:
        """All metrics of `ftcontrol.simulation.metrics.compute_metrics` for this run.

        A run simulated with ``record=k`` or ``record="metrics"`` keeps only every
        ``k``-th sample (or none): its metrics are those computed from every tick
        while it ran (`ftcontrol.simulation.summaries.stream_metrics`), not from the
        thinned arrays.
        """
        if "metrics" in self.info:
            return dict(self.info["metrics"])
        return _metrics.compute_metrics(self.time, self.inputs, self.events, self.e1, self.dhat, self.disturbance,
                                        self.sample_time, self.settle_band, self.metrics_from, self.status)

    # ------------------------------------------------------------------ interop
    def to_timeresponse(self):
        """The run as a `control.TimeResponseData` (outputs = ``e_1`` per channel).

        Returns
        -------
        control.TimeResponseData
            ``t``, ``outputs`` (tracking errors), ``states`` and ``inputs`` (applied),
            with labels; ``success`` and ``message`` carry the status.
        """
        import control

        return control.TimeResponseData(
            self.time, self.e1, states=self.states, inputs=self.inputs,
            output_labels=[f"e1[{c}]" for c in self.channel_labels], state_labels=list(self.state_labels),
            input_labels=list(self.input_labels), title=f"{self.name} ({self.controller})", sysname=self.name,
            success=self.success, message=self.message,
        )

    # ------------------------------------------------------------------ plots
    def plot(self, path: Optional[str] = None, *, show_events: bool = True):
        """Plot states, applied inputs, tracking errors, D-hat vs D and the events.

        One panel per quantity and unit (the problem's declared units; ``[units of
        x_i]`` where it declares none), then the cumulative event count per channel
        (each event marked when there are few) and the inter-event times against time
        (`ftcontrol.simulation.plots.result_figure`).

        Parameters
        ----------
        path : str, optional
            Save the figure there; the suffix picks the format (``.png`` or ``.pdf``).
        show_events : bool
            Add the two event panels.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib

        if path is not None:
            matplotlib.use("Agg", force=False)
        from .plots import result_figure

        fig = result_figure(self, show_events)
        if path is not None:
            _atomic_write(Path(path), lambda fh: fig.savefig(fh, format=Path(path).suffix.lstrip(".") or "png"))
        return fig

    # ------------------------------------------------------------------ files
    def arrays(self) -> dict:
        """The numeric arrays, by name (what `save` writes to the NPZ file)."""
        return {k: np.asarray(getattr(self, k)) for k in ("time", "states", "inputs", "u_star", "dhat", "disturbance", "theta", "events", "e1")}

    def metadata(self) -> dict:
        """JSON-ready metadata: labels, status, versions, problem hash, seed."""
        return {
            "name": self.name,
            "controller": self.controller,
            "status": self.status,
            "message": self.message,
            "status_time": self.status_time,
            "sample_time": self.sample_time,
            "planned_samples": self.planned_samples,
            "state_labels": list(self.state_labels),
            "input_labels": list(self.input_labels),
            "channel_labels": list(self.channel_labels),
            "state_units": list(self.state_units),
            "input_units": list(self.input_units),
            "output_units": list(self.output_units),
            "disturbance_units": list(self.disturbance_units),
            "problem_hash": self.problem_hash,
            "seed": self.seed,
            "versions": package_versions(),
            "info": self.info,
            "metrics": _json_safe(self.metrics()),
        }

    def save(self, path: str) -> tuple[Path, Path]:
        """Write ``<path>.npz`` (arrays, no pickle) and ``<path>.json`` (metadata), atomically.

        Parameters
        ----------
        path : str or path-like
            Base name; a ``.npz``/``.json`` suffix is dropped, any other suffix is
            kept (``run.v1`` writes ``run.v1.npz`` and ``run.v1.json``).

        Each file is written to a temporary file in the same directory and moved into
        place with `os.replace`; the metadata is written last.

        Returns
        -------
        (Path, Path)
            The NPZ and JSON paths.
        """
        base = Path(path)
        if base.suffix in (".npz", ".json"):
            base = base.with_suffix("")
        base.parent.mkdir(parents=True, exist_ok=True)
        npz, meta = base.with_name(base.name + ".npz"), base.with_name(base.name + ".json")
        arrays = self.arrays()
        _atomic_write(npz, lambda fh: np.savez(fh, **arrays))
        digest = hashlib.sha256(npz.read_bytes()).hexdigest()
        text = json.dumps({**self.metadata(), "data_file": npz.name, "data_sha256": digest}, sort_keys=True, indent=2, allow_nan=False)
        _atomic_write(meta, lambda fh: fh.write(text.encode("utf-8")))
        return npz, meta

    @classmethod
    def load_arrays(cls, path: str) -> dict:
        """Read the arrays written by `save` (``allow_pickle=False``).

        Parameters
        ----------
        path : str or path-like
            The ``.npz`` file or its base name.
        """
        p = Path(path)
        p = p if p.suffix == ".npz" else p.with_name((p.stem if p.suffix == ".json" else p.name) + ".npz")
        with np.load(p, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}


def _json_safe(obj):
    """Replace non-finite floats by strings so JSON stays strict (``allow_nan=False``)."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return str(obj)
    return obj


def _atomic_write(target: Path, write) -> None:
    """Write through ``write(fh)`` atomically (see `symbolic.files.atomic_write`)."""
    atomic_write(target, write)


def package_versions() -> dict:
    """Versions of Python and of the numerical packages a result depends on."""
    import importlib.metadata as md

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("ftcontrol", "numpy", "scipy", "sympy", "casadi", "control"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


__all__ = ["Status", "SimulationResult", "package_versions"]
