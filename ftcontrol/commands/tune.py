"""``ftcontrol tune``: the smallest gains that meet a settling-time budget."""
from __future__ import annotations

import argparse


def add_parser(subparsers, name: str, helptext: str) -> argparse.ArgumentParser:
    """Register ``tune`` with its options.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``ArgumentParser.add_subparsers``.
    name : str
        The subcommand's name (``"tune"`` in `ftcontrol.cli.COMMANDS`).
    helptext : str
        One-line help shown in ``ftcontrol --help``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser.
    """
    p = subparsers.add_parser(name, help=helptext, description=helptext)
    p.add_argument("problem", metavar="PROBLEM", help="a problem file (.toml) or a built-in problem name")
    p.add_argument("--settling-time", type=float, required=True, metavar="T", help="budget in seconds for the controller phase")
    p.add_argument("--bound", choices=("star", "L1"), default="star", help="bound that must meet the budget (default star)")
    p.add_argument("--stacked", action="store_true", help="size the gains for one stacked Lyapunov function (N = sum of orders)")
    p.add_argument("--out", metavar="NEW.toml", default=None, help="write the tuned problem here (default: print the gains)")
    return p


def run(args: argparse.Namespace) -> int:
    """Tune, print the gains (and write the file); 0 when the tuned problem passes check.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the parser made by `add_parser`.

    Returns
    -------
    int
        0 when the tuned problem's report is ok, else 1 (the failing findings
        are printed as comments). ``--out`` is written in either case.

    Raises
    ------
    symbolic.errors.InputError
        For a bad problem file or budget (`ftcontrol.cli.main` maps it to exit
        code 2).
    """
    from symbolic.problem_file import load_problem
    from verification.findings import fmt
    from verification.tune import tune

    problem = load_problem(args.problem)
    if args.out:
        from ._paths import output_file

        output_file(args.out)  # before any work: a bad --out must cost nothing
    res = tune(problem, args.settling_time, bound=args.bound, stacked=args.stacked)
    label = "T*" if args.bound == "star" else "T_L1"
    print(f"# tuned for {label} <= {fmt(args.settling_time)} s: {label} = {fmt(res.bound)} s, effort sum(k) = {fmt(res.effort)}")
    print("[controller]")
    for name in ("k1", "k2", "k3"):
        vals = getattr(res, name)
        print(f"{name} = [{', '.join(repr(float(v)) for v in vals)}]")
    if problem.trigger.kind == "fixed_time":
        print("[trigger]")
        print(f"mu1 = {res.mu1!r}")
        print(f"mu2 = {res.mu2!r}")
    if args.out:
        from symbolic.problem_file import write_problem

        write_problem(args.out, res.problem)
        print(f"# wrote {args.out}")
    if not res.report.ok:
        for f in res.report.failures:
            print(f"# still failing: {f.id}: {f.message}")
        return 1
    return 0
