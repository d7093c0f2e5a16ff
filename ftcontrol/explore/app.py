"""The explorer's Panel page: widgets bound to `state`, `evaluate` and `plots`.

One `ExplorerApp` per browser session. Widgets only copy their values into the
field texts; a `LatestWorker` validates, checks, derives and simulates the newest
texts in the background and pushes the results to the session's document with
``add_next_tick_callback`` (Bokeh's thread-safe route).
"""
from __future__ import annotations

import html
import math
import time
from functools import partial
from typing import Optional

import panel as pn
from panel.io import hold

from symbolic.errors import InputError

from . import evaluate
from .batch_tab import BatchTab, fmt_seconds
from .fields import FIELDS, TRIGGER_KIND, element, format_value, parse_text, slider_value, trigger_kinds
from .plots import ResponsePlots
from .state import GENERAL, build, cli_command, initial_texts, save_problem, x0_fields
from .worker import LatestWorker

_EXPLAIN = {
    "certified": "every condition holds for the loop that runs",
    "conditional": "nothing fails; it holds under the assumptions listed below",
    "failed": "a necessary or sufficient condition fails or is undecided (rows below)",
}
#: LaTeX lines shown on the "Derived law" tab (a two-channel second-order law has 16).
LATEX_LINES = 64

_COLOR = {"certified": "#1b7f3b", "conditional": "#9a6700", "failed": "#b00020"}


def css_name(key: str) -> str:
    """The CSS class suffix of a field key (``controller.k1`` -> ``controller-k1``, ``simulation.x0[2]`` -> ``simulation-x0-2``).

    Parameters
    ----------
    key : str
        A dotted field key.

    Returns
    -------
    str
    """
    return key.replace(".", "-").replace("_", "-").replace("[", "-").replace("]", "")


def _decimals(step: float) -> int:
    return max(0, -int(math.floor(math.log10(step)))) + 1


