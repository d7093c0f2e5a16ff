"""``ftcontrol montecarlo``: many closed loops from initial states sampled around ``x0``.

Writes ``DIR/chunks/*.npz`` as chunks complete, ``DIR/manifest.json`` (every
chunk done, failed or missing), and when all are done ``results.npz``,
``results.csv``, ``summary.md`` and ``summary.png``/``.pdf``.
"""
from __future__ import annotations

import argparse
import sys

from .. import options

EPILOG = """\
examples:
  ftcontrol montecarlo manipulator --runs 1000 --radius 0.5 --out mc/
  ftcontrol montecarlo manipulator --runs 1000 --radius 0.5 --out mc/ --resume
  ftcontrol montecarlo manipulator --runs 100000 --radius 0.5 --scheduler tcp://127.0.0.1:8786 --out mc/
  ftcontrol montecarlo manipulator --runs 10000 --radius 0.5 --vector-math exact --out mc-libm/

run i starts from SeedSequence(--seed, spawn_key=(i,)): the table does not depend
on --workers, on the scheduler or on the order chunks finish. Every row equals
'ftcontrol simulate' from its x0 bit for bit (both use --vector-math libmvec).

exit codes: 0 every chunk done; 1 a chunk failed (see DIR/manifest.json, rerun
with --resume); 2 bad input, an unreachable scheduler, or DIR holds another batch.
"""


#: Options that must not be given together (checked by `ftcontrol.cli.check_usage`).
CONFLICTS = options.BATCH_CONFLICTS


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``montecarlo``'s options to its parser.

    The batch options (`options.batch`), a required ``--runs`` and a required ``--radius``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``montecarlo`` subparser.
    """
    options.batch(p)
    options.runs(p, "number of runs")
    options.radius(p, "initial states uniform in the Euclidean ball of radius R around the problem's x0 (state units, >= 0)")


def finish(result, out: str) -> int:
    """Print the summary of a finished batch and write its plot (``montecarlo`` and ``sweep``).

    Parameters
    ----------
    result : ftcontrol.batch.results.BatchResult
        The batch.
    out : str
        The output directory.

    Returns
    -------
    int
        0 when every chunk is done, 1 when one failed (named on stderr).
    """
    from pathlib import Path

    failed = result.meta.get("failed_chunks") or []
    print(result.summary_markdown(), end="")
    if failed:
        print(f"ftcontrol {result.meta['kind']}: {len(failed)} chunk(s) failed: {', '.join(map(str, failed))}; "
              f"see {Path(out) / 'manifest.json'} and rerun with --resume", file=sys.stderr)
        return 1
    if len(result):
        result.plot(Path(out) / "summary.png")
        import matplotlib.pyplot as plt

        plt.close("all")
    print(f"wrote {out}/results.npz, results.csv, summary.md, summary.png, summary.pdf", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the Monte Carlo.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed batch options with ``runs`` and ``radius``.

    Returns
    -------
    int
        As `finish`.
    """
    from ftcontrol.batch.frontend import command_line
    from ftcontrol.batch.montecarlo import monte_carlo
    from symbolic.problem.file import load_problem

    problem = load_problem(args.problem)
    with command_line():  # messages name --resume, --overwrite, ... (not the API keywords)
        result = monte_carlo(problem, args.controller, runs=args.runs, radius=args.radius, seed=args.seed, workers=args.workers,
                             scheduler=args.scheduler, out=args.out, resume=args.resume, chunk_size=args.chunk_size,
                             progress=not args.no_progress, vector_math=args.vector_math, overwrite=args.overwrite)
    return finish(result, args.out)
