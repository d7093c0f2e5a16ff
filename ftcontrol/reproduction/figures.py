"""Figures of the reproduction: each a function of computed results, returning a Figure.

Every figure has labelled axes with units, a legend, and ``constrained_layout`` so
that nothing is clipped. The caller saves it (PNG + PDF) through
`ftcontrol.reproduction.artefacts.Artefacts.figure`.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from ..simulation.plots import figure_problems  # noqa: F401  (the rules every figure keeps; re-exported)

#: One colour per controller, stable across figures.
COLORS = {
    "proposed": "C0", "ft-cont": "C1", "finite-time": "C2", "set-ft": "C3", "smc-do": "C4", "proposed-paper-sign": "C5",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _unit(units: Sequence[str], k: int, default: str = "") -> str:
    return units[k] if units and k < len(units) and units[k] else default


def _legend_below(fig, ax, ncol: int) -> None:
    """One legend for the figure, below the panels, so it never hides a curve."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize="small", frameon=False)


def tracking(results: dict, output_index: Sequence[int], labels: Sequence[str], unit: str, title: str):
    """Outputs of every controller against the reference, one panel per channel.

    The reference is recovered from the first run as ``y - e_1``.

    Parameters
    ----------
    results : dict
        Controller name -> `SimulationResult`.
    output_index : sequence of int
        Row of ``states`` that is each channel's output.
    labels : sequence of str
        Channel names (e.g. ``q1``), used on the y axes.
    unit : str
        Output unit (e.g. ``rad``).
    title : str
        Figure title.
    """
    plt = _plt()
    first = next(iter(results.values()))
    m = len(output_index)
    fig, ax = plt.subplots(m, 1, figsize=(7.5, 2.3 * m), sharex=True, constrained_layout=True)
    ax = np.atleast_1d(ax)
    for j, i in enumerate(output_index):
        for name, r in results.items():
            ax[j].plot(r.time, r.states[i], color=COLORS.get(name), lw=1, label=name)
        ax[j].plot(first.time, first.states[i] - first.e1[j], "k--", lw=1.2, label="reference")
        ax[j].set_ylabel(f"{labels[j]} [{unit}]")
        ax[j].grid(True, alpha=0.3)
    _legend_below(fig, ax[0], ncol=4)
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig


def errors(results: dict, labels: Sequence[str], unit: str, title: str, band: Optional[float] = None):
    """``|e_1|`` of every controller on a log scale, one panel per channel.

    Parameters
    ----------
    results : dict
        Controller name -> `SimulationResult`.
    labels : sequence of str
        Channel names.
    unit : str
        Output unit.
    title : str
        Figure title.
    band : float, optional
        Settling band, drawn as a horizontal line.
    """
    plt = _plt()
    m = len(labels)
    fig, ax = plt.subplots(m, 1, figsize=(7.5, 2.3 * m), sharex=True, constrained_layout=True)
    ax = np.atleast_1d(ax)
    for j in range(m):
        for name, r in results.items():
            ax[j].semilogy(r.time, np.maximum(np.abs(r.e1[j]), 1e-9), color=COLORS.get(name), lw=0.8, label=name)
        if band is not None:
            ax[j].axhline(band, color="k", ls=":", lw=1, label=f"settle band {band:g} {unit}")
        ax[j].set_ylabel(f"|e1| {labels[j]} [{unit}]")
        ax[j].grid(True, which="both", alpha=0.3)
    _legend_below(fig, ax[0], ncol=4)
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig


