"""``ftcontrol tune``: the smallest gains that meet a settling-time budget on the loop that runs."""
from __future__ import annotations

import argparse

from .. import options

EPILOG = """\
The gains come from closed forms (the Lagrange optimum of the bound); they are
accepted only if, at the problem's sample time and input limit, `ftcontrol check`
is not failed, the compiled nominal run settles within the budget, and a small
falsification (--falsify-runs simulations in the ball of radius --radius around
x0) finds no slower run. Otherwise nothing is written and the smallest budget
accepted at this sample time is named.

--out writes a copy of the problem file with the new gains; the file's comments
and layout are kept (tomlkit). An existing file is replaced only with --overwrite.

exit codes: 0 accepted; 1 refused (nothing written); 2 bad input or usage.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``tune``'s options to its parser.

    ``PROBLEM``, the required ``--settling-time T``, ``--bound``, ``--stacked``, the
    falsification ball (``--radius``, ``--falsify-runs``) and ``--out NEW.toml``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``tune`` subparser.
    """
    options.problem(p)
    options.settling_time(p, "budget in seconds for the controller phase, > 0", required=True, metavar="T")
    options.bound(p, "that must meet the budget")
    p.add_argument("--stacked", action="store_true", help="size the gains for one stacked Lyapunov function (N = sum of orders)")
    options.radius(p, "radius of the falsification ball around x0, > 0 (default 0.1)", default=0.1, allowed=options.POSITIVE)
    options.runs(p, "simulations of the falsification, >= 8 (default 32)", low=8, default=32, option="--falsify-runs")
    options.output(p, "write the tuned problem here (default: print the gains)", metavar="NEW.toml",
                   overwrite="replace an existing --out file (default: refuse it)")


def tuned_text(problem, res) -> str:
    """The problem file with the tuned gains, comments and layout kept (tomlkit).

    Parameters
    ----------
    problem : Problem
        The original problem; its ``source`` file is edited when it is a file.
    res : verification.tune.TuneResult
        The proposal.

    Returns
    -------
    str
        TOML text; for a built-in problem (no file) the dumped problem.
    """
    from pathlib import Path

    from symbolic.problem.file import dump_problem

    src = Path(problem.source) if problem.source else None
    if src is None or not src.is_file():
        return dump_problem(res.problem)
    import tomlkit

    doc = tomlkit.parse(src.read_text(encoding="utf-8"))
    if "controller" not in doc:
        doc["controller"] = tomlkit.table()
    for key in ("k1", "k2", "k3"):
        doc["controller"][key] = [float(v) for v in getattr(res, key)]
    if problem.trigger.kind == "fixed_time":
        if "trigger" not in doc:
            doc["trigger"] = tomlkit.table()
        doc["trigger"]["mu1"], doc["trigger"]["mu2"] = float(res.mu1), float(res.mu2)
    return tomlkit.dumps(doc)


def run(args: argparse.Namespace) -> int:
    """Tune, test on the loop that runs, print; write ``--out`` only when accepted.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``settling_time``, ``bound``, ``stacked``, ``radius``,
        ``falsify_runs`` and ``out``/``overwrite``.

    Returns
    -------
    int
        0 when the proposal is accepted, 1 when it is refused (then nothing is
        written and the smallest accepted budget is printed).
    """
    from ftcontrol.tuning import evaluate, smallest_budget
    from symbolic.problem.file import load_problem, loads_problem
    from verification.findings import fmt

    problem = load_problem(args.problem)
    out = None
    if args.out:
        from ..paths import OutputPlan

        out = OutputPlan(overwrite=args.overwrite, inputs=[args.problem]).file(args.out, "--out")  # before any work
    lt = evaluate(problem, args.settling_time, bound=args.bound, stacked=args.stacked, radius=args.radius, runs=args.falsify_runs)
    res = lt.result
    label = "T*" if args.bound == "star" else "T_L1"
    print(f"# tuned for {label} <= {fmt(args.settling_time)} s: {label} = {fmt(res.bound)} s, effort sum(k) = {fmt(res.effort)}")
    print("[controller]")
    for name in ("k1", "k2", "k3"):
        print(f"{name} = [{', '.join(repr(float(v)) for v in getattr(res, name))}]")
    if problem.trigger.kind == "fixed_time":
        print("[trigger]")
        print(f"mu1 = {res.mu1!r}")
        print(f"mu2 = {res.mu2!r}")
    dt = problem.simulation.sample_time
    if not lt.accepted:
        for r in lt.reasons:
            print(f"# refused: {r}")
        T = smallest_budget(problem, args.settling_time, args.bound, args.stacked, args.radius, args.falsify_runs)
        where = f"at sample_time {fmt(dt)} s" + (f" with the input limit {list(problem.simulation.saturation)}" if problem.simulation.saturation else "")
        if T is None:
            print(f"# no budget up to {fmt(1e3 * args.settling_time)} s is accepted {where}; nothing written")
        else:
            print(f"# the smallest budget accepted {where} is {fmt(T)} s: ftcontrol tune {args.problem} --settling-time {fmt(T)}; nothing written")
        return 1
    print(f"# accepted at sample_time {fmt(dt)} s: check verdict {lt.report.verdict}, nominal run settles at {fmt(lt.nominal_settling)} s, "
          f"falsify ({lt.falsify_runs} runs, radius {args.radius:g}) worst {fmt(lt.falsify_worst)} s")
    for a in lt.report.assumptions:
        print(f"# assumes {a}")
    if out is not None:
        from symbolic.files import atomic_write

        text = tuned_text(problem, res)
        loads_problem(text, str(out))  # the written file must load
        data = text.encode("utf-8")
        atomic_write(out, lambda fh: fh.write(data))
        print(f"# wrote {out}")
    return 0
