"""The options several ``ftcontrol`` subcommands share, declared once.

In the style of pip's ``cmdoptions``: each builder adds one option (or one pair that
belongs together, ``--out`` with ``--overwrite``) to a subcommand's parser, with the same
spelling, ``dest``, metavar and help everywhere; a command module passes only what is
its own (what ``--out`` holds, which formats it prints).

Numeric options are typed with `number` and `whole`, so a value out of range is an
argparse usage error naming the option and what is allowed (``argument --phi: must
satisfy 0 < phi < 1, got 2``; exit 2) before any file is read or anything is written.
Their ranges are `symbolic.problem.schema.Range` objects, the declaration the settings schema
uses. This module imports nothing heavy: ``--help`` must stay fast.
"""
from __future__ import annotations

import argparse
import math
from typing import Callable, Optional, Sequence

from symbolic.problem.schema import NONNEGATIVE, POSITIVE, Range

#: ``0 < x < 1``, e.g. the factor ``phi`` of the practical bound ``T(phi)``.
UNIT_INTERVAL = Range(0.0, 1.0, "neither")


def number(allowed: Range, name: str = "x") -> Callable[[str], float]:
    """An argparse ``type``: a finite number in ``allowed``.

    Parameters
    ----------
    allowed : symbolic.problem.schema.Range
        The admissible interval.
    name : str
        The quantity's name in a two-sided message (``0 < phi < 1``).

    Returns
    -------
    callable
        ``str -> float``; raises `argparse.ArgumentTypeError` (argparse names the
        option and exits 2) for text that is not a number, NaN, inf, or a value
        outside ``allowed``.
    """
    two_sided = allowed.left is not None and allowed.right is not None
    rule = f"must satisfy {allowed.describe(name)}" if two_sided else allowed.requirement()

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        if not allowed.contains(value):
            raise argparse.ArgumentTypeError(f"{rule}, got {text}")
        return value

    parse.__name__ = f"number ({rule})"
    return parse


