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


def update_reduction(events, samples):
    """``100 (1 - events / samples)``: the share of ticks without a transmission, in %.

    Parameters
    ----------
    events : int or ndarray
        Ticks with a transmission.
    samples : int or ndarray
        Ticks in the run (0 gives 0).

    Returns
    -------
    float or ndarray
        A float for scalar arguments, else an array (one entry per run).
    """
    ev, n = np.asarray(events, dtype=float), np.asarray(samples, dtype=float)
    out = np.where(n > 0, 100.0 * (1.0 - ev / np.maximum(n, 1.0)), 0.0)
    return float(out) if out.ndim == 0 else out


#: Share of the horizon a run must spend inside the band at its end to count as settled
#: (`settle_hold`). An entry later than that cannot be told from a pass through the
#: band: on the 10 s manipulator (R = 20, seed 0, run 38) ``|e_1|`` entered the band at
#: 9.998 s and left it again at 10.1 s (0.39 rad at 10.4 s), while the runs that entered
#: before 9.5 s stayed in it over a 20 s horizon.
SETTLE_HOLD_SHARE = 0.05


def settle_hold(samples: int) -> int:
    """Ticks a run must stay inside the band before its last tick: ``ceil(5 % N)``, at least 1.

    Parameters
    ----------
    samples : int
        Ticks ``N`` of the run.
    """
    return max(1, int(np.ceil(SETTLE_HOLD_SHARE * int(samples) - 1e-9)))


def settling_time(time: np.ndarray, e1: np.ndarray, band: float) -> Optional[float]:
    """First tick time after which ``|e_1| < band`` in every channel for the rest of the run.

    A run counts as settled only if it then stays in the band for at least
    `settle_hold` ticks (5 % of the horizon) before the horizon ends (`settle_index`).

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
        ``None`` if the run never settled: outside the band at a tick of the last
        `settle_hold` ticks.
    """
    outside = ~np.all(np.abs(np.atleast_2d(e1)) < band, axis=0)
    if outside.size == 0:
        return None
    k = int(settle_index(outside))
    return None if k < 0 else float(time[k])


def settle_index(outside: np.ndarray) -> np.ndarray:
    """Tick index of `settling_time` from the "outside the band" flags (the one definition).

    The lock-step engine of Monte Carlo runs records only these flags, so both it and
    `settling_time` use this function.

    Parameters
    ----------
    outside : ndarray of bool, shape (N,) or (N, B)
        True where some channel has ``|e_1| >= band`` (column ``b`` for run ``b``).

    Returns
    -------
    int or ndarray of int
        `settle_index_after` of the last tick outside the band.
    """
    out = np.asarray(outside, dtype=bool)
    N = out.shape[0]
    last_out = np.where(out.any(axis=0), N - 1 - out[::-1].argmax(axis=0), -1)
    return settle_index_after(last_out, N)


def settle_index_after(last_outside, samples: int) -> np.ndarray:
    """The settling tick from the last tick outside the band (what the batch kernels keep).

    Parameters
    ----------
    last_outside : int or ndarray of int
        Last tick with some ``|e_1| >= band``; -1 if never outside.
    samples : int
        Ticks ``N`` of the run.

    Returns
    -------
    int or ndarray of int
        ``last_outside + 1`` (0 if never outside) when at least `settle_hold` ticks
        follow it inside the band; else -1 (never settled).
    """
    k = np.asarray(last_outside) + 1
    return np.where(int(samples) - k >= settle_hold(samples), k, -1)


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


