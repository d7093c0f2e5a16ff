"""Run summaries without trajectories: the per-tick sums a run keeps, and the metrics they give.

A batch's lock-step lanes (`ftcontrol.simulation.lockstep`, `ftcontrol.simulation.simd`)
and a streamed single run (``record=k`` or ``record="metrics"``, `StreamSummary`) keep no
trajectory; they fold each tick into sums over the metrics window. The functions here
turn those sums into the metrics that `ftcontrol.simulation.metrics` defines on whole
records (tested against them): `rms_from_sums`, `from_window_sums` (ISE, IAE, ITAE,
control TV), and for a streamed run `stream_metrics`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import metrics as _metrics
from .metrics import settle_index_after

def rms_from_sums(sum_sq: np.ndarray, ticks: int) -> np.ndarray:
    """`rms` from running sums: ``sqrt(sum_sq / ticks)`` (the lock-step engine keeps only the sums).

    Parameters
    ----------
    sum_sq : ndarray
        Sums of ``e_1^2`` over the selected ticks.
    ticks : int
        Number of selected ticks (at least 1).
    """
    return np.sqrt(np.asarray(sum_sq, dtype=float) / max(int(ticks), 1))


#: Per-run sums over the metrics window that the batch lanes keep (`window_sums`), besides
#: ``sum_sq_after``; `from_window_sums` turns them into `ise`, `iae`, `itae` and `control_tv`.
WINDOW_SUMS = ("sum_abs_after", "sum_tick_abs_after", "first_abs_after", "last_abs_after", "sum_abs_du_after")


def window_sums(e1: np.ndarray, inputs: np.ndarray, first: int) -> dict:
    """The `WINDOW_SUMS` of runs from every tick's signals (ticks ``first ..`` of the window).

    The lock-step lanes keep only these sums (and the SIMD kernel accumulates the
    same ones tick by tick), so a batch needs no trajectory for the window integrals.

    Parameters
    ----------
    e1 : ndarray, shape (N, B, m)
        Tracking errors of ``B`` runs.
    inputs : ndarray, shape (N, B, nu)
        Applied inputs.
    first : int
        First tick of the metrics window.

    Returns
    -------
    dict
        ``sum_abs_after`` and ``sum_tick_abs_after`` (``(B, m)``: sums of ``|e_1|`` and
        ``j |e_1|`` over the window), ``first_abs_after``, ``last_abs_after`` (``|e_1|``
        at its first and last tick), ``sum_abs_du_after`` (``(B, nu)``: sum of
        ``|u_{j+1} - u_j|`` inside the window).
    """
    a = np.abs(e1[first:])
    j = np.arange(first, first + a.shape[0], dtype=float)
    u = inputs[first:]
    return {"sum_abs_after": a.sum(axis=0), "sum_tick_abs_after": np.einsum("n,nbm->bm", j, a),
            "first_abs_after": a[:1].sum(axis=0), "last_abs_after": a[-1:].sum(axis=0),  # zeros for an empty window
            "sum_abs_du_after": np.abs(np.diff(u, axis=0)).sum(axis=0)}


def from_window_sums(sums: dict, first: int, samples: int, sample_time: float) -> dict:
    """`ise`, `iae`, `itae` and `control_tv` of runs from their window sums.

    On the uniform tick grid ``t_j = j Delta t`` the trapezoidal rule of `ise` is
    ``Delta t (sum_j y_j - (y_first + y_last) / 2)``, with ``y = e_1^2``, ``|e_1|`` or
    ``t |e_1| = Delta t j |e_1|``; `control_tv` divides the summed jumps by the
    window's ``(n - 1) Delta t``.

    Parameters
    ----------
    sums : dict
        ``sum_sq_after`` and the `WINDOW_SUMS` (arrays over runs).
    first : int
        First tick of the window.
    samples : int
        Ticks ``N`` of the runs (the window is ``first .. N - 1``).
    sample_time : float

    Returns
    -------
    dict
        ``ise``, ``iae``, ``itae`` (``(B, m)``) and ``control_tv`` (``(B, nu)``); NaN
        when the window holds fewer than two ticks (where `ise` gives None).
    """
    dt, last, n = float(sample_time), samples - 1, samples - first
    f, z = np.asarray(sums["first_abs_after"], dtype=float), np.asarray(sums["last_abs_after"], dtype=float)
    out = {"ise": dt * (sums["sum_sq_after"] - (f * f + z * z) / 2.0),
           "iae": dt * (sums["sum_abs_after"] - (f + z) / 2.0),
           "itae": dt * dt * (sums["sum_tick_abs_after"] - (first * f + last * z) / 2.0),
           "control_tv": np.asarray(sums["sum_abs_du_after"], dtype=float) / (max(n - 1, 1) * dt)}
    return {k: np.full(np.shape(v), np.nan) if n < 2 else v for k, v in out.items()}


@dataclass
class StreamSummary:
    """Per-run summary reduced tick by tick, as `ftcontrol.simulation.lockstep.summarise` defines it.

    Parameters
    ----------
    slices : dict
        Record field -> rows (`layout.record_slices`).
    band : float
        Settling band.
    first_after : int
        First tick of the RMS window (``t >= metrics_from``).

    Attributes
    ----------
    samples : int
        Ticks folded in so far.
    fault_index, fault_code : int
        First faulty tick (-1: none) and its code.
    first_row : ndarray
        The record row of tick 0 (the initial state, from which a fault is diagnosed).
    last_outside : int
        Last tick outside the settling band (-1: none).
    events : int
        Ticks with a transmission before the first fault; ``events_per_channel`` per channel.
    sum_sq_after : ndarray
        Sum of ``e1**2`` per channel over the RMS window.
    window : dict
        The other window sums of `window_sums`, for ISE,
        IAE, ITAE and the control TV.
    overshoot : ndarray
        Running `ftcontrol.simulation.metrics.overshoot_lanes` per channel.
    """

    slices: dict
    band: float
    first_after: int
    samples: int = field(default=0, init=False)
    fault_index: int = field(default=-1, init=False)
    fault_code: int = field(default=0, init=False)
    first_row: Optional[np.ndarray] = field(default=None, init=False)
    last_outside: int = field(default=-1, init=False)
    events: int = field(default=0, init=False)
    events_per_channel: Optional[np.ndarray] = field(default=None, init=False)
    sum_sq_after: Optional[np.ndarray] = field(default=None, init=False)
    window: dict = field(default_factory=dict, init=False)
    overshoot: Optional[np.ndarray] = field(default=None, init=False)
    _sign: Optional[np.ndarray] = field(default=None, init=False, repr=False)
    _crossed: Optional[np.ndarray] = field(default=None, init=False, repr=False)
    _last_u: Optional[np.ndarray] = field(default=None, init=False, repr=False)

    def update(self, Y: np.ndarray, j0: int) -> None:
        """Fold the rows ``Y`` (ticks ``j0 ..``) into the summary.

        Parameters
        ----------
        Y : ndarray, shape (count, ny)
        j0 : int
        """
        n = Y.shape[0]
        e1, ev = Y[:, self.slices["e1"]], Y[:, self.slices["event"]] > 0.5
        if self.events_per_channel is None:
            self.events_per_channel = np.zeros(ev.shape[1], dtype=np.int64)
            self.sum_sq_after = np.zeros(e1.shape[1])
        if j0 == 0 and n:
            self.first_row = Y[0].copy()
        live = n
        if self.fault_index < 0:
            bad = np.flatnonzero(Y[:, self.slices["fault"]][:, 0] != 0)
            if bad.size:
                live = int(bad[0])
                self.fault_index, self.fault_code = j0 + live, int(Y[live, self.slices["fault"]][0])
        else:
            live = 0
        self.events += int(np.count_nonzero(ev[:live].any(axis=1)))
        self.events_per_channel += np.count_nonzero(ev[:live], axis=0)
        outside = np.flatnonzero(~(np.abs(e1) < self.band).all(axis=1))  # NaN is outside, as in ftcontrol.simulation.metrics
        if outside.size:
            self.last_outside = j0 + int(outside[-1])
        start = max(0, self.first_after - j0)
        if start < n:
            w = e1[start:]
            self.sum_sq_after += np.einsum("nm,nm->m", w, w)
        if n:
            self._fold_window(e1, Y[:, self.slices["u"]], j0, start)
        self.samples = j0 + n

    def _fold_window(self, e1: np.ndarray, u: np.ndarray, j0: int, start: int) -> None:
        """The window sums and the overshoot of `ftcontrol.simulation.metrics`, segment by segment.

        ``window_sums`` of the rows from ``start`` on (ticks ``j0 + start ..``) add up across
        segments except at the seams: the first ``|e1|`` is the window's first tick, the last
        one the latest tick, and the input jump into a segment needs the previous segment's
        last input (``_last_u``).
        """
        if self._sign is None:
            self._sign, self._crossed, self.overshoot = np.sign(e1[0]), np.zeros(e1.shape[1], bool), np.zeros(e1.shape[1])
        # overshoot_lanes, continued: a tick counts once the channel has crossed, here or before
        cross = (self._sign * e1 <= 0) & (self._sign != 0)
        after = self._crossed | (np.cumsum(cross, axis=0) > 0)
        self.overshoot = np.fmax(self.overshoot, np.fmax.reduce(np.where(after, -self._sign * e1, 0.0), axis=0, initial=0.0))
        self._crossed = self._crossed | cross.any(axis=0)
        if start < e1.shape[0]:
            seg = window_sums(e1[:, None, :], u[:, None, :], start)
            if self._last_u is not None and j0 > self.first_after:  # the jump into this segment is inside the window
                seg["sum_abs_du_after"] = seg["sum_abs_du_after"] + np.abs(u[0] - self._last_u)[None, :]
            seg["sum_tick_abs_after"] = seg["sum_tick_abs_after"] + j0 * seg["sum_abs_after"]  # ticks are j0-relative there
            if not self.window:
                self.window = {k: v[0] for k, v in seg.items()}
            else:
                for k in ("sum_abs_after", "sum_tick_abs_after", "sum_abs_du_after"):
                    self.window[k] = self.window[k] + seg[k][0]
                self.window["last_abs_after"] = seg["last_abs_after"][0]
        self._last_u = u[-1].copy()

    def settle_index(self) -> int:
        """`ftcontrol.simulation.metrics.settle_index_after` of the last tick outside the band (-1: never settled)."""
        return int(settle_index_after(self.last_outside, self.samples))


def stream_metrics(summary: StreamSummary, sample_time: float, status: str, every: int) -> dict:
    """The metrics a thinned run knows exactly, from every tick (`StreamSummary`).

    Parameters
    ----------
    summary : StreamSummary
    sample_time : float
    status : str
    every : int
        As `record_every`.

    Returns
    -------
    dict
        ``samples, events, events_per_channel, update_reduction, settling_time,
        rms_error_after, ise, iae, itae, overshoot, control_tv, status, record_every``,
        defined as in `ftcontrol.simulation.metrics.compute_metrics` (events up to the
        first fault). ISE, IAE, ITAE, overshoot and control TV are None for a faulty run
        (as in a batch table: its window ends at the fault).
    """
    live = summary.samples if summary.fault_index < 0 else summary.fault_index
    settle = summary.settle_index()
    ticks_after = max(summary.samples - summary.first_after, 0)
    return {
        "samples": int(live),
        "events": int(summary.events),
        "events_per_channel": [int(k) for k in summary.events_per_channel],
        "update_reduction": _metrics.update_reduction(summary.events, live),
        "settling_time": float(settle * sample_time) if status == "ok" and settle >= 0 else None,
        "rms_error_after": [float(v) for v in rms_from_sums(summary.sum_sq_after, ticks_after)],
        **_window_metrics(summary, sample_time, status),
        "status": status,
        "record_every": int(every),
    }


def _window_metrics(summary: StreamSummary, sample_time: float, status: str) -> dict:
    """``ise, iae, itae, overshoot, control_tv`` of a streamed run (None entries when faulty or too short)."""
    m = summary.sum_sq_after.size if summary.sum_sq_after is not None else 0
    if status != "ok" or not summary.window:
        nu = summary.slices["u"].stop - summary.slices["u"].start
        return {"ise": [None] * m, "iae": [None] * m, "itae": [None] * m, "overshoot": [None] * m, "control_tv": [None] * nu}
    out = from_window_sums({"sum_sq_after": summary.sum_sq_after, **summary.window}, summary.first_after, summary.samples,
                           sample_time)
    out["overshoot"] = summary.overshoot
    return {k: [None if not np.isfinite(x) else float(x) for x in np.atleast_1d(v)] for k, v in out.items()}


__all__ = ["rms_from_sums", "WINDOW_SUMS", "window_sums", "from_window_sums", "StreamSummary", "stream_metrics"]
