"""Bokeh figures of the explorer: built once per problem, updated in place per run.

The sampled signals of a run share one data source, ``ftx-series`` (columns ``t``,
``y-0``, ``yr-0``, ``e1-0``, ``theta-0``, ``u-0``, ...), so a run reaches the browser
as one message carrying the time axis once (twelve sources of ``t`` and ``v`` sent
it twelve times); the events of channel ``c`` are ``ftx-ev-c``. A browser test reads
what is drawn from ``Bokeh.documents[0].get_model_by_name(...)``.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from bokeh.models import ColumnDataSource, Span
from bokeh.palettes import Category10_10
from bokeh.plotting import figure

_WIDTH, _HEIGHT = 430, 210


def _fig(title: str, y_label: str, x_range=None):
    extra = {} if x_range is None else {"x_range": x_range}  # later plots share the first one's time axis
    f = figure(title=title, width=_WIDTH, height=_HEIGHT, x_axis_label="time t [s]", y_axis_label=y_label,
               tools="pan,box_zoom,wheel_zoom,reset,save", **extra)
    f.title.text_font_size = "11pt"
    f.toolbar.logo = None
    return f


def _units(units: list, k: int) -> str:
    return f" [{units[k]}]" if k < len(units) and units[k] else ""


def raster_ticks(events, row: int, half: float = 0.3) -> dict:
    """An event raster row as one broken line: a vertical tick per event, NaN between ticks.

    A run has thousands of events (the manipulator: about 5000 in 10 s); one path of
    ticks is drawn by the browser in one stroke, where as many markers were drawn one
    by one (most of the page's drawing time under load, measured in Chromium's trace).

    Parameters
    ----------
    events : array_like
        Event times, in seconds.
    row : int
        The row (channel index); ticks span ``row - half .. row + half``.
    half : float
        Half the tick height.

    Returns
    -------
    dict
        Columns ``t`` and ``v`` (length ``3 * len(events)``).
    """
    ev = np.asarray(events, dtype=float)
    t = np.repeat(ev, 3)
    t[2::3] = np.nan
    v = np.tile([row - half, row + half, np.nan], ev.size)
    return {"t": t, "v": v}


class ResponsePlots:
    """Tracking, errors, input against its limit, theta and the event raster.

    Parameters
    ----------
    channels : list of str
        Channel labels.
    inputs : list of str
        Physical input labels.
    output_units, input_units : list of str
        Units for the axis labels.
    """

    def __init__(self, channels: list, inputs: list, output_units: Optional[list] = None, input_units: Optional[list] = None):
        self.channels, self.inputs = list(channels), list(inputs)
        short = [c.split(":")[-1] for c in self.channels]  # "two-link-manipulator:q1" -> "q1" in legends
        out_u, in_u = list(output_units or []), list(input_units or [])
        colors = Category10_10
        self.tracking = _fig("tracking: output y and reference y_r", "y" + _units(out_u, 0))
        x = self.tracking.x_range
        self.errors = _fig("tracking errors e_1 = y - y_r", "e_1" + _units(out_u, 0), x)
        self.input = _fig("applied input u and its limit", "u" + _units(in_u, 0), x)
        self.theta = _fig("dynamic-trigger state theta", "theta", x)
        self.raster = _fig("events (transmissions) per channel", "channel", x)
        self.series = ColumnDataSource({k: [] for k in self.columns()}, name="ftx-series")
        self.sources: dict = {}
        for c, name in enumerate(self.channels):
            col, src = colors[c % 10], self.series
            self.tracking.line("t", f"y-{c}", source=src, color=col, line_width=2, legend_label=f"y {short[c]}")
            self.tracking.line("t", f"yr-{c}", source=src, color=col, line_dash="dashed", legend_label=f"y_r {short[c]}")
            self.errors.line("t", f"e1-{c}", source=src, color=col, legend_label=short[c])
            self.theta.line("t", f"theta-{c}", source=src, color=col, legend_label=short[c])
            self.sources[f"ev-{c}"] = ev = ColumnDataSource({"t": [], "v": []}, name=f"ftx-ev-{c}")
            self.raster.line("t", "v", source=ev, color=col, line_width=1)  # one tick per event: see `raster_ticks`
        for j, name in enumerate(self.inputs):
            self.input.line("t", f"u-{j}", source=self.series, color=colors[j % 10], legend_label=name)
        self.limits = [Span(dimension="width", line_dash="dotted", line_color="red", line_width=1.5, visible=False) for _ in range(2)]
        self.input.renderers.extend(self.limits)
        self.raster.yaxis.ticker = list(range(len(self.channels)))
        self.raster.yaxis.major_label_overrides = dict(enumerate(short))
        for f in (self.tracking, self.errors, self.input, self.theta):
            legend = f.legend[0]
            legend.label_text_font_size = "8pt"
            legend.click_policy = "hide"
            legend.spacing, legend.padding, legend.margin = 0, 2, 2
            f.add_layout(legend, "right")  # beside the plot, never over the data
        self.figures = [self.tracking, self.errors, self.input, self.theta, self.raster]

    def columns(self) -> list:
        """The columns of ``ftx-series``: ``t``, then per channel ``y-c, yr-c, e1-c, theta-c``, then ``u-j``."""
        per = [f"{name}-{c}" for c in range(len(self.channels)) for name in ("y", "yr", "e1", "theta")]
        return ["t", *per, *(f"u-{j}" for j in range(len(self.inputs)))]

    def update(self, series: dict) -> None:
        """Replace every line's data with a run's `plot_series`.

        Parameters
        ----------
        series : dict
            As `ftcontrol.explore.evaluate.plot_series` returns.
        """
        data = {"t": np.asarray(series["t"], dtype=float)}
        for c in range(len(self.channels)):
            for key, name in (("y", "y"), ("y_ref", "yr"), ("e1", "e1"), ("theta", "theta")):
                data[f"{name}-{c}"] = np.asarray(series[key][c], dtype=float)
        for j in range(len(self.inputs)):
            data[f"u-{j}"] = np.asarray(series["u"][j], dtype=float)
        self.series.data = data
        for c in range(len(self.channels)):
            self.sources[f"ev-{c}"].data = raster_ticks(series["events"][c], c)
        limit = series.get("limit")
        top = max(limit) if limit else None
        for span, value in zip(self.limits, (top, -top if top is not None else None)):
            span.visible = value is not None
            if value is not None:
                span.location = float(value)


class MonteCarloPlot:
    """Settling time of each run against its initial distance, with the bounds."""

    def __init__(self):
        self.figure = figure(title="Monte Carlo: settling time against |x0 - x0_nominal|", width=2 * _WIDTH, height=260,
                             x_axis_label="distance of the initial state from x0", y_axis_label="settling time [s]",
                             tools="pan,box_zoom,reset,save")
        self.figure.toolbar.logo = None
        self.source = ColumnDataSource({"d": [], "s": []}, name="ftx-mc")
        self.figure.scatter("d", "s", source=self.source, size=6, legend_label="runs (settled)")
        self.bounds = {
            "T_star": Span(dimension="width", line_color="green", line_width=2, visible=False),
            "T_L1": Span(dimension="width", line_color="orange", line_dash="dashed", line_width=2, visible=False),
        }
        self.figure.renderers.extend(self.bounds.values())

    def update(self, points: dict, bounds: dict) -> None:
        """Show a `monte_carlo_points` result and the bounds ``T_star``, ``T_L1``.

        Parameters
        ----------
        points : dict
            ``distance`` and ``settling_time`` arrays (NaN: did not settle, not drawn).
        bounds : dict
            ``T_star`` and ``T_L1`` in seconds, or None.
        """
        s = np.asarray(points["settling_time"], dtype=float)
        keep = np.isfinite(s)
        self.source.data = {"d": np.asarray(points["distance"], dtype=float)[keep], "s": s[keep]}
        for key, span in self.bounds.items():
            value = bounds.get(key)
            span.visible = value is not None
            if value is not None:
                span.location = float(value)
        shown = [f"{label} = {bounds[key]:.3g} s" for key, label in (("T_star", "T* (solid green)"), ("T_L1", "T_L1 (dashed orange)"))
                 if bounds.get(key) is not None]
        settled = int(keep.sum())
        self.figure.title.text = (f"settling time of {settled} of {s.size} runs against |x0 - x0_nominal|"
                                  + (f"; bounds {', '.join(shown)}" if shown else ""))


class FalsifyPlot:
    """The worst settling time `falsify` has found after each generation, against the bound."""

    def __init__(self):
        self.figure = figure(title="Falsify: worst settling time found so far", width=2 * _WIDTH, height=240,
                             x_axis_label="simulations spent", y_axis_label="worst settling time [s]", tools="pan,box_zoom,reset,save")
        self.figure.toolbar.logo = None
        self.source = ColumnDataSource({"n": [], "s": []}, name="ftx-falsify")
        self.figure.line("n", "s", source=self.source, line_width=2)
        self.figure.scatter("n", "s", source=self.source, size=6)
        self.bound = Span(dimension="width", line_color="green", line_width=2, visible=False)
        self.figure.renderers.append(self.bound)

    def update(self, points: dict) -> None:
        """Show a `falsify_points` result.

        Parameters
        ----------
        points : dict
            As `ftcontrol.explore.evaluate.falsify_points` returns.
        """
        self.source.data = {"n": np.asarray(points["evaluations"], dtype=float), "s": np.asarray(points["worst"], dtype=float)}
        bound = points["bound"]
        self.bound.visible = bound.get("value") is not None
        if self.bound.visible:
            self.bound.location = float(bound["value"])
        found = "a counterexample" if points["counterexample"] else "no counterexample"
        value = f"{bound['value']:.3g} s" if bound.get("value") is not None else "n/a"
        self.figure.title.text = f"Falsify: worst settling time found so far ({found}; bound {bound.get('name')} = {value}, solid green)"


__all__ = ["ResponsePlots", "MonteCarloPlot", "FalsifyPlot"]