def _window(time: np.ndarray, signal: np.ndarray, mask: Optional[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    t, e = np.asarray(time, dtype=float), np.atleast_2d(np.asarray(signal, dtype=float))
    if mask is not None:
        t, e = t[mask], e[:, mask]
    return t, e


def _integral(t: np.ndarray, y: np.ndarray) -> list:
    """Trapezoidal integral of each row of ``y`` over the tick times ``t`` (None without two ticks)."""
    if t.size < 2:
        return [None] * y.shape[0]
    return [float(v) for v in np.sum((y[:, 1:] + y[:, :-1]) * np.diff(t) / 2.0, axis=1)]


def ise(time: np.ndarray, e1: np.ndarray, mask: Optional[np.ndarray] = None) -> list:
    """Integral of squared error ``ISE_j = int e_1j(t)^2 dt`` per channel over the ticks in ``mask``.

    The tracking error is a continuous signal sampled at the ticks, so the integral is
    the trapezoidal rule over the selected ticks (error ``O(Delta t^2)``). Units: output
    unit squared times seconds.

    Parameters
    ----------
    time : ndarray, shape (N,)
    e1 : ndarray, shape (m, N)
    mask : ndarray of bool, shape (N,), optional
        Ticks to include (a contiguous window; all by default). `compute_metrics`
        uses ``t >= metrics_from``.

    Returns
    -------
    list of float or None
        ``None`` entries when fewer than two ticks are selected.
    """
    t, e = _window(time, e1, mask)
    return _integral(t, e ** 2)


def iae(time: np.ndarray, e1: np.ndarray, mask: Optional[np.ndarray] = None) -> list:
    """Integral of absolute error ``IAE_j = int |e_1j(t)| dt`` per channel (trapezoidal, as `ise`).

    Parameters
    ----------
    time, e1, mask
        As for `ise`.
    """
    t, e = _window(time, e1, mask)
    return _integral(t, np.abs(e))


def itae(time: np.ndarray, e1: np.ndarray, mask: Optional[np.ndarray] = None) -> list:
    """Integral of time-weighted absolute error ``ITAE_j = int t |e_1j(t)| dt`` (trapezoidal, as `ise`).

    ``t`` is the time since the start of the run (not of the window), the usual
    definition, so late errors weigh more.

    Parameters
    ----------
    time, e1, mask
        As for `ise`.
    """
    t, e = _window(time, e1, mask)
    return _integral(t, t[None, :] * np.abs(e))


def overshoot(e1: np.ndarray) -> list:
    """Overshoot per channel: how far the output goes past the reference after first crossing it.

    With ``s = sgn(e_1j(0))`` (the side the output starts on) and ``t_c`` the first tick
    with ``s e_1j <= 0`` (the output reaches the reference), the overshoot is
    ``max_{t >= t_c} max(0, -s e_1j(t))``, in output units: the largest excursion to the
    other side of the reference. It is 0 for a channel that never crosses or starts on
    the reference (``e_1j(0) = 0``). Measured against the reference itself, not as a
    percentage of a step, because the references here are time-varying.

    Parameters
    ----------
    e1 : ndarray, shape (m, N)
        Tracking errors over the whole run.

    Returns
    -------
    list of float
    """
    e = np.atleast_2d(np.asarray(e1, dtype=float))
    return [float(v) for v in overshoot_lanes(e.T)]


def overshoot_lanes(e1: np.ndarray) -> np.ndarray:
    """`overshoot` of many channels and runs at once; the tick is the first axis.

    Parameters
    ----------
    e1 : ndarray, shape (N, ...)
        Tracking errors, e.g. ``(N, B, m)`` for ``B`` runs of ``m`` channels.

    Returns
    -------
    ndarray, shape (...)
        NaN samples are skipped (as the batch kernels' running maximum does).
    """
    e = np.asarray(e1, dtype=float)
    if e.shape[0] == 0:
        return np.zeros(e.shape[1:])
    s = np.sign(e[0])
    crossed = (s * e <= 0) & (s != 0)
    first = np.where(crossed.any(axis=0), crossed.argmax(axis=0), e.shape[0])
    after = np.arange(e.shape[0]).reshape((-1,) + (1,) * (e.ndim - 1)) >= first
    return np.fmax.reduce(np.where(after, -s * e, 0.0), axis=0, initial=0.0)


def control_tv(inputs: np.ndarray, sample_time: float, mask: Optional[np.ndarray] = None) -> list:
    """Chattering index: total variation of each applied input per second.

    ``TV_k = sum_j |u_k(t_{j+1}) - u_k(t_j)| / ((n - 1) Delta t)`` over the ``n`` selected
    ticks, in input units per second. A held (event-triggered) input changes only at
    events, so the index counts the size of the jumps, not their number.

    Parameters
    ----------
    inputs : ndarray, shape (nu, N)
        Applied physical input at each tick.
    sample_time : float
    mask : ndarray of bool, shape (N,), optional
        Ticks to include (a contiguous window; all by default).

    Returns
    -------
    list of float or None
        ``None`` entries when fewer than two ticks are selected.
    """
    u = np.atleast_2d(np.asarray(inputs, dtype=float))
    if mask is not None:
        u = u[:, mask]
    if u.shape[1] < 2:
        return [None] * u.shape[0]
    return [float(v) for v in np.sum(np.abs(np.diff(u, axis=1)), axis=1) / ((u.shape[1] - 1) * sample_time)]


def energy(inputs: np.ndarray, sample_time: float) -> float:
    """``E_u = int ||u||^2 dt`` of the applied input, as ``sum_j ||u(t_j)||^2 Delta t``.

    Exact when the applied input is held constant over each sample (``hold = "physical"``);
    with ``hold = "channel"`` the tick value stands for the whole sample (rectangle rule).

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
    time (events live on the sample grid, errata R6).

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
    With a time-varying ``D`` the FTDO error need not converge at all (errata B7,
    R2), and then the answer is ``None``.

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
    rms_error, rms_error_after, ise, iae, itae, overshoot, control_tv, peak_input,
    energy, mean_inter_event, min_inter_event, inter_event_histogram,
    observer_convergence_time, status`` (see the functions of this module for the
    definitions). ``ise``, ``iae``, ``itae`` and ``control_tv`` are taken over the
    metrics window ``t >= metrics_from`` (as ``rms_error_after``), ``overshoot`` over
    the whole run.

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
    window = time >= metrics_from - 1e-12
    return {
        "samples": int(n),
        "events": total,
        "events_per_channel": per_channel,
        "update_reduction": update_reduction(total, n),
        # "Stays in the band for the rest of the run" is unknowable for a run that
        # stopped at a fault, so such a run has no settling time (as in monte_carlo).
        "settling_time": settling_time(time, e1, settle_band) if status == "ok" else None,
        "rms_error": rms(e1),
        "rms_error_after": rms(e1, window),
        "ise": ise(time, e1, window),
        "iae": iae(time, e1, window),
        "itae": itae(time, e1, window),
        "overshoot": overshoot(e1),
        "control_tv": control_tv(u, sample_time, window) if u.size else [],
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
    "settle_index",
    "settle_index_after",
    "settle_hold",
    "SETTLE_HOLD_SHARE",
    "rms",
    "ise",
    "iae",
    "itae",
    "overshoot",
    "overshoot_lanes",
    "control_tv",
    "energy",
    "inter_event_times",
    "inter_event_histogram",
    "observer_convergence_time",
    "compute_metrics",
]
