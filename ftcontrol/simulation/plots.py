"""Figures of one run (`SimulationResult.plot`) and the rules every figure of the package keeps.

The rules (`figure_problems` checks them, the tests apply it to every figure the
package writes): each axes that shows data has a y label with a unit in brackets
(``[rad]``, ``[-]`` for a pure number), an x label with a unit (on it or on an axes
sharing its x axis), and a linear y range of at least `MIN_SPAN` of the largest
``|y|`` drawn, unless its label says ``zoom`` (`keep_span` widens a range that
would be narrower). Units come from the problem's declared units; an undeclared
unit is written ``[units of x_i]``.
"""
from __future__ import annotations

import re
import numpy as np

#: Smallest ``(y_max - y_min) / max |y|`` of a linear y axis (a narrower range is a zoom).
MIN_SPAN = 0.05
#: Events per channel up to which the events panel also marks each event (a raster).
SPARSE_EVENTS = 60

_UNIT = re.compile(r"\[[^\]]+\]")


def rate_unit(unit: str) -> str:
    """The unit of the time derivative: ``rad`` -> ``rad/s``, ``m/s`` -> ``m/s^2``; ``""`` stays ``""``.

    Parameters
    ----------
    unit : str
    """
    if not unit:
        return ""
    m = re.fullmatch(r"(.*)/s(?:\^(\d+))?", unit)
    if m:
        return f"{m.group(1)}/s^{int(m.group(2) or 1) + 1}"
    return f"{unit}/s"


def keep_span(ax, min_span: float = MIN_SPAN) -> None:
    """Widen a linear y axis whose range is less than ``min_span`` of the data's magnitude.

    The range is extended to take in 0, so a small change is drawn against the size
    of the quantity instead of filling the panel.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    min_span : float
    """
    if ax.get_yscale() != "linear":
        return
    y = _y_data(ax)
    if not y.size:
        return
    lo, hi = ax.get_ylim()
    mag = float(np.max(np.abs(y)))
    if mag > 0 and abs(hi - lo) < min_span * mag:
        ax.set_ylim(min(lo, 0.0), max(hi, 0.0))


def _y_data(ax) -> np.ndarray:
    """Finite y values of the data drawn in data coordinates on ``ax`` (lines, markers, bars)."""
    vals = []
    for line in ax.get_lines():
        if line.get_transform().contains_branch_seperately(ax.transData)[1]:
            vals.append(np.asarray(line.get_ydata(), dtype=float).ravel())
    for coll in ax.collections:
        off = np.asarray(coll.get_offsets(), dtype=float)
        if off.size:
            vals.append(off[:, 1])
    for patch in ax.patches:
        bb = patch.get_bbox()
        vals.append(np.array([bb.y0, bb.y1], dtype=float))
    v = np.concatenate(vals) if vals else np.array([])
    return v[np.isfinite(v)]


def figure_problems(fig, min_span: float = MIN_SPAN) -> list[str]:
    """What makes a figure mislead: missing labels or units, or a zoomed y axis.

    Checked on every axes that shows data: a y label with a unit in brackets
    (``[rad]``, ``[-]`` for a pure number); an x label with a unit on the axes, or on
    another axes sharing its x axis; and, for a linear y axis, a range at least
    ``min_span`` of the largest ``|y|`` drawn, unless the label says ``zoom``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    min_span : float
        Smallest allowed ``(y_max - y_min) / max |y|`` of a linear axis.

    Returns
    -------
    list of str
        One message per problem; empty when the figure is fine.
    """
    out = []
    axes = [a for a in fig.axes if a.get_visible() and (a.get_lines() or a.collections or a.patches)]
    for a in axes:
        name = a.get_title() or fig.get_suptitle() or "axes"
        ylabel = a.get_ylabel()
        if not _UNIT.search(ylabel):
            # A twin axis (same x) with no data of its own is not drawn here; a shared-y
            # panel takes its label from the first panel of the row.
            shared_y = [b for b in a.get_shared_y_axes().get_siblings(a) if b is not a and _UNIT.search(b.get_ylabel())]
            if not shared_y:
                out.append(f"{name}: y label {ylabel!r} has no unit in brackets")
        xlabels = [b.get_xlabel() for b in a.get_shared_x_axes().get_siblings(a)] + [a.get_xlabel()]
        twins = [b.get_xlabel() for b in fig.axes if b is not a and b.bbox.bounds == a.bbox.bounds]
        colorbar = getattr(a, "_colorbar", None) is not None  # a colour scale has only its value axis
        if not colorbar and not any(_UNIT.search(x) for x in xlabels + twins):
            out.append(f"{name}: no x label with a unit")
        if a.get_yscale() == "linear" and "zoom" not in ylabel.lower():
            y = _y_data(a)
            lo, hi = a.get_ylim()
            mag = float(np.max(np.abs(y))) if y.size else 0.0
            if mag > 0 and abs(hi - lo) < min_span * mag:
                out.append(f"{name}: y axis {ylabel!r} spans {abs(hi - lo):.3g}, less than {min_span:.0%} of the data's magnitude {mag:.3g}")
    return out


