"""The ``ftcontrol`` command line.

Each subcommand lives in its own module under `ftcontrol.commands` and exposes
``add_parser(subparsers)`` and ``run(args) -> int``. Modules are imported only when
their command runs, so ``ftcontrol check`` does not pay for CasADi or Matplotlib.

Exit codes: 0 success; 1 a check failed (``check``); 2 bad input or usage.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from typing import Optional, Sequence

#: name -> (module, one-line help). Order is the order shown by ``--help``.
COMMANDS = {
    "derive": ("ftcontrol.commands.derive", "derive the fixed-time controller of a problem; print LaTeX, emit C"),
    "check": ("ftcontrol.commands.check", "verify gain conditions and settling-time bounds before simulating"),
    "tune": ("ftcontrol.commands.tune", "propose the smallest gains that meet a settling-time budget"),
    "simulate": ("ftcontrol.commands.simulate", "simulate the sampled-data closed loop and report metrics"),
    "reproduce": ("ftcontrol.commands.reproduce", "reproduce the paper's study and write a report"),
    "montecarlo": ("ftcontrol.commands.montecarlo", "Monte Carlo over initial conditions"),
    "sweep": ("ftcontrol.commands.sweep", "sweep design parameters over a grid"),
    "demo": ("ftcontrol.commands.demo", "the main job of `make demo`"),
}

DESCRIPTION = """\
ftcontrol: fixed-time, event-triggered control of uncertain nonlinear
strict-feedback systems.

Write a plant in a TOML problem file (or pick a built-in model), then:
  ftcontrol derive PROBLEM.toml --latex      derive the controller
  ftcontrol check PROBLEM.toml               verify its guarantees
  ftcontrol simulate PROBLEM.toml --plot     simulate the sampled-data loop

Exit codes: 0 success, 1 a verification failed, 2 bad input or usage.
"""


def _available() -> dict:
    out = {}
    for name, (module, helptext) in COMMANDS.items():
        spec = importlib.util.find_spec(module)
        if spec is not None:
            out[name] = (module, helptext)
    return out


def build_parser(load_all: bool = True) -> argparse.ArgumentParser:
    """Build the argument parser (all subcommands, for ``--help`` and the docs).

    Parameters
    ----------
    load_all : bool
        Import every installed subcommand module and register its parser; with
        False no subcommand is registered (only ``--version`` and ``--help``).

    Returns
    -------
    argparse.ArgumentParser
        The ``ftcontrol`` parser.
    """
    parser = argparse.ArgumentParser(
        prog="ftcontrol", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"ftcontrol {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, helptext) in _available().items():
        if load_all:
            importlib.import_module(module).add_parser(sub, name, helptext)
    return parser


def _parser_for(argv: Sequence[str]) -> argparse.ArgumentParser:
    """A parser that imports only the subcommand being run (keeps start-up fast)."""
    cmds = _available()
    first = next((a for a in argv if not a.startswith("-")), None)
    if first in cmds:
        parser = argparse.ArgumentParser(prog="ftcontrol", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
        sub = parser.add_subparsers(dest="command", metavar="COMMAND")
        module, helptext = cmds[first]
        importlib.import_module(module).add_parser(sub, first, helptext)
        return parser
    return build_parser()


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``ftcontrol`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The subcommand's exit code; 2 without a subcommand (help is printed) or
        for an `InputError` (printed as one line on stderr); 130 on Ctrl-C.
        Usage errors and ``--help`` exit through argparse's `SystemExit`.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser_for(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    from symbolic.errors import InputError

    module = importlib.import_module(COMMANDS[args.command][0])
    try:
        return int(module.run(args) or 0)
    except InputError as exc:
        print(f"ftcontrol {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
