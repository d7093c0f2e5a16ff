"""``ftcontrol check``: verify gain conditions and settling-time bounds before simulating.

The analytic conditions come from `verification` (numbers only). The loop that
runs is examined by `ftcontrol.loop_evidence`: the control law at ``x0`` (no
compilation) and, unless ``--no-run``, the compiled nominal loop at the
problem's sample time (a few seconds cold, cached afterwards).
"""
from __future__ import annotations

import argparse

from .. import options

EPILOG = """\
verdict: certified (every gating condition holds for this problem at its sample
time), conditional (it holds under the assumptions listed below the table), or
failed (a necessary condition fails, or the sampled loop is predicted to fail).
exit codes: 0 certified or conditional; 1 failed; 2 bad input or usage. With
--compare the verdict is the corrected one.
"""


#: Options that must not be given together (checked by `ftcontrol.cli.check_usage`).
CONFLICTS = (("--compare", "--mode", "--compare already shows the corrected and the paper verdicts; leave --mode out"),)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``check``'s options to its parser.

    ``PROBLEM``, ``--mode``/``--compare``, ``--format``, the bound factors (``--phi``,
    ``--rho-d``, ``--theta-bar``), ``--settling-time``/``--bound`` and the row filters.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``check`` subparser.
    """
    options.problem(p)
    p.add_argument("--mode", choices=("corrected", "paper"), default="corrected", help="corrected conditions (default) or the paper's literal ones")
    p.add_argument("--compare", action="store_true", help="show corrected and paper verdicts side by side")
    options.output_format(p, ("table", "markdown", "json"))
    p.add_argument("--ignore", nargs="+", default=[], metavar="ID", help="finding ids to drop, e.g. D4 S1")
    p.add_argument("--phi", type=options.number(options.UNIT_INTERVAL, "phi"), default=0.9,
                   help="factor of the practical bound T(phi), 0 < phi < 1 (default 0.9)")
    p.add_argument("--rho-d", type=options.number(options.POSITIVE), default=1.0, dest="rho_D", help="Young weight of e_n*e_D, > 0 (default 1)")
    options.settling_time(p, "fail C5 if the bound exceeds this budget (seconds, > 0)")
    options.bound(p, "compared with --settling-time")
    p.add_argument("--theta-bar", type=options.number(options.NONNEGATIVE), default=None, help="sup of theta after T_obs, >= 0, for the residual set")
    p.add_argument("--observer-estimate", action="store_true", help="also simulate the observer error system for an empirical T_obs (slow)")
    p.add_argument("--failures-only", action="store_true", help="show only the rows that decide the verdict (failed, unknown, conditional)")
    p.add_argument("--no-run", action="store_true", help="skip the compiled nominal run (the verdict is then at best conditional)")


def run(args: argparse.Namespace) -> int:
    """Run the check and print the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``mode``/``compare``, ``fmt``, ``ignore`` and the
        keywords passed on to `ftcontrol.checking.check`.

    Returns
    -------
    int
        0 when the verdict is certified or conditional, 1 when it is failed.
    """
    from ftcontrol.checking import check
    from symbolic.problem.file import load_problem

    problem = load_problem(args.problem)
    mode = "compare" if args.compare else args.mode
    # The same call as `ftcontrol.check` (one path, so the API and the CLI cannot disagree).
    report = check(problem, mode=mode, ignore=tuple(args.ignore), run=not args.no_run, phi=args.phi, rho_D=args.rho_D,
                   settling_time=args.settling_time, bound=args.bound, theta_bar=args.theta_bar, observer_estimate=args.observer_estimate)
    if args.fmt == "json":
        print(report.to_json())
    elif args.fmt == "markdown":
        print(report.to_markdown(failures_only=args.failures_only), end="")
    else:
        print(report.to_table(failures_only=args.failures_only), end="")
    return 0 if report.ok else 1
