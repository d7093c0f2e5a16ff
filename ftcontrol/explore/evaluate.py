"""What the explorer computes for a problem: verdict, bounds, law, run, plots, metrics.

Plain functions of a `Problem` returning plain data (dicts of NumPy arrays and
strings), so the Panel app only draws them and the tests check them directly.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from symbolic.problem import Problem

#: At most this many points per line are sent to the browser (the run has ~10^4).
PLOT_POINTS = 2000

#: One computation at a time across browser sessions (the engine caches are per process).
LOCK = threading.Lock()


def verdict(report) -> str:
    """The verdict word of a `GainReport`; the one place the explorer reads it.

    Parameters
    ----------
    report : verification.report.GainReport
        As `ftcontrol.check` returns.

    Returns
    -------
    str
        ``"certified"``, ``"conditional"`` or ``"failed"`` (`GainReport.verdict`).
    """
    return str(report.verdict)


@dataclass
class CheckView:
    """The ``check`` part of the screen.

    Attributes
    ----------
    verdict : str
        See `verdict`.
    rows : list of dict
        Findings that do not pass (blocking ones first): ``id, status, kind,
        requirement, margin, message``.
    bounds : dict
        ``T_L1``, ``T_star``, ``T_phi`` (seconds or None) and ``phi``.
    """

    verdict: str
    rows: list
    bounds: dict


def check_view(problem: Problem, result=None) -> CheckView:
    """Run `ftcontrol.check` on the problem and keep what the screen shows.

    Parameters
    ----------
    problem : Problem
        A validated problem.
    result : SimulationResult, optional
        Its nominal run: the sampled-data rows then judge the loop that runs, as
        ``ftcontrol check`` does (`ftcontrol.loop_evidence`); without it they rest
        on the analytic rows only.

    Returns
    -------
    CheckView
    """
    from verification.report import check

    from ftcontrol.loop_evidence import loop_evidence

    with LOCK:
        evidence = loop_evidence(problem, run=result is not None, result=result)
    report = check(problem, sampled=evidence)
    shown = [f for f in report.findings if f.blocking or f.status in ("fail", "unknown", "conditional")]
    shown.sort(key=lambda f: not f.blocking)
    rows = [{"id": f.id, "status": f.status, "kind": f.kind, "requirement": f.requirement,
             "margin": f.margin, "message": f.message} for f in shown]
    b = report.bounds
    bounds = {key: _finite(b.get(key)) for key in ("T_L1", "T_star", "T_phi")}
    bounds["phi"] = b.get("phi")
    return CheckView(verdict(report), rows, bounds)


def _finite(value) -> Optional[float]:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def law_latex(problem: Problem) -> list:
    """The derived law of every channel, one LaTeX line per derived quantity.

    Parameters
    ----------
    problem : Problem

    Returns
    -------
    list of str
        Per channel its header line (order, coupling, singularity), then ``e_i``,
        ``alpha_i``, their derivatives and ``u^*``, each as ``$...$`` (from
        `symbolic.design.latex.render_latex`, split at its rows).
    """
    from symbolic.design.backstepping import derive_channels
    from symbolic.design.latex import render_latex

    lines = []
    for law in derive_channels(problem):
        rows = render_latex(law).strip().removeprefix("\\begin{align}").removesuffix("\\end{align}").strip().split(" \\\\\n")
        # One line per quantity, left-aligned by the page: a KaTeX alignment environment
        # centres its columns inside the pane.
        lines += [f"${r.replace('&= ', '= ', 1).lstrip('&')}$" for r in rows]
    return lines


# ---------------------------------------------------------------------- the run
@dataclass
class RunView:
    """The simulation part of the screen.

    Attributes
    ----------
    status, message : str
        `SimulationResult.status` and its message.
    series : dict
        Plot data, see `plot_series`.
    metrics : dict
        `SimulationResult.metrics` (the histogram left out).
    settling_time : float or None
        From the metrics, for the headline.
    result : SimulationResult or None
        The run itself (for `check_view`).
    engine : str
        ``"compiled"`` (the C loop) or ``"vm"`` (CasADi's virtual machine, while the
        C loop compiles or when it cannot be built).
    compiling : concurrent.futures.Future or None
        For a VM run, the compile still under way (done: run again, compiled).
    compile_error : str
        Why the C loop could not be built ("" when it could).
    """

    status: str
    message: str
    series: dict
    metrics: dict
    settling_time: Optional[float] = None
    result: object = None
    engine: str = "compiled"
    compiling: object = None
    compile_error: str = ""


def run_view(problem: Problem, controller: str = "proposed", wait: Optional[float] = None,
             on_compiling: Optional[Callable[[], None]] = None) -> RunView:
    """Simulate the problem on its compiled loop (`ftcontrol.simulate`); prepare plots and metrics.

    The loop is derived once per structure (`ftcontrol.simulation.engine_for`; runtime
    gains and ``x0`` reuse it) and its C compiled in the background
    (`ftcontrol.explore.compiles`). If the compiled loop is not ready within ``wait``
    seconds, this run is made on the CasADi VM and `RunView.compiling` says when the
    compiled one is.

    Parameters
    ----------
    problem : Problem
        A validated problem.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.
    wait : float, optional
        Seconds to wait for the compile (default `compiles.COMPILE_WAIT`; ``inf``: always).
    on_compiling : callable, optional
        Called once when the wait is over and the compile is still running.

    Returns
    -------
    RunView
    """
    from concurrent.futures import CancelledError, TimeoutError

    from ftcontrol.simulation import engine_for, problem_hash, simulate

    from .compiles import COMPILE_WAIT, COMPILES

    wait = COMPILE_WAIT if wait is None else wait
    with LOCK:
        engine = engine_for(problem, controller)
    fut = COMPILES.future((problem_hash(problem, structure=True), controller), engine)
    del engine
    error = ""
    try:
        fut.result(timeout=None if math.isinf(wait) else wait)
    except TimeoutError:
        if on_compiling is not None:
            on_compiling()
    except CancelledError:  # a newer structure was asked for first: this run is overtaken anyway
        pass
    except Exception as exc:  # the VM still runs the loop; the page says why C could not
        error = f"{type(exc).__name__}: {exc}"
    compiled = fut.done() and not fut.cancelled() and fut.exception() is None
    pending = None if compiled or error or fut.cancelled() else fut
    with LOCK:
        result = simulate(problem, controller, verify=False, compiled=compiled)
    metrics = {k: v for k, v in result.metrics().items() if k != "inter_event_histogram"}
    return RunView(result.status, result.message, plot_series(result, problem), metrics, metrics.get("settling_time"), result,
                   "compiled" if compiled else "vm", pending, error)


def _stride(n: int, points: int = PLOT_POINTS) -> int:
    return max(1, int(math.ceil(n / points)))


def plot_series(result, problem: Problem) -> dict:
    """Decimated signals of a run, one entry per plot.

    Parameters
    ----------
    result : SimulationResult
        The run.
    problem : Problem
        Its problem (for the input limit).

    Returns
    -------
    dict
        ``t`` (decimated time), ``y`` and ``y_ref`` (lists per channel: output
        and reference), ``e1`` (per channel), ``u`` (per physical input), ``limit``
        (list of the input limits, None without saturation), ``theta`` (per channel),
        ``events`` (per channel: the full-resolution transmission times),
        ``channels``, ``inputs``, ``input_units``, ``output_units``.
    """
    k = _stride(result.time.size)
    t = result.time[::k]
    idx = [i[0] for i in problem.plant.channel_state_index]
    y = [result.states[i, ::k] for i in idx]
    e1 = [result.e1[c, ::k] for c in range(result.e1.shape[0])]
    limit = problem.simulation.saturation
    return {
        "t": t, "y": y, "y_ref": [yi - ei for yi, ei in zip(y, e1)], "e1": e1,
        "u": [result.inputs[j, ::k] for j in range(result.inputs.shape[0])],
        "limit": list(limit) if limit else None,
        "theta": [result.theta[c, ::k] for c in range(result.theta.shape[0])],
        "events": [np.asarray(ev) for ev in result.event_times],
        "channels": list(result.channel_labels), "inputs": list(result.input_labels),
        "input_units": list(result.input_units), "output_units": list(result.output_units),
    }


def metrics_html(metrics: dict) -> str:
    """The metrics as a two-column HTML table (values as ``ftcontrol simulate`` prints them).

    HTML, not Markdown: the page would convert a Markdown table on every change, in
    the server's event loop, on the path from a slider to its plot.

    Parameters
    ----------
    metrics : dict
        As `RunView.metrics`.

    Returns
    -------
    str
    """
    import html

    from ftcontrol.cli.commands.simulate import _fmt

    rows = "".join(f"<tr><td>{html.escape(str(key))}</td><td>{html.escape(_fmt(value))}</td></tr>" for key, value in metrics.items())
    return f"<table class='ftx-metrics-table'><tr><th>metric</th><th>value</th></tr>{rows}</table>"


# ---------------------------------------------------------------------- Monte Carlo
def monte_carlo_points(problem: Problem, runs: int = 32, radius: float = 0.5, seed: int = 0, controller: str = "proposed",
                       slices: int = 4, progress: Optional[Callable[[int, int], None]] = None) -> dict:
    """A small Monte Carlo (`ftcontrol.monte_carlo`), in slices so progress can be shown.

    Slice ``s`` is one `monte_carlo` call of ``runs // slices`` runs with seed
    ``seed + s``: its initial states are uniform in the ball of ``radius`` around
    ``simulation.x0``, independent of the other slices'.

    Parameters
    ----------
    problem : Problem
    runs : int
        Total runs (rounded up to a multiple of ``slices``).
    radius : float
        Ball radius around ``x0``, in state units.
    seed : int
        Seed of the first slice.
    controller : str
    slices : int
        Number of `monte_carlo` calls.
    progress : callable, optional
        Called as ``progress(done, total)`` after each slice.

    Returns
    -------
    dict
        ``distance`` (``|x0_i - x0|`` per run), ``settling_time`` (seconds, NaN when a
        run did not settle), ``status`` (per run), ``runs``.
    """
    from ftcontrol.batch.montecarlo import monte_carlo

    per = max(1, int(math.ceil(runs / slices)))
    x0 = np.asarray(problem.simulation.x0 if problem.simulation.x0 is not None else [0.0] * len(problem.plant.states), dtype=float)
    dist, settle, status = [], [], []
    for s in range(slices):
        with LOCK:
            mc = monte_carlo(problem, controller, runs=per, radius=radius, seed=seed + s, workers=1)
        dist.append(np.linalg.norm(np.asarray(mc["x0"], dtype=float) - x0, axis=1))
        settle.append(np.asarray(mc["settling_time"], dtype=float))
        status.extend(str(v) for v in mc["status"])
        if progress is not None:
            progress((s + 1) * per, slices * per)
    return {"distance": np.concatenate(dist), "settling_time": np.concatenate(settle), "status": status, "runs": slices * per}


def falsify_points(problem: Problem, runs: int = 64, radius: float = 0.5, seed: int = 0, controller: str = "proposed",
                   progress: Optional[Callable[[int, int], None]] = None) -> dict:
    """A small adversarial search for the slowest initial state (`ftcontrol.falsify.falsify`).

    Parameters
    ----------
    problem : Problem
    runs : int
        Simulations to spend (at least 8).
    radius : float
        Ball radius around ``x0``, in state units (> 0).
    seed : int
        Seed of the search (deterministic).
    controller : str
    progress : callable, optional
        Called as ``progress(done, runs)`` after each generation.

    Returns
    -------
    dict
        ``evaluations`` and ``worst`` (the worst settling time found after each
        generation, NaN while no run settled), ``settling_time``, ``status`` and
        ``x0`` of the worst case, ``counterexample`` (it settled after the bound,
        never settled or faulted), ``bound`` (name and value in seconds).
    """
    from ftcontrol.falsify import falsify

    with LOCK:
        res = falsify(problem, radius=radius, runs=runs, seed=seed, controller=controller, progress=progress or False)
    worst = [h["settling_time"] if h["settling_time"] is not None else math.nan for h in res.history]
    return {"evaluations": [h["evaluations"] for h in res.history], "worst": worst, "settling_time": res.settling_time,
            "status": res.status, "x0": [float(v) for v in res.x0], "counterexample": bool(res.counterexample),
            "bound": {"name": res.bound.get("name"), "value": res.bound.get("value")}}


__all__ = ["PLOT_POINTS", "verdict", "CheckView", "check_view", "law_latex", "RunView", "run_view",
           "plot_series", "metrics_html", "monte_carlo_points", "falsify_points"]
