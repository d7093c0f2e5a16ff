"""The Monte Carlo / Falsify tab of the explorer: a small batch on the problem on screen.

`BatchTab` is a mixin of `ftcontrol.explore.app.ExplorerApp`: it reads the app's
``problem``, ``bounds`` and ``_later`` (the route to the browser's document) and runs
the batch in a thread with a progress bar, plotting settling time against the bound.
"""
from __future__ import annotations

import html
import threading
import time
from functools import partial
from typing import Optional

import panel as pn

from . import evaluate
from .plots import FalsifyPlot, MonteCarloPlot


def fmt_seconds(value: Optional[float]) -> str:
    """``"1.23 s"``, or ``"n/a"`` for a bound that does not exist.

    Parameters
    ----------
    value : float or None
        Seconds.
    """
    return "n/a" if value is None else f"{value:.3g} s"


class BatchTab:
    """The Monte Carlo and Falsify buttons, their budget fields, progress and plots."""

    # ------------------------------------------------------------------ Monte Carlo / falsify
    def _build_monte_carlo(self) -> None:
        self.mc_runs = pn.widgets.IntInput(label="runs", value=32, start=8, end=512, step=8, width=100, css_classes=["ftx-mc-runs"])
        self.mc_radius = pn.widgets.FloatInput(label="radius around x0", value=0.5, start=0.0, step=0.1, width=140,
                                               css_classes=["ftx-mc-radius"])
        self.mc_button = pn.widgets.Button(label="Monte Carlo", color="primary", width=120, align="end", css_classes=["ftx-mc-run"])
        self.falsify_button = pn.widgets.Button(label="Falsify", color="warning", width=100, align="end", css_classes=["ftx-falsify"])
        self.mc_progress = pn.indicators.Progress(value=0, max=100, width=260, align="center", css_classes=["ftx-mc-progress"])
        self.mc_message = pn.pane.HTML("", css_classes=["ftx-mc-message"], width=860)
        self.mc_plot, self.falsify_plot = MonteCarloPlot(), FalsifyPlot()
        self.mc_button.on_click(lambda e: self.start_batch("montecarlo"))
        self.falsify_button.on_click(lambda e: self.start_batch("falsify"))
        note = pn.pane.Markdown("**Monte Carlo**: initial states uniform in the ball of this radius around `simulation.x0`; each "
                                "run's settling time (band `simulation.settle_band`) against the bounds of `check`. **Falsify**: "
                                "`ftcontrol falsify`, a search (differential evolution) for the slowest initial state in the same "
                                "ball, with exactly this many simulations.", width=860)
        self.mc_panel = pn.Column(note, pn.Row(self.mc_runs, self.mc_radius, self.mc_button, self.falsify_button, self.mc_progress),
                                  self.mc_message, pn.pane.Bokeh(self.mc_plot.figure), pn.pane.Bokeh(self.falsify_plot.figure))

    def start_monte_carlo(self) -> None:
        """Run a small Monte Carlo of the problem on screen in a thread, with progress."""
        self.start_batch("montecarlo")

    def start_batch(self, kind: str) -> None:
        """Run a small Monte Carlo or falsify search of the problem on screen in a thread, with progress.

        Parameters
        ----------
        kind : {"montecarlo", "falsify"}
            Which batch; the runs and radius fields set its budget.
        """
        problem, bounds = self.problem, dict(self.bounds)
        if problem is None:
            self.mc_message.object = "fix the fields marked in red first"
            return
        self.mc_button.disabled = self.falsify_button.disabled = True
        self.mc_progress.value = 0
        self.mc_message.object = f"<span data-state='running'>{kind} running ...</span>"
        runs, radius = int(self.mc_runs.value or 32), float(self.mc_radius.value or 0.0)

        def progress(done: int, total: int) -> None:
            self._later(lambda: setattr(self.mc_progress, "value", int(100 * done / total)))

        def work() -> None:
            start = time.perf_counter()
            try:
                if kind == "falsify":
                    points = evaluate.falsify_points(problem, runs=runs, radius=radius, progress=progress)
                else:
                    points = evaluate.monte_carlo_points(problem, runs=runs, radius=radius, progress=progress)
            except Exception as exc:  # InputError or a failed run: shown, the app keeps running
                message = html.escape(str(exc))
                self._later(lambda: self._mc_done(f"<span data-state='error' style='color:#b00020'>{message}</span>"))
                return
            elapsed = time.perf_counter() - start
            self._later(partial(self._show_batch, kind, points, bounds, elapsed))

        threading.Thread(target=work, name=f"ftcontrol-explore-{kind}", daemon=True).start()

    def _show_batch(self, kind: str, points: dict, bounds: dict, elapsed: float) -> None:
        self.last_batch = (kind, points)
        if kind == "falsify":
            self.falsify_plot.update(points)
            st = points["settling_time"]
            worst = f"{st:.3g} s" if st is not None else f"never settled ({points['status']})"
            verdict = "a counterexample to the bound" if points["counterexample"] else "within the bound"
            x0 = ", ".join(f"{v:.4g}" for v in points["x0"])
            self._mc_done(f"<span data-state='done' data-kind='falsify'>falsify: {points['evaluations'][-1]} simulations in "
                          f"{elapsed:.1f} s; worst settling time {worst} from x0 = [{x0}], {verdict} "
                          f"({points['bound']['name']} = {fmt_seconds(points['bound']['value'])})</span>")
            return
        self.mc_plot.update(points, bounds)
        s = points["settling_time"]
        settled = s[~(s != s)]
        worst = f"{settled.max():.3g} s" if settled.size else "none settled"
        self._mc_done(f"<span data-state='done' data-kind='montecarlo' data-runs='{points['runs']}'>{points['runs']} runs in "
                      f"{elapsed:.1f} s; {settled.size} settled, worst settling time {worst}, T* = {fmt_seconds(bounds.get('T_star'))}</span>")

    def _mc_done(self, message: str) -> None:
        self.mc_message.object = message
        self.mc_progress.value = 100
        self.mc_button.disabled = self.falsify_button.disabled = False


__all__ = ["BatchTab", "fmt_seconds"]