def _groups(units: list, count: int) -> dict:
    """Row indices by unit, in first-seen order ("" collects the undeclared ones)."""
    out: dict = {}
    for k in range(count):
        out.setdefault(units[k] if k < len(units) else "", []).append(k)
    return out


def _panel_rows(r) -> list:
    """``(kind, quantity, unit, fallback, rows)`` of each signal panel: one per quantity and unit."""
    panels = []
    for kind, quantity, units, count, fallback in (
        ("state", "state", r.state_units, len(r.state_labels), "units of x_i"),
        ("input", "applied input", r.input_units, len(r.input_labels), "units of u_k"),
        ("e1", "tracking error e1", r.output_units, len(r.channel_labels), "units of y_j"),
        ("D", "D (dashed), D-hat", r.disturbance_units, len(r.channel_labels), "units of dx_n/dt"),
    ):
        for unit, rows in _groups(list(units), count).items():
            panels.append((kind, quantity, unit, fallback, rows))
    return panels


def _draw_signal(a, r, kind: str, rows: list) -> None:
    for k in rows:
        if kind == "state":
            a.plot(r.time, r.states[k], lw=1, label=r.state_labels[k])
        elif kind == "input":
            a.step(r.time, r.inputs[k], where="post", lw=1, label=r.input_labels[k])
        elif kind == "e1":
            a.plot(r.time, r.e1[k], lw=1, label=f"e1 {r.channel_labels[k]}")
        else:
            (line,) = a.plot(r.time, r.disturbance[k], "--", lw=1, label=f"D {r.channel_labels[k]}")
            a.plot(r.time, r.dhat[k], lw=1, color=line.get_color(), alpha=0.7, label=f"D-hat {r.channel_labels[k]}")


def _draw_events(count_ax, gap_ax, r) -> None:
    """Cumulative events per channel (each event marked when sparse) and inter-event times."""
    for k, times in enumerate(r.event_times):
        sparse = times.size <= SPARSE_EVENTS
        (line,) = count_ax.step(np.concatenate([[0.0], times]), np.arange(times.size + 1), where="post", lw=1,
                                marker="|" if sparse else None, ms=8, label=r.channel_labels[k])
        if times.size > 1:
            gap_ax.plot(times[1:], np.diff(times) * 1e3, ".", ms=2, color=line.get_color(), label=r.channel_labels[k])
    count_ax.set_ylabel("events, cumulative [-]")
    gap_ax.set_yscale("log")
    gap_ax.set_ylabel("inter-event time [ms]")


def result_figure(r, show_events: bool = True):
    """The figure of `SimulationResult.plot`: one panel per quantity and unit, then the events.

    Parameters
    ----------
    r : SimulationResult
    show_events : bool
        Add the cumulative event count (with each event marked when there are at most
        `SPARSE_EVENTS` per channel) and the inter-event times against time.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    panels = _panel_rows(r)
    rows = len(panels) + (2 if show_events else 0)
    fig, ax = plt.subplots(rows, 1, figsize=(9, 1.9 * rows + 0.6), sharex=True, constrained_layout=True)
    ax = np.atleast_1d(ax)
    for a, (kind, quantity, unit, fallback, idx) in zip(ax, panels):
        _draw_signal(a, r, kind, idx)
        a.set_ylabel(f"{quantity}\n[{unit or fallback}]")
    if show_events:
        _draw_events(ax[-2], ax[-1], r)
    for a in ax:
        keep_span(a)
        a.grid(True, which="both", alpha=0.3)
        if a.get_lines():
            a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
    ax[-1].set_xlabel("time t [s]")
    fig.suptitle(f"{r.name}: {r.controller} ({r.status})")
    return fig


def setting_unit(key: str) -> str:
    """The declared unit of a dotted settings field (``"trigger.mu"`` -> ``"1/s"``), ``"-"`` if none.

    Parameters
    ----------
    key : str
        E.g. ``"trigger.eta"``.
    """
    from symbolic.problem.schema import spec_of
    from symbolic.problem.settings import SECTIONS

    section, _, name = key.partition(".")
    try:
        return spec_of(SECTIONS[section], name).unit or "-"
    except KeyError:
        return "-"


__all__ = ["MIN_SPAN", "SPARSE_EVENTS", "rate_unit", "keep_span", "figure_problems", "result_figure", "setting_unit"]

