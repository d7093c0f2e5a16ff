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

#: CasADi VM (True would compile C). A changed controller gain, sample time or initial
#: state rebuilds the loop: on the manipulator about 0.4 s on the VM against about 1.9 s
#: with the C compile (idle machine). Trigger and observer gains are runtime inputs of
#: the loop (`ftcontrol.simulation.runtime`), so those changes reuse the built engine
#: and only run it (0.1-0.2 s on the VM).
COMPILED = False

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
    """

    status: str
    message: str
    series: dict
    metrics: dict
    settling_time: Optional[float] = None
    result: object = None


def run_view(problem: Problem, controller: str = "proposed") -> RunView:
    """Simulate the problem (`ftcontrol.simulate`) and prepare its plots and metrics.

    Parameters
    ----------
    problem : Problem
        A validated problem.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.

    Returns
    -------
    RunView
    """
    from ftcontrol.simulation import simulate

    with LOCK:
        result = simulate(problem, controller, verify=False, compiled=COMPILED)
    metrics = {k: v for k, v in result.metrics().items() if k != "inter_event_histogram"}
    return RunView(result.status, result.message, plot_series(result, problem), metrics, metrics.get("settling_time"), result)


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


def metrics_markdown(metrics: dict) -> str:
    """The metrics as a two-column Markdown table.

    Parameters
    ----------
    metrics : dict
        As `RunView.metrics`.

    Returns
    -------
    str
    """
    from ftcontrol.cli.commands.simulate import _fmt

    lines = ["| metric | value |", "|---|---|"]
    lines += [f"| {key} | {_fmt(value)} |" for key, value in metrics.items()]
    return "\n".join(lines) + "\n"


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


__all__ = ["PLOT_POINTS", "COMPILED", "verdict", "CheckView", "check_view", "law_latex", "RunView", "run_view",
           "plot_series", "metrics_markdown", "monte_carlo_points", "falsify_points"]
