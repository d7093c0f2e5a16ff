"""``ftcontrol simulate``: run the sampled-data closed loop of a problem and report its metrics.

Before simulating it runs `verification.report.check` and prints a one-line
verdict to stderr; ``--strict`` refuses to simulate when a necessary or
sufficient condition fails.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Optional

from .. import options

EPILOG = """\
exit codes: 0 the run completed (status ok); 1 the run diverged or became
non-finite, or --strict refused a problem whose verdict is failed (nothing is
written then); 2 bad input.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``simulate``'s options to its parser.

    ``PROBLEM``, ``--controller``, ``--out``, ``--format``, ``--plot`` and ``--strict``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``simulate`` subparser.
    """
    options.problem(p)
    options.controller(p)
    options.output(p, "write result.npz and result.json (and the plot) into DIR")
    options.output_format(p, what="metrics output")
    p.add_argument("--plot", action="store_true", help="save a plot (DIR/result.png with --out, else ./<problem>-<controller>.png)")
    p.add_argument("--strict", action="store_true", help="refuse to simulate (and write nothing) when the verdict of `ftcontrol check` is failed")


def _fmt(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _missing(key: str, metrics: dict, horizon: Optional[float]) -> str:
    """What a metric of ``None`` means for this run, in words (never a bare "never")."""
    within = f" within the horizon {horizon:g} s" if horizon is not None else " within the run"
    if metrics.get("status") not in (None, "ok") and key in ("settling_time", "observer_convergence_time"):
        return f"none (the run stopped: {metrics.get('status')})"
    if key == "settling_time":
        from ftcontrol.simulation.metrics import SETTLE_HOLD_SHARE

        # Not "outside at the end": a run may end inside the band yet have entered it too
        # late for the settling rule (it must hold the band over the horizon's last part).
        return (f"not reached{within} (|e1| must stay inside settle_band over the last "
                f"{100 * SETTLE_HOLD_SHARE:g} % of the horizon)")
    if key == "observer_convergence_time":
        return (f"not reached{within} (|Dhat - D| <= 5 % of sup|D| does not hold to the end; with a time-varying D "
                "the FTDO error is ultimately bounded, not convergent, errata B7)")
    if key in ("mean_inter_event", "min_inter_event"):
        return "none (fewer than two events)"
    return "none"


def metrics_table(metrics: dict, horizon: Optional[float] = None) -> str:
    """The metrics as aligned ``key  value`` lines (the histogram summarised).

    Parameters
    ----------
    metrics : dict
        As `SimulationResult.metrics` returns.
    horizon : float, optional
        The simulated duration in seconds: a time not reached is reported as
        "not reached within the horizon ... s", with the reason.
    """
    rows = []
    for key, value in metrics.items():
        if key == "inter_event_histogram":
            value = f"{len(value['counts'])} bins" if value["counts"] else "none"
        rows.append((key, _missing(key, metrics, horizon) if value is None else _fmt(value)))
    width = max(len(k) for k, _ in rows)
    return "".join(f"{k.ljust(width)}  {v}\n" for k, v in rows)


def _outputs(args: argparse.Namespace, name: str):
    """Check every file this run will write, before it runs: ``(out dir or None, plot path or None)``."""
    from pathlib import Path

    from ..paths import OutputPlan

    plan = OutputPlan(overwrite=args.overwrite, inputs=[args.problem])
    out = plot = None
    if args.out:
        out = plan.directory(args.out, "--out", ["result.npz", "result.json"] + (["result.png"] if args.plot else []))
        plot = out / "result.png" if args.plot else None
    elif args.plot:
        plot = plan.file(Path(f"{name}-{args.controller}.png"), "--plot")
    return out, plot


def run(args: argparse.Namespace) -> int:
    """Load, verify, simulate; print the metrics.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``controller``, ``out``, ``fmt``, ``plot`` and ``strict``.

    Returns
    -------
    int
        0 when the run completed, 1 when it diverged or became non-finite or
        ``--strict`` refused it.
    """
    from ftcontrol.controllers import check_controller_name
    from ftcontrol.simulation.result import _json_safe
    from ftcontrol.simulation import simulate
    from symbolic.problem.file import load_problem
    from ftcontrol.checking import check, verdict_line

    check_controller_name(args.controller)
    problem = load_problem(args.problem)
    # Outputs and budgets first: a bad --out or an impossible request must cost nothing
    # (the checks create nothing, so a --strict refusal leaves no empty --out either).
    out, plot = _outputs(args, problem.name)
    from ftcontrol.budgets import check_recorded_run

    check_recorded_run(problem, problem.source)  # before allocating the record
    # The verdict on the loop that runs (sampled-data rows included), before any output exists.
    # The same report and line as `ftcontrol.simulate` gives for this controller's loop.
    report = check(problem, controller=args.controller)
    line = verdict_line(report)
    print(line, file=sys.stderr)
    if args.strict and not report.ok:
        print("ftcontrol simulate: --strict: not simulating a problem whose verdict is failed (see `ftcontrol check`)", file=sys.stderr)
        return 1
    result = simulate(problem, args.controller, verify=False)
    result.info["verification"] = line
    metrics = result.metrics()
    if args.fmt == "json":
        print(json.dumps({"metrics": _json_safe(metrics)}, indent=2, allow_nan=False))
    else:
        print(f"{problem.name} / {args.controller}: {result.status} ({result.message})")
        print(metrics_table(metrics, float(problem.simulation.duration)), end="")
    if out is not None:
        result.save(out / "result")
    if plot is not None:
        result.plot(plot)
    if result.status != "ok":
        print(f"ftcontrol simulate: {result.status}: {result.message}", file=sys.stderr)
        return 1
    return 0