def inputs(time: np.ndarray, applied: np.ndarray, commanded: np.ndarray, labels: Sequence[str], unit: str, title: str,
           limit: Optional[float] = None, t_max: Optional[float] = None):
    """Applied (held, saturated) against commanded physical inputs, one panel per input.

    Parameters
    ----------
    time : ndarray, shape (N,)
    applied, commanded : ndarray, shape (nu, N)
    labels : sequence of str
        Input names.
    unit : str
        Input unit.
    title : str
    limit : float, optional
        Saturation level, drawn as dotted lines.
    t_max : float, optional
        Show only ``t <= t_max`` (the transient).
    """
    plt = _plt()
    keep = time <= (t_max if t_max is not None else time[-1])
    n = applied.shape[0]
    fig, ax = plt.subplots(n, 1, figsize=(7.5, 2.3 * n), sharex=True, constrained_layout=True)
    ax = np.atleast_1d(ax)
    for k in range(n):
        ax[k].plot(time[keep], commanded[k, keep], color="0.6", lw=0.8, label="commanded (continuous law)")
        ax[k].step(time[keep], applied[k, keep], where="post", color="C0", lw=0.9, label="applied (held, saturated)")
        if limit is not None:
            for s in (-limit, limit):
                ax[k].axhline(s, color="k", ls=":", lw=1)
        # A linear axis that spans the commanded input too: the law asks for far more
        # than the limit at t = 0 (errata C8), and that is the point of the figure.
        ax[k].set_ylabel(f"{labels[k]} [{unit}]")
        ax[k].grid(True, alpha=0.3)
    ax[0].legend(loc="upper right", fontsize="small")
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig


def observer(result, labels: Sequence[str], unit: str, title: str):
    """FTDO estimate ``D-hat`` against the true lumped disturbance ``D``, and the error.

    Parameters
    ----------
    result : SimulationResult
    labels : sequence of str
        Channel names.
    unit : str
        Unit of ``D`` (e.g. ``rad/s^2``).
    title : str
    """
    plt = _plt()
    m = len(labels)
    fig, ax = plt.subplots(m + 1, 1, figsize=(7.5, 2.2 * (m + 1)), sharex=True, constrained_layout=True)
    for j in range(m):
        ax[j].plot(result.time, result.disturbance[j], "k--", lw=1, label=f"true D ({labels[j]})")
        ax[j].plot(result.time, result.dhat[j], color="C0", lw=0.9, label=f"FTDO estimate ({labels[j]})")
        ax[j].set_ylabel(f"D {labels[j]} [{unit}]")
        ax[j].legend(loc="upper right", fontsize="small")
        ax[j].grid(True, alpha=0.3)
        ax[m].plot(result.time, result.disturbance[j] - result.dhat[j], lw=0.8, label=f"e_D = D - D-hat ({labels[j]})")
    ax[m].set_ylabel(f"error [{unit}]")
    ax[m].legend(loc="upper right", fontsize="small")
    ax[m].grid(True, alpha=0.3)
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig


