"""``ftcontrol reproduce``: rerun the paper's experiments and write reports beside its numbers."""
from __future__ import annotations

import argparse
import sys

from .. import options

EPILOG = """\
experiments:
  manipulator   Sections 6.1-6.3: five controllers + the paper's theta sign, Table 5
  quadrotor     Section 6.4: five controllers, Table 4, the paper-mode gain check
  delay         Table 6: network delay 0..5 ms
  detm-sweep    Figure 2: eta, sigma, mu grids, events vs RMS
  montecarlo    beyond the paper: settling time vs initial-condition radius and T*
  all           everything, plus DIR/report.md

Each writes DIR/<experiment>/: metrics.json, CSV + Markdown tables, figures
(PNG + PDF) and report.md (every number the paper reports, ours beside it).
exit codes: 0 done; 2 bad input.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``reproduce``'s options to its parser.

    The positional experiment name (or ``all``), ``--out``, ``--quick`` and
    ``--no-progress``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``reproduce`` subparser.
    """
    from ftcontrol.reproduction import EXPERIMENTS

    p.add_argument("experiment", choices=(*EXPERIMENTS, "all"), help="which experiment to run (see below)")
    options.output(p, "output directory (default: ./out); each experiment writes DIR/<experiment>/", default="out",
                   overwrite="replace the results of an earlier run in DIR/<experiment>/")
    p.add_argument("--quick", action="store_true", help="shorter horizons and fewer runs (minutes -> seconds; not the paper's setup)")
    options.progress(p)


def run(args: argparse.Namespace) -> int:
    """Run the experiment(s); print where the report is.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``experiment``, ``out``/``overwrite``, ``quick`` and ``no_progress``.

    Returns
    -------
    int
        0 when done.
    """
    from pathlib import Path

    from ftcontrol.reproduction import EXPERIMENTS, run_all, run_experiment

    from ..paths import fresh_directories, output_directory

    names = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    fresh_directories([Path(args.out) / EXPERIMENTS[n][2] for n in names], "--out", args.overwrite)  # before any work
    root = output_directory(Path(args.out))
    if args.experiment == "all":
        report = run_all(root, args.quick, not args.no_progress)
    else:
        report = run_experiment(args.experiment, root / EXPERIMENTS[args.experiment][2], args.quick, not args.no_progress)["report"]
    print(f"report: {report}", file=sys.stdout)
    return 0
