"""Performance metrics of a sampled-data run, each defined in its function's docstring.

All metrics use the tick grid ``t_j = j Delta t``, ``j = 0..N-1``, on which the
engine records its signals. They are plain functions of arrays so that they can
be tested against hand computations; `compute_metrics` gathers them into the
dictionary printed by ``ftcontrol simulate`` (``{"metrics": {...}}``).
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np


def event_counts(events: np.ndarray) -> tuple[int, list]:
    """Transmissions and events per channel.

    Parameters
    ----------
    events : ndarray, shape (m, N)
        1 where channel ``i`` transmitted at tick ``j``.

    Returns
    -------
    events : int
        Ticks at which at least one channel transmitted (the union over channels:
        one network message per such tick).
    per_channel : list of int
        Events of each channel.
    """
    ev = np.asarray(events) > 0.5
    return int(ev.any(axis=0).sum()), [int(k) for k in ev.sum(axis=1)]


def update_reduction(events: int, samples: int) -> float:
    """``100 (1 - events / samples)``: the share of ticks without a transmission, in %.

    Parameters
    ----------
    events : int
        Ticks with a transmission.
    samples : int
        Ticks in the run.
    """
    return 100.0 * (1.0 - events / samples) if samples else 0.0


def settling_time(time: np.ndarray, e1: np.ndarray, band: float) -> Optional[float]:
    """First tick time after which ``|e_1| < band`` in every channel for the rest of the run.

    Parameters
    ----------
    time : ndarray, shape (N,)
    e1 : ndarray, shape (m, N)
        Tracking errors.
    band : float
        Band, in output units (``simulation.settle_band``, default 0.01).

    Returns
    -------
    float or None
        ``None`` if the last tick is outside the band (the run never settled).
    """
    inside = np.all(np.abs(np.atleast_2d(e1)) < band, axis=0)
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return float(time[0]) if outside.size == 0 else float(time[outside[-1] + 1])


def rms(e1: np.ndarray, mask: Optional[np.ndarray] = None) -> list:
    """Root mean square of ``e_1`` per channel over the ticks selected by ``mask``.

    Parameters
    ----------
    e1 : ndarray, shape (m, N)
    mask : ndarray of bool, shape (N,), optional
        Ticks to include (all by default); ``t >= metrics_from`` gives ``rms_error_after``.

    Returns
    -------
    list of float or None
        ``None`` entries when no tick is selected.
    """
    e = np.atleast_2d(e1)
    if mask is not None:
        e = e[:, mask]
    if e.shape[1] == 0:
        return [None] * e.shape[0]
    return [float(v) for v in np.sqrt(np.mean(e**2, axis=1))]


def energy(inputs: np.ndarray, sample_time: float) -> float:
    """``E_u = int ||u||^2 dt`` of the applied input, as ``sum_j ||u(t_j)||^2 Delta t``.

    Exact when the applied input is held constant over each sample (``hold = "u"``);
    with ``hold = "v"`` the tick value stands for the whole sample (rectangle rule).

    Parameters
    ----------
    inputs : ndarray, shape (nu, N)
        Applied physical input at each tick.
    sample_time : float
    """
    return float(np.sum(np.asarray(inputs) ** 2) * sample_time)


def inter_event_times(events: np.ndarray, sample_time: float) -> np.ndarray:
    """Intervals between consecutive transmissions (union over channels), in seconds.

    Computed from tick indices, so every interval is an exact multiple of the sample
    time (audit section 5: events live on the sample grid).

    Parameters
    ----------
    events : ndarray, shape (m, N)
    sample_time : float
    """
    ev = np.atleast_2d(np.asarray(events) > 0.5).any(axis=0)
    return np.diff(np.flatnonzero(ev)) * sample_time


def inter_event_histogram(intervals: np.ndarray, sample_time: float, bins: int = 20) -> dict:
    """Histogram of inter-event intervals with bin edges on whole samples.

    Parameters
    ----------
    intervals : ndarray
        Inter-event times in seconds (`inter_event_times`).
    sample_time : float
    bins : int
        At most this many bins (each a whole number of samples wide).

    Returns
    -------
    dict
        ``{"bin_edges": [...], "counts": [...]}`` in seconds; empty lists when fewer
        than two events occurred.
    """
    if intervals.size == 0:
        return {"bin_edges": [], "counts": []}
    k = np.rint(intervals / sample_time).astype(int)
    width = max(1, int(np.ceil((k.max() - k.min() + 1) / bins)))
    edges = np.arange(k.min(), k.max() + width + 1, width) - 0.5
    counts, edges = np.histogram(k, bins=edges)
    return {"bin_edges": [float(e * sample_time) for e in edges], "counts": [int(c) for c in counts]}


def observer_convergence_time(time: np.ndarray, dhat: np.ndarray, D: np.ndarray, band: Optional[float] = None) -> Optional[float]:
    """First time after which ``|Dhat_j - D_j| <= band_j`` in every channel until the end.

    ``band`` defaults to 5 % of ``sup_t |D_j|`` per channel (floored at ``1e-9``).
    With a time-varying ``D`` the FTDO error need not converge at all (math-audit B7,
    §2.2), and then the answer is ``None``.

    Parameters
    ----------
    time : ndarray, shape (N,)
    dhat, D : ndarray, shape (m, N)
        Estimates and true lumped disturbances.
    band : float, optional
        Absolute band for every channel instead of the 5 % default.
    """
    err = np.abs(np.atleast_2d(dhat) - np.atleast_2d(D))
    if err.size == 0:  # a run stopped at its first tick
        return None
    if band is None:
        b = np.maximum(0.05 * np.max(np.abs(np.atleast_2d(D)), axis=1), 1e-9)[:, None]
    else:
        b = float(band)
    return settling_time(time, err / b, 1.0 + 1e-12)


def compute_metrics(time: np.ndarray, inputs: np.ndarray, events: np.ndarray, e1: np.ndarray, dhat: np.ndarray, D: np.ndarray,
                    sample_time: float, settle_band: float, metrics_from: float, status: str, samples: Optional[int] = None) -> dict:
    """All metrics of a run as a JSON-ready dict.

    Keys: ``samples, events, events_per_channel, update_reduction, settling_time,
    rms_error, rms_error_after, peak_input, energy, mean_inter_event,
    min_inter_event, inter_event_histogram, observer_convergence_time, status``
    (see the functions of this module for the definitions).

    Parameters
    ----------
    time : ndarray, shape (N,)
    inputs : ndarray, shape (nu, N)
        Applied input.
    events : ndarray, shape (m, N)
    e1, dhat, D : ndarray, shape (m, N)
    sample_time : float
    settle_band : float
    metrics_from : float
        Start of ``rms_error_after``.
    status : str
        ``"ok"``, ``"diverged"`` or ``"non-finite"``; a faulty run has no settling time.
    samples : int, optional
        Ticks of the run; default the number recorded (shorter than planned if the
        run stopped early).
    """
    time = np.asarray(time)
    n = time.size if samples is None else samples
    total, per_channel = event_counts(events)
    intervals = inter_event_times(events, sample_time)
    u = np.asarray(inputs)
    return {
        "samples": int(n),
        "events": total,
        "events_per_channel": per_channel,
        "update_reduction": update_reduction(total, n),
        # "Stays in the band for the rest of the run" is unknowable for a run that
        # stopped at a fault, so such a run has no settling time (as in monte_carlo).
        "settling_time": settling_time(time, e1, settle_band) if status == "ok" else None,
        "rms_error": rms(e1),
        "rms_error_after": rms(e1, time >= metrics_from - 1e-12),
        "peak_input": float(np.max(np.abs(u))) if u.size else None,  # None: no tick recorded
        "energy": energy(u, sample_time),
        "mean_inter_event": float(intervals.mean()) if intervals.size else None,
        "min_inter_event": float(intervals.min()) if intervals.size else None,
        "inter_event_histogram": inter_event_histogram(intervals, sample_time),
        "observer_convergence_time": observer_convergence_time(time, dhat, D),
        "status": status,
    }


__all__ = [
    "event_counts",
    "update_reduction",
    "settling_time",
    "rms",
    "energy",
    "inter_event_times",
    "inter_event_histogram",
    "observer_convergence_time",
    "compute_metrics",
]