def event_rate(result, bin_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Transmissions per second of each channel in bins of ``bin_width`` seconds.

    With a 1 ms grid and thousands of events a raster of instants is a solid bar; the
    rate shows where the trigger is busy and where it is silent.

    Parameters
    ----------
    result : SimulationResult
    bin_width : float
        Bin width in seconds (rounded to whole ticks).

    Returns
    -------
    (ndarray, ndarray)
        Bin start times ``(K,)`` and rates ``(m, K)`` in events per second.
    """
    k = max(1, int(round(bin_width / result.sample_time)))
    ev = np.asarray(result.events, dtype=float)
    K = ev.shape[1] // k
    counts = ev[:, : K * k].reshape(ev.shape[0], K, k).sum(axis=2)
    return result.time[: K * k : k], counts / (k * result.sample_time)


def triggering(results: dict, labels: Sequence[str], title: str, bin_width: float = 0.05):
    """Transmission rate per channel and the dynamic variable theta(t) for dynamic triggers.

    Parameters
    ----------
    results : dict
        Name -> `SimulationResult` (each with its own theta).
    labels : sequence of str
        Channel names.
    title : str
    bin_width : float
        Width of the rate bins in seconds.
    """
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(7.5, 5.0), sharex=True, constrained_layout=True)
    m = len(labels)
    styles = ("-", "--", ":", "-.")
    for name, r in results.items():
        t, rate = event_rate(r, bin_width)
        for j in range(m):
            ax[0].step(t, rate[j], where="post", color=COLORS.get(name), lw=0.9, ls=styles[j % 4],
                       label=f"{name}, {labels[j]} ({int(r.events[j].sum())} events)")
        if np.any(r.theta != 0):
            for j in range(m):
                ax[1].plot(r.time, r.theta[j], color=COLORS.get(name), lw=0.9, ls=styles[j % 4], label=f"{name}, {labels[j]}")
    ax[0].set_ylabel(f"transmissions [1/s] ({bin_width * 1e3:g} ms bins)")
    ax[0].set_ylim(0.0, 1.25 / min(r.sample_time for r in results.values()))
    ax[0].grid(True, alpha=0.3)
    ax[0].legend(loc="upper right", fontsize="x-small", ncol=max(1, len(results)))
    ax[1].axhline(0, color="k", lw=0.8)
    ax[1].set_ylabel("theta [(input unit)^2]")
    ax[1].legend(loc="upper right", fontsize="small")
    ax[1].grid(True, alpha=0.3)
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(title)
    return fig


def cumulative_events(results: dict, title: str):
    """Cumulative transmissions of every controller: ticks on which any channel sent.

    The count is the union over channels, the same as the ``events`` metric, so a
    periodic controller ends at the number of samples.

    Parameters
    ----------
    results : dict
        Name -> `SimulationResult`.
    title : str
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.6), constrained_layout=True)
    for name, r in results.items():
        ax.plot(r.time, np.cumsum(r.events.any(axis=0)), color=COLORS.get(name), lw=1.2, label=name)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("cumulative events, any channel [-]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    fig.suptitle(title)
    return fig


def inter_event_histogram(results: dict, sample_time: float, title: str, max_ms: float = 20.0):
    """Histogram of inter-event times (all channels) for the event-triggered controllers.

    Parameters
    ----------
    results : dict
        Name -> `SimulationResult`.
    sample_time : float
        Controller sample time (intervals are whole multiples of it).
    title : str
    max_ms : float
        Right edge of the histogram in ms; longer intervals go into the last bin.
    """
    from ..simulation.metrics import inter_event_times

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 3.6), constrained_layout=True)
    edges = np.arange(0.5, max_ms / (sample_time * 1e3) + 1.5) * sample_time * 1e3
    for name, r in results.items():
        iv = inter_event_times(r.events, r.sample_time) * 1e3
        ax.hist(np.minimum(iv, edges[-1] - 1e-9), bins=edges, histtype="step", lw=1.5, color=COLORS.get(name),
                label=f"{name} ({iv.size} intervals, mean {iv.mean():.2f} ms)" if iv.size else name)
    ax.set_xlabel(f"inter-event time [ms] (last bin: >= {edges[-2]:.1f} ms)")
    ax.set_ylabel("count [-]")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    fig.suptitle(title)
    return fig


def sweep(x: Sequence[float], ys: dict, xlabel: str, ylabel: str, title: str, logy: bool = False, right: Optional[tuple] = None):
    """Lines of one or more quantities against a swept parameter.

    Parameters
    ----------
    x : sequence of float
        Swept values.
    ys : dict
        Label -> values (same length as ``x``), on the left axis.
    xlabel, ylabel : str
        Axis labels with units.
    title : str
    logy : bool
        Log scale on the left axis.
    right : tuple, optional
        ``(label, values, axis label)`` drawn on a second y axis.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.0, 3.6), constrained_layout=True)
    for k, (lab, y) in enumerate(ys.items()):
        ax.plot(x, y, "o-", color=f"C{k}", label=lab)
    if logy:
        ax.set_yscale("log")
    elif all(v >= 0 for y in ys.values() for v in y if v is not None):
        ax.set_ylim(bottom=0.0)  # honest scale: a small change must look small
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    handles, names = ax.get_legend_handles_labels()
    if right is not None:
        ax2 = ax.twinx()
        (h,) = ax2.plot(x, right[1], "s--", color="k", label=right[0])
        ax2.set_ylim(0.0, 1.15 * max(right[1]))  # from zero: a 1 % change must not look like a jump
        ax2.set_ylabel(right[2])
        handles.append(h)
        names.append(right[0])
    ax.legend(handles, names, loc="best", fontsize="small")
    fig.suptitle(title)
    return fig


__all__ = ["COLORS", "event_rate", "figure_problems", "tracking", "errors", "inputs", "observer", "triggering", "cumulative_events", "inter_event_histogram", "sweep"]