def whole(low: int) -> Callable[[str], int]:
    """An argparse ``type``: a whole number ``>= low``.

    Parameters
    ----------
    low : int
        The smallest allowed value.

    Returns
    -------
    callable
        ``str -> int``; raises `argparse.ArgumentTypeError` for anything else (so
        ``--workers 0`` is a usage error at once, naming the option).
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


def parser(subparsers, name: str, helptext: str, description: Optional[str] = None,
           epilog: Optional[str] = None) -> argparse.ArgumentParser:
    """The parser of one subcommand, laid out as every ``ftcontrol`` command is.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``ArgumentParser.add_subparsers``.
    name : str
        The subcommand's name (a key of `ftcontrol.cli.COMMANDS`).
    helptext : str
        The one-line help shown by ``ftcontrol --help``; also the description when
        the command has none of its own.
    description, epilog : str, optional
        Text above and below the option list, printed as written (line breaks kept).

    Returns
    -------
    argparse.ArgumentParser
    """
    return subparsers.add_parser(name, help=helptext, description=description or helptext, epilog=epilog,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)


def problem(p: argparse.ArgumentParser, default: Optional[str] = None) -> None:
    """The positional ``PROBLEM``: a problem file or a built-in name.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    default : str, optional
        The problem used when ``PROBLEM`` is left out (None: it is required).
    """
    if default is None:
        p.add_argument("problem", metavar="PROBLEM", help="a problem file (.toml) or a built-in problem name")
    else:
        p.add_argument("problem", metavar="PROBLEM", nargs="?", default=default,
                       help=f"a problem file (.toml) or a built-in problem name (default: {default})")


def controller(p: argparse.ArgumentParser) -> None:
    """``--controller NAME``, one of `ftcontrol.controllers.CONTROLLERS` (default ``proposed``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from ftcontrol.controllers import CONTROLLERS

    p.add_argument("--controller", default="proposed", metavar="NAME", help=f"one of: {', '.join(CONTROLLERS)} (default: proposed)")


def output(p: argparse.ArgumentParser, what: str, *, metavar: str = "DIR", default: Optional[str] = None,
           required: bool = False, overwrite: str = "replace existing output files (default: refuse them)") -> None:
    """``--out`` and its ``--overwrite``: nothing existing is replaced without the second.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        Help of ``--out``: what is written there.
    metavar : str
        ``DIR`` or a file name such as ``NEW.toml``.
    default : str, optional
        Default of ``--out`` (None: nothing is written without it).
    required : bool
        Whether ``--out`` must be given.
    overwrite : str
        Help of ``--overwrite``: what it allows to be replaced.
    """
    p.add_argument("--out", default=default, required=required, metavar=metavar, help=what)
    p.add_argument("--overwrite", action="store_true", help=overwrite)


def output_format(p: argparse.ArgumentParser, choices: Sequence[str] = ("table", "json"), what: str = "output") -> None:
    """``--format`` (``dest="fmt"``), the first choice being the default.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    choices : sequence of str
        The formats the command prints, default first.
    what : str
        What is formatted, for the help (``"metrics output"``).
    """
    p.add_argument("--format", choices=tuple(choices), default=choices[0], dest="fmt", help=f"{what} format (default: {choices[0]})")


def bound(p: argparse.ArgumentParser, what: str) -> None:
    """``--bound {star,L1}``: which certified settling-time bound, ``T*`` (default) or ``T_L1``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        The rest of the help after "bound": what the command does with it.
    """
    p.add_argument("--bound", choices=("star", "L1"), default="star", help=f"bound {what} (default star)")


def settling_time(p: argparse.ArgumentParser, what: str, required: bool = False, metavar: Optional[str] = None) -> None:
    """``--settling-time``: a budget in seconds, ``> 0`` (default None).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        Help: what the budget is compared with.
    required : bool
        Whether the option must be given (``tune``).
    metavar : str, optional
        Its placeholder in the usage line (``T``).
    """
    p.add_argument("--settling-time", type=number(POSITIVE), default=None, required=required, metavar=metavar, help=what)


def radius(p: argparse.ArgumentParser, what: str, default: Optional[float] = None, allowed: Range = NONNEGATIVE) -> None:
    """``--radius R``: a ball of initial states around ``x0`` (state units).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        Help, with the command's range and default.
    default : float, optional
        None makes ``--radius`` required.
    allowed : symbolic.problem.schema.Range
        The admissible radii (``>= 0``, or ``> 0`` where a ball must not be a point).
    """
    p.add_argument("--radius", type=number(allowed), default=default, required=default is None, metavar="R", help=what)


def runs(p: argparse.ArgumentParser, what: str, low: int = 1, default: Optional[int] = None, option: str = "--runs") -> None:
    """``--runs N`` (or another spelling): a number of simulations ``>= low``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        Help: what is counted.
    low : int
        The smallest allowed count.
    default : int, optional
        None makes the option required.
    option : str
        The spelling, e.g. ``--falsify-runs`` (``dest`` follows it).
    """
    p.add_argument(option, type=whole(low), default=default, required=default is None, metavar="N", help=what)


def seed(p: argparse.ArgumentParser, what: str = "root entropy of the initial states (default: 0)") -> None:
    """``--seed S``: a whole number ``>= 0`` (default 0); the same seed gives the same result.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    what : str
        Help: what the seed draws.
    """
    p.add_argument("--seed", type=whole(0), default=0, metavar="S", help=what)


def progress(p: argparse.ArgumentParser) -> None:
    """``--no-progress``: no progress bar.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def batch(p: argparse.ArgumentParser) -> None:
    """The options of a batch (``montecarlo``, ``sweep``): problem, controller, seed, executor, ``--out``.

    Run ``i`` starts from ``SeedSequence(--seed, spawn_key=(i,))``, so the table does
    not depend on ``--workers``, the scheduler or the order chunks finish; see
    `ftcontrol.monte_carlo`. Give the command `BATCH_CONFLICTS` as its ``CONFLICTS``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser of ``montecarlo`` or ``sweep``.
    """
    problem(p)
    controller(p)
    seed(p)
    p.add_argument("--workers", type=whole(1), default=None, metavar="W",
                   help="local threads (or processes with --scheduler processes); default: all cores. "
                        "Not with a Dask scheduler address (the cluster has its own workers)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786), or 'processes' for a local process pool; "
                        "default: run in this process")
    p.add_argument("--chunk-size", type=whole(1), default=64, metavar="RUNS", help="runs per task and per chunk file (default: 64)")
    output(p, "output directory (new or empty, or this batch's with --resume)", required=True,
           overwrite="replace the batch in DIR (a directory with other files is never touched)")
    p.add_argument("--resume", action="store_true", help="complete the batch in DIR: rerun only missing or failed chunks "
                                                         "(each done chunk is checked against its recorded SHA-256)")
    p.add_argument("--vector-math", choices=("exact", "libmvec"), default="libmvec",
                   help="how sin/cos/pow are evaluated. libmvec (default): SIMD lanes with glibc's vector "
                        "functions, the arithmetic 'ftcontrol simulate' uses too, so every row is bit-identical to "
                        "'simulate' from its x0. exact: scalar libm, about 3x more CPU per run; each libmvec call is "
                        "within 4 ulp of it, so the two may differ by a few events of thousands. Both are "
                        "deterministic for a given machine and seed and the same for any --workers; the choice is part "
                        "of the batch configuration, so --resume never mixes the two")
    progress(p)


#: ``CONFLICTS`` of a batch command (checked by `ftcontrol.cli.check_usage`).
BATCH_CONFLICTS = (("--resume", "--overwrite", "--resume completes the batch in DIR, --overwrite replaces it"),)


def debug(p: argparse.ArgumentParser) -> None:
    """``--debug``, which every command has: on failure, the traceback too.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The top-level parser or a subcommand's; nothing is added when it has ``--debug``.
    """
    if "--debug" not in p._option_string_actions:
        p.add_argument("--debug", action="store_true", help="on failure, print the Python traceback too")


__all__ = ["BATCH_CONFLICTS", "NONNEGATIVE", "POSITIVE", "UNIT_INTERVAL", "batch", "bound", "controller", "debug", "number", "output", "output_format",
           "parser", "problem", "progress", "radius", "runs", "seed", "settling_time", "whole"]
