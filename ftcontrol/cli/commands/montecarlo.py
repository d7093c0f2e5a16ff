"""``ftcontrol montecarlo``: many closed loops from initial states sampled around ``x0``.

Writes ``DIR/chunks/*.npz`` as chunks complete, ``DIR/manifest.json`` (every
chunk done, failed or missing), and when all are done ``results.npz``,
``results.csv``, ``summary.md`` and ``summary.png``/``.pdf``.
"""
from __future__ import annotations

import argparse
import sys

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


def whole(low: int):
    """An argparse ``type``: a whole number ``>= low`` (so ``--workers 0`` is a usage error at once).

    Parameters
    ----------
    low : int
        The smallest allowed value.
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    parse.__name__ = f"whole number >= {low}"
    return parse


def add_common(p: argparse.ArgumentParser) -> None:
    """Options shared by ``montecarlo`` and ``sweep``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    from ftcontrol.controllers import CONTROLLERS

    p.add_argument("problem", metavar="PROBLEM", help="a problem file (.toml) or a built-in problem name")
    p.add_argument("--controller", default="proposed", metavar="NAME", help=f"one of: {', '.join(CONTROLLERS)} (default: proposed)")
    p.add_argument("--seed", type=whole(0), default=0, help="root entropy of the initial states (default: 0)")
    p.add_argument("--workers", type=whole(1), default=None, metavar="W",
                   help="local threads (or processes with --scheduler processes); default: all cores. "
                        "Not with a Dask scheduler address (the cluster has its own workers)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786), or 'processes' for a local process pool; "
                        "default: run in this process")
    p.add_argument("--chunk-size", type=whole(1), default=64, metavar="RUNS", help="runs per task and per chunk file (default: 64)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (new or empty, or this batch's with --resume)")
    p.add_argument("--resume", action="store_true", help="complete the batch in DIR: rerun only missing or failed chunks "
                                                         "(each done chunk is checked against its recorded SHA-256)")
    p.add_argument("--overwrite", action="store_true", help="replace the batch in DIR (a directory with other files is never touched)")
    p.add_argument("--vector-math", choices=("exact", "libmvec"), default="libmvec",
                   help="how sin/cos/pow are evaluated. libmvec (default): SIMD lanes with glibc's vector "
                        "functions, the arithmetic 'ftcontrol simulate' uses too, so every row is bit-identical to "
                        "'simulate' from its x0. exact: scalar libm, about 3x more CPU per run; each libmvec call is "
                        "within 4 ulp of it, so the two may differ by a few events of thousands. Both are "
                        "deterministic for a given machine and seed and the same for any --workers; the choice is part "
                        "of the batch configuration, so --resume never mixes the two")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


#: Options that must not be given together (checked by `ftcontrol.cli.check_usage`).
CONFLICTS = (("--resume", "--overwrite", "--resume completes the batch in DIR, --overwrite replaces it"),)


def add_parser(subparsers, name: str, helptext: str) -> argparse.ArgumentParser:
    """Register ``montecarlo``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
    name : str
        The subcommand name.
    helptext : str
        One-line help.
    """
    p = subparsers.add_parser(name, help=helptext, description=helptext, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common(p)
    p.add_argument("--runs", type=whole(1), required=True, metavar="N", help="number of runs")
    p.add_argument("--radius", type=float, required=True, metavar="R",
                   help="initial states uniform in the Euclidean ball of radius R around the problem's x0 (state units)")
    return p


def finish(result, out: str) -> int:
    """Print the summary, write the plot; return the exit code.

    Parameters
    ----------
    result : ftcontrol.batch.results.BatchResult
    out : str
        The output directory.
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
    """Run the Monte Carlo; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from ftcontrol.batch.montecarlo import monte_carlo
    from symbolic.problem.file import load_problem

    problem = load_problem(args.problem)
    result = monte_carlo(problem, args.controller, runs=args.runs, radius=args.radius, seed=args.seed, workers=args.workers,
                         scheduler=args.scheduler, out=args.out, resume=args.resume, chunk_size=args.chunk_size,
                         progress=not args.no_progress, vector_math=args.vector_math, overwrite=args.overwrite)
    return finish(result, args.out)