class ExplorerApp(BatchTab):
    """The page of one browser session.

    Parameters
    ----------
    origin : str
        A built-in problem name or a problem file, loaded first.
    delay : float
        Debounce of the live re-run, in seconds.
    """

    def __init__(self, origin: str = "manipulator", delay: float = 0.03):
        from symbolic.problem.file import builtin_problems

        self.doc = pn.state.curdoc
        self.base = None
        self.origin = None
        self.saved_path: Optional[str] = None
        self.problem = None  # the last valid problem on screen
        self.bounds: dict = {}
        self._syncing = False
        self._from_slider = False
        self._law_key, self._law = None, []
        self.last_batch: Optional[tuple] = None  # (kind, points) of the last Monte Carlo or falsify
        self.worker = LatestWorker(self._compute, self._publish, delay=delay)
        # --- problem chooser
        builtins = list(builtin_problems())
        self.choice = pn.widgets.Select(label="built-in problem", options=builtins, value=origin if origin in builtins else builtins[0],
                                        width=170, css_classes=["ftx-builtin"])
        self.path = pn.widgets.TextInput(label="or a problem file (.toml)", placeholder="examples/example.toml", width=260,
                                         value="" if origin in builtins else origin, css_classes=["ftx-path"])
        self.load_button = pn.widgets.Button(label="Load file", color="primary", width=90, css_classes=["ftx-load"], align="end")
        self.load_error = pn.pane.HTML("", css_classes=["ftx-error", "ftx-error-load"], styles={"color": "#b00020"}, width=420)
        self.choice.param.watch(lambda e: self.load(e.new), "value")
        self.load_button.on_click(lambda e: self.load(self.path.value.strip()))
        # --- fields
        self.sliders, self.texts, self.errors = {}, {}, {}
        groups: dict = {}
        for f in FIELDS:
            parts = self._field_widgets(f)
            if f.has_slider:
                slider = pn.widgets.FloatSlider(label=f.label, start=f.low, end=f.high, step=f.step, value=f.low, width=280,
                                                css_classes=[f"ftx-slider-{css_name(f.key)}"])
                slider.param.watch(partial(self._on_slider, f.key), "value")
                self.sliders[f.key] = slider
                parts.insert(0, slider)
            groups.setdefault(f.group, []).extend(parts)
            if f.key == "simulation.saturation":  # the initial state follows the input limit
                self.x0_box = pn.Column(pn.pane.HTML("<b>initial state x0</b>", margin=(4, 10, 0, 10)), css_classes=["ftx-x0"])
                groups[f.group].append(self.x0_box)
        self.kind = pn.widgets.Select(label="trigger kind", options=list(trigger_kinds()), width=280, css_classes=["ftx-trigger-kind"])
        self.kind.param.watch(lambda e: self._changed(), "value")
        self.errors[TRIGGER_KIND] = pn.pane.HTML("", css_classes=["ftx-error", "ftx-error-trigger-kind"], styles={"color": "#b00020"})
        groups["trigger"][:0] = [self.kind, self.errors[TRIGGER_KIND]]
        self.errors[GENERAL] = pn.pane.HTML("", css_classes=["ftx-error", "ftx-error-problem"], styles={"color": "#b00020"}, width=300)
        titles = {"controller": "Controller (Eqs. 21-25)", "observer": "Observer FTDO (Eqs. 7-9)", "trigger": "Trigger (Eqs. 26-28)",
                  "simulation": "Sample time, saturation, initial state"}
        self.controls = pn.Column(self.errors[GENERAL], *[pn.Card(*groups[g], title=titles[g], width=310) for g in titles],
                                  width=330, height=900, scroll=True)
        # --- results
        self.verdict = pn.pane.HTML("", css_classes=["ftx-verdict"], width=880)
        self.status = pn.pane.HTML("", css_classes=["ftx-status"], width=880)
        self.rows = pn.pane.Markdown("", css_classes=["ftx-rows"], width=880)
        self.plots: Optional[ResponsePlots] = None
        self.plot_pane = pn.GridBox(ncols=2, width=880, css_classes=["ftx-plots"])
        # A fixed pool of LaTeX panes whose text changes: replacing a Column's children while
        # the page renders dropped some of them in Chromium (seen in the browser tests).
        self._latex_panes = [pn.pane.LaTeX("", renderer="katex", margin=(2, 10), visible=False) for _ in range(LATEX_LINES)]
        self._latex_more = pn.pane.HTML("", visible=False)
        self.latex = pn.Column(*self._latex_panes, self._latex_more, css_classes=["ftx-latex"], width=880)
        self._latex_lines: list = []
        self.metrics = pn.pane.HTML("", css_classes=["ftx-metrics"], width=500)
        self._build_monte_carlo()
        self._build_save()
        tabs = pn.Tabs(("Derived law", self.latex), ("Metrics", self.metrics), ("Monte Carlo / Falsify", self.mc_panel),
                       ("Save / CLI", self.save_panel), dynamic=False)
        header = pn.Row(pn.pane.HTML("<h2 style='margin:8px 16px 0 0'>ftcontrol explore</h2>"), self.choice, self.path,
                        self.load_button, self.load_error)
        self.view = pn.Column(header, pn.Row(self.controls, pn.Column(self.verdict, self.status, self.rows, self.plot_pane, tabs)))
        if self.doc is not None:
            self.doc.on_session_destroyed(lambda ctx: self.worker.stop())
        self.load(origin)

    def _field_widgets(self, f) -> list:
        """A field's text input and the error pane right below it (registered by key)."""
        cls = css_name(f.key)
        text = pn.widgets.TextInput(label=f.label if not f.has_slider else "", width=280, css_classes=[f"ftx-text-{cls}"])
        text.param.watch(partial(self._on_text, f.key), "value")
        err = pn.pane.HTML("", css_classes=["ftx-error", f"ftx-error-{cls}"], styles={"color": "#b00020", "font-size": "12px"},
                           width=280, margin=(0, 10))
        self.texts[f.key], self.errors[f.key] = text, err
        return [text, err]

    def _initial_state_widgets(self, problem) -> None:
        """One field per state of the problem's plant (a loaded problem may have other states)."""
        for key in [k for k in self.texts if element(k) is not None]:
            del self.texts[key], self.errors[key]
        parts = [w for f in x0_fields(problem) for w in self._field_widgets(f)]
        self.x0_box.objects = self.x0_box.objects[:1] + parts

    # ------------------------------------------------------------------ loading
    def load(self, origin: str) -> None:
        """Load a built-in problem or a file and put its settings into the fields.

        Parameters
        ----------
        origin : str
            Name or path; a bad one shows the loader's message beside the chooser.
        """
        from symbolic.problem.file import dump_problem, load_problem

        if not origin:
            self.load_error.object = "problem: give a problem file (.toml) or pick a built-in problem"
            return
        try:
            problem = load_problem(origin)
        except InputError as exc:
            self.load_error.object = html.escape(str(exc))
            return
        self.load_error.object = ""
        self.base, self.origin, self.saved_path = problem, origin, None
        self._origin_text = dump_problem(problem)  # what cli_command compares the screen with
        texts = initial_texts(problem)
        self._syncing = True
        try:
            self._initial_state_widgets(problem)
            for key, widget in self.texts.items():
                widget.value = texts[key]
                self._sync_slider(key, texts[key])
            self.kind.value = texts[TRIGGER_KIND]
        finally:
            self._syncing = False
        plant = problem.plant
        units = [plant.state_units[i[0]] if plant.state_units else "" for i in plant.channel_state_index]
        self.plots = ResponsePlots([ch.name for ch in plant.channels], [str(u) for u in plant.inputs], units, list(plant.input_units))
        self.plot_pane.objects = [pn.pane.Bokeh(f) for f in self.plots.figures]
        self._changed()

    # ------------------------------------------------------------------ edits
    def field_texts(self) -> dict:
        """The current text of every field (and the trigger kind).

        Returns
        -------
        dict
            Key -> text, the input of `ftcontrol.explore.state.build`.
        """
        texts = {key: w.value for key, w in self.texts.items()}
        texts[TRIGGER_KIND] = self.kind.value
        return texts

    def _sync_slider(self, key: str, text: str) -> None:
        slider = self.sliders.get(key)
        value = slider_value(parse_text(text)) if slider is not None else None
        if value is not None:
            slider.value = min(max(value, slider.start), slider.end)

    def _on_slider(self, key: str, event) -> None:
        if self._syncing:
            return
        step = self.sliders[key].step
        # The text follows the slider, but must not move the slider back: during a fast
        # drag the browser is already further on, and an echo would undo its newer value.
        self._from_slider = True
        try:
            self.texts[key].value = format_value(round(float(event.new), _decimals(step)))
        finally:
            self._from_slider = False

    def _on_text(self, key: str, event) -> None:
        if self._syncing:
            return
        if not self._from_slider:
            self._syncing = True
            try:
                self._sync_slider(key, event.new)
            finally:
                self._syncing = False
        self._changed()

    def _changed(self) -> None:
        if self._syncing or self.base is None:
            return
        self._set_status("computing", "computing ...")
        self.worker.submit((self.base, self.field_texts(), self.origin))

    def _set_status(self, state: str, note: str, generation: Optional[int] = None, color: str = "", **data) -> None:
        """The status line: its text and, for the tests and the benchmark, ``data-*`` attributes.

        ``data-state`` is ``computing``, ``compiling`` (the plots show the previous settings,
        dimmed), ``provisional`` (the CasADi VM's run of these settings; the compiled one
        follows), ``ready``, ``overtaken``, ``invalid`` or ``error``; ``data-compiles`` is
        the number of compiled run kernels this process has asked for (`COMPILE_COUNTS`).
        """
        from ftcontrol.simulation.cache import COMPILE_COUNTS

        data = dict(data, gen=generation if generation is not None else "", compiles=COMPILE_COUNTS["segment"])
        attrs = " ".join(f"data-{k}='{html.escape(str(v), quote=True)}'" for k, v in data.items())
        style = f" style='color:{color}'" if color else ""
        self.status.object = f"<span class='ftx-state' data-state='{state}' {attrs}{style}>{note}</span>"

    def _stale(self, stale: bool) -> None:
        """Dim the plots while they show settings older than the fields (a compile is running)."""
        self.plot_pane.styles = {"opacity": "0.45" if stale else "1"}
        self.plot_pane.css_classes = ["ftx-plots", "ftx-stale"] if stale else ["ftx-plots"]

    # ------------------------------------------------------------------ compute (worker thread)
    def _compute(self, job) -> dict:
        base, texts, origin = job
        start = time.perf_counter()
        generation = self.worker.running
        built = build(base, texts)
        out = {"errors": built.errors, "problem": built.problem, "origin": origin, "job": job}
        if built.problem is None:
            return out
        key = (id(base), built.problem.controller)  # the law depends on the plant and the controller settings only
        if self._law_key != key:
            self._law, self._law_key = evaluate.law_latex(built.problem), key
        out["latex"] = self._law
        out["run"] = run = evaluate.run_view(built.problem, on_compiling=partial(self._later, partial(self._show_compiling, generation)))
        # The verdict is about the loop that runs: its sampled-data rows read this very run
        # once it is the compiled loop (S2.run says so). A provisional VM run gives no
        # evidence, so S2.run stays "not run" until the compiled run replaces it.
        out["check"] = evaluate.check_view(built.problem, run.result if run.engine == "compiled" else None)
        run.result = None  # only the plotted series are kept
        out["seconds"] = time.perf_counter() - start
        return out

    def _publish(self, generation: int, result) -> None:
        self._later(partial(self._show, generation, result))
        run = result.get("run") if isinstance(result, dict) else None
        if run is not None and run.compiling is not None:
            # The VM's run is on screen; once the C loop is built, the newest settings run on it.
            run.compiling.add_done_callback(partial(self._compiled, generation, result["job"]))

    def _compiled(self, generation: int, job, future) -> None:
        if not future.cancelled() and future.exception() is None and self.worker.generation == generation:
            self.worker.submit(job)

    # ------------------------------------------------------------------ show (document thread)
    def _show_compiling(self, generation: int) -> None:
        if generation == self.worker.generation:
            self._stale(True)
            self._set_status("compiling", "compiling the loop to C for these settings (once; then cached) ... the dimmed plots "
                             "show the previous settings", generation)

    def _show(self, generation: int, result) -> None:
        # One message to the browser for the whole result: each pane's change went as a
        # message of its own, serialized apart (about half the server's time per result).
        with hold(self.doc):
            self._show_result(generation, result)

    def _show_result(self, generation: int, result) -> None:
        latest = generation == self.worker.generation
        if isinstance(result, Exception):
            self._set_status("error", f"internal error: {html.escape(type(result).__name__)}: {html.escape(str(result))}", generation,
                             "#b00020")
            return
        for key, pane in self.errors.items():
            pane.object = html.escape(result["errors"].get(key, ""))
        if result["problem"] is None:
            self._set_status("invalid", "fix the fields marked in red; the plots show the last valid settings", generation, "#b00020")
            return
        self.problem = result["problem"]
        check = result["check"]
        self.bounds = check.bounds
        self._show_check(check, generation)
        if result["latex"] != self._latex_lines:  # the law changes with the controller settings only
            self._latex_lines = result["latex"]
            for k, pane in enumerate(self._latex_panes):
                line = self._latex_lines[k] if k < len(self._latex_lines) else ""
                pane.object, pane.visible = line, bool(line)
            extra = len(self._latex_lines) - LATEX_LINES
            self._latex_more.object = f"... and {extra} more lines: <code>ftcontrol derive PROBLEM --latex</code> prints them all" if extra > 0 else ""
            self._latex_more.visible = extra > 0
        run = result["run"]
        self.plots.update(run.series)
        self._stale(False)
        self.metrics.object = evaluate.metrics_html(run.metrics)
        self.cli.value = cli_command(self.problem, self.saved_path or result["origin"], self.save_path.value.strip() or "explored.toml",
                                     self._origin_text)
        done = f"run {run.status} ({html.escape(run.message)}) in {result['seconds']:.2f} s"
        if not latest:
            state, note = "overtaken", "a newer change is computing ..."
        elif run.compiling is not None:
            state, note = "provisional", f"{done} on the CasADi VM; compiling the loop to C, its run replaces this one ..."
        elif run.compile_error:
            state, note = "ready", f"{done} on the CasADi VM (the C loop could not be built: {html.escape(run.compile_error[:300])})"
        else:
            state, note = "ready", done + (" (compiled)" if run.engine == "compiled" else "")
        self._set_status(state, note, generation, seconds=f"{result['seconds']:.4f}", engine=run.engine,
                         settling=run.settling_time if run.settling_time is not None else "")

    def _show_check(self, check, generation: int) -> None:
        b = check.bounds
        phi = b.get("phi")
        word = check.verdict
        settle = ""
        self.verdict.object = (
            f"<div data-verdict='{word}' data-gen='{generation}' style='font-size:15px'>"
            f"<b style='color:{_COLOR.get(word, '#333')}'>verdict: {word.upper()}</b> ({_EXPLAIN.get(word, '')}) &nbsp;|&nbsp; "
            f"bounds: T_L1 = <span class='ftx-T_L1'>{fmt_seconds(b.get('T_L1'))}</span>, "
            f"T* = <span class='ftx-T_star'>{fmt_seconds(b.get('T_star'))}</span>, "
            f"T(phi={phi}) = <span class='ftx-T_phi'>{fmt_seconds(b.get('T_phi'))}</span>{settle}</div>")
        if check.rows:
            lines = ["| id | status | kind | requirement | margin | message |", "|---|---|---|---|---|---|"]
            for r in check.rows:
                margin = "" if r["margin"] is None else f"{r['margin']:.3g}"
                cells = [r["id"], r["status"], r["kind"], r["requirement"], margin, r["message"]]
                lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
            self.rows.object = "\n".join(lines)
        else:
            self.rows.object = "no failing, undecided or conditional rows"

    def _later(self, fn) -> None:
        if self.doc is not None:
            self.doc.add_next_tick_callback(fn)
        else:
            fn()

    # ------------------------------------------------------------------ save / CLI
    def _build_save(self) -> None:
        self.save_path = pn.widgets.TextInput(label="problem file to write", value="explored.toml", width=320, css_classes=["ftx-save-path"])
        self.overwrite = pn.widgets.Checkbox(label="overwrite an existing file", value=False, css_classes=["ftx-overwrite"], align="end")
        self.save_button = pn.widgets.Button(label="Save as problem file", color="primary", width=170, align="end",
                                             css_classes=["ftx-save"])
        self.save_message = pn.pane.HTML("", css_classes=["ftx-save-message"], width=860)
        self.cli = pn.widgets.TextAreaInput(label="the CLI command for what is on screen", value="", width=860, height=220,
                                            css_classes=["ftx-cli"])
        self.copy_button = pn.widgets.Button(label="Copy the CLI command", width=190, css_classes=["ftx-copy"])
        self.copy_button.js_on_click(args={"area": self.cli}, code="navigator.clipboard.writeText(area.value)")
        self.save_button.on_click(lambda e: self.save())
        self.save_panel = pn.Column(pn.Row(self.save_path, self.overwrite, self.save_button), self.save_message, self.cli,
                                    self.copy_button)

    def save(self) -> Optional[str]:
        """Write the problem on screen to the file named in the save field.

        Returns
        -------
        str or None
            The written path, or None (the reason is shown beside the button).
        """
        from symbolic.problem.file import dump_problem, load_problem

        if self.problem is None:
            self.save_message.object = "<span style='color:#b00020'>fix the fields marked in red first</span>"
            return None
        try:
            path = save_problem(self.problem, self.save_path.value, overwrite=bool(self.overwrite.value))
        except InputError as exc:
            self.save_message.object = f"<span class='ftx-save-error' style='color:#b00020'>{html.escape(str(exc))}</span>"
            return None
        self.saved_path = str(path)
        self.overwrite.value = False
        self.save_message.object = f"<span class='ftx-saved'>saved {html.escape(str(path))}</span>"
        self._origin_text = dump_problem(load_problem(path))  # the file as written, read back once
        self.cli.value = cli_command(self.problem, self.saved_path, str(path), self._origin_text)
        return str(path)


def page(origin: str = "manipulator"):
    """A new session's page (the function `pn.serve` calls per browser tab).

    Parameters
    ----------
    origin : str
        The problem to open first.

    Returns
    -------
    panel.viewable.Viewable
        The root layout.
    """
    pn.extension("katex", notifications=False)
    return ExplorerApp(origin).view


__all__ = ["ExplorerApp", "page", "css_name"]
