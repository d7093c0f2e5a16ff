"""``ftcontrol sweep``: simulate every point of a grid of settings.

``--set trigger.eta=0.1,0.2,0.3 --set trigger.sigma=0.5,0.9`` is a 3 x 2 grid;
every point runs ``--runs`` initial states (default 1: the problem's ``x0``).
Files as for ``ftcontrol montecarlo``, with a column per grid key.
"""
from __future__ import annotations

import argparse

from symbolic.errors import InputError
from symbolic.problem.validation import check_swept

from .. import options

EPILOG = """\
examples:
  ftcontrol sweep manipulator --set trigger.eta=0.1,0.2,0.3 --set trigger.sigma=0.5,0.9 --out sw/
  ftcontrol sweep manipulator --set trigger.eta=0.1,0.3 --runs 50 --radius 0.5 --out sw/
  ftcontrol sweep manipulator --set trigger.eta=0.1,0.3 --out sw/ --resume

exit codes: 0 every chunk done; 1 a chunk failed (rerun with --resume);
2 bad input, an unreachable scheduler, or DIR holds another batch.
"""


#: Options that must not be given together (checked by `ftcontrol.cli.check_usage`).
CONFLICTS = options.BATCH_CONFLICTS


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``sweep``'s options to its parser.

    The batch options (`options.batch`), one or more ``--set KEY=V1,...`` axes, ``--runs``
    per point and ``--radius``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``sweep`` subparser.
    """
    options.batch(p)
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...", dest="grid", required=True,
                   help="a dotted setting and its values, e.g. trigger.eta=0.1,0.2 (repeat for more axes)")
    options.runs(p, "runs per grid point (default: 1)", default=1)
    options.radius(p, "ball of initial states around x0, >= 0 (default: 0)", default=0.0)


def parse_grid(items: list) -> dict:
    """``["trigger.eta=0.1,0.2", ...]`` -> ``{"trigger.eta": [0.1, 0.2]}``.

    Parameters
    ----------
    items : list of str
        The ``--set`` arguments.

    Raises
    ------
    InputError
        ``--set``: not ``KEY=V1,V2``, a repeated key, a value that is not a number,
        or one outside the field's range or gain condition (`check_swept`).
    """
    grid = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text.strip():
            raise InputError("--set", f"expected KEY=V1,V2,... (e.g. trigger.eta=0.1,0.2), got {item!r}")
        if key in grid:
            raise InputError("--set", f"{key!r} is given twice; list all its values in one --set")
        values = []
        for v in text.split(","):
            v = v.strip()
            try:
                values.append(int(v) if v.lstrip("+-").isdigit() else float(v))
            except ValueError:
                raise InputError(f"--set {key}", f"{v!r} is not a number") from None
        check_swept(key, values, "--set")  # before the problem is read
        grid[key] = values
    return grid


def run(args: argparse.Namespace) -> int:
    """Run the sweep.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed batch options with ``grid`` (the ``--set`` items), ``runs`` and ``radius``.

    Returns
    -------
    int
        As `ftcontrol.cli.commands.montecarlo.finish`.
    """
    from .montecarlo import finish
    from ftcontrol.batch.frontend import command_line
    from ftcontrol.batch.sweep import sweep
    from symbolic.problem.file import load_problem

    grid = parse_grid(args.grid)
    problem = load_problem(args.problem)
    with command_line():  # messages name --resume, --overwrite, ... (not the API keywords)
        result = sweep(problem, grid, args.controller, runs=args.runs, radius=args.radius, seed=args.seed, workers=args.workers,
                       scheduler=args.scheduler, out=args.out, resume=args.resume, chunk_size=args.chunk_size,
                       progress=not args.no_progress, vector_math=args.vector_math, overwrite=args.overwrite)
    return finish(result, args.out)
