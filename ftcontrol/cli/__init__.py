"""The ``ftcontrol`` command line.

Each subcommand lives in its own module under `ftcontrol.cli.commands` (the protocol
is described there); the options several commands share are built by
`ftcontrol.cli.options`. Modules are imported only when their command runs, so
``ftcontrol check`` does not pay for CasADi or Matplotlib.

Exit codes: 0 success; 1 a check failed (``check``) or a run diverged; 2 bad input or
usage; 3 the machine refused (disk full, read-only file system, permission denied, a
broken C compiler); 70 an internal error (a bug); 130 interrupted (Ctrl-C). Every
failure is one line on stderr; ``--debug`` adds the traceback.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from typing import Optional, Sequence

from .reporting import EXIT_ENVIRONMENT, EXIT_INTERNAL, EXIT_INTERRUPTED, failure, warnings_as_lines

#: name -> (module, one-line help). Order is the order shown by ``--help``.
COMMANDS = {
    "derive": ("ftcontrol.cli.commands.derive", "derive the fixed-time controller of a problem; print LaTeX, emit C"),
    "check": ("ftcontrol.cli.commands.check", "verify gain conditions and settling-time bounds before simulating"),
    "tune": ("ftcontrol.cli.commands.tune", "propose the smallest gains that meet a settling-time budget"),
    "simulate": ("ftcontrol.cli.commands.simulate", "simulate the sampled-data closed loop and report metrics"),
    "reproduce": ("ftcontrol.cli.commands.reproduce", "reproduce the paper's study and write a report"),
    "montecarlo": ("ftcontrol.cli.commands.montecarlo", "Monte Carlo over initial conditions"),
    "sweep": ("ftcontrol.cli.commands.sweep", "sweep design parameters over a grid"),
    "explore": ("ftcontrol.cli.commands.explore", "explore gains, bounds and responses interactively in the browser"),
    "demo": ("ftcontrol.cli.commands.demo", "the main job of `make demo`"),
    "export": ("ftcontrol.cli.commands.export", "write the complete controller tick as embeddable C (NAME.h, NAME.c)"),
    "falsify": ("ftcontrol.cli.commands.falsify", "search initial states for a run that breaks the certified settling time"),
    "examples": ("ftcontrol.cli.commands.examples", "list the example problem files, or copy them into a directory"),
}

DESCRIPTION = """\
ftcontrol: fixed-time, event-triggered control of uncertain nonlinear
strict-feedback systems.

Write a plant in a TOML problem file (or pick a built-in model), then:
  ftcontrol derive PROBLEM.toml --latex      derive the controller
  ftcontrol check PROBLEM.toml               verify its guarantees
  ftcontrol simulate PROBLEM.toml --plot     simulate the sampled-data loop

Exit codes: 0 success, 1 a verification failed or a run diverged, 2 bad input
or usage, 3 the machine refused (disk full, read-only, permission denied, a
broken C compiler), 70 an internal error, 130 interrupted. Every failure is one
line on stderr; add --debug to any command for the traceback.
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
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"ftcontrol {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, helptext) in _available().items():
        if load_all:
            _register(sub, name, module, helptext)
    return parser


_PARSERS: dict = {}


def _register(sub, name: str, module: str, helptext: str) -> None:
    """Add one subcommand's parser (the module's ``add_arguments``), plus ``--debug``."""
    from . import options

    command = importlib.import_module(module)
    p = options.parser(sub, name, helptext, getattr(command, "DESCRIPTION", None), getattr(command, "EPILOG", None))
    command.add_arguments(p)
    options.debug(p)
    _PARSERS[name] = p


def _given(p: argparse.ArgumentParser, argv: Sequence[str]) -> dict:
    """How often each single-valued option appears in ``argv`` (``--opt v``, ``--opt=v``, a unique prefix)."""
    counts: dict = {}
    longs = [o for o in p._option_string_actions if o.startswith("--")]
    for arg in argv:
        if arg == "--":
            break
        if not arg.startswith("-") or arg == "-":
            continue
        opt = arg.split("=", 1)[0]
        if opt not in p._option_string_actions and opt.startswith("--"):
            matches = [o for o in longs if o.startswith(opt)]
            opt = matches[0] if len(matches) == 1 else opt
        action = p._option_string_actions.get(opt)
        if action is not None:
            counts[action] = counts.get(action, 0) + 1
    return counts


def check_usage(p: argparse.ArgumentParser, argv: Sequence[str], conflicts=()) -> None:
    """Refuse what argparse accepts silently: a single-valued option given twice, and declared conflicts.

    argparse keeps the last of ``--format json --format table`` and says nothing; a
    command module may declare ``CONFLICTS = (("--a", "--b", "why"), ...)``, options
    that must not be given together (``check --compare`` with ``--mode``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    argv : sequence of str
        The command line after the subcommand.
    conflicts : sequence of tuple
        ``(option, option, reason)`` triples.
    """
    counts = _given(p, argv)
    repeatable = (argparse._AppendAction, argparse._AppendConstAction, argparse._CountAction, argparse._HelpAction)
    for action, n in counts.items():
        if n > 1 and not isinstance(action, repeatable):
            p.error(f"argument {'/'.join(action.option_strings)}: given {n} times; give it once")
    for a, b, why in conflicts:
        given = {o for act in counts for o in act.option_strings}
        if a in given and b in given:
            p.error(f"{a} and {b} cannot be combined: {why}")


def _parser_for(argv: Sequence[str]) -> argparse.ArgumentParser:
    """A parser that imports only the subcommand being run (keeps start-up fast)."""
    cmds = _available()
    first = next((a for a in argv if not a.startswith("-")), None)
    if first in cmds:
        parser = argparse.ArgumentParser(prog="ftcontrol", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
        sub = parser.add_subparsers(dest="command", metavar="COMMAND")
        module, helptext = cmds[first]
        _register(sub, first, module, helptext)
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
        for an `InputError`; `EXIT_ENVIRONMENT` for an OS error (disk full,
        read-only file system, permission denied) or a failed C compilation;
        `EXIT_INTERNAL` for any other exception; `EXIT_INTERRUPTED` on Ctrl-C.
        Each is one line on stderr (with the traceback under ``--debug``), and so
        is every warning the command emits (`warnings_as_lines`).
        Usage errors and ``--help`` exit through argparse's `SystemExit`.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser_for(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    module = importlib.import_module(COMMANDS[args.command][0])
    if _PARSERS.get(args.command) is not None:
        rest = argv[argv.index(args.command) + 1:] if args.command in argv else argv
        check_usage(_PARSERS[args.command], rest, getattr(module, "CONFLICTS", ()))
    try:
        with warnings_as_lines(f"ftcontrol {args.command}", getattr(args, "debug", False)):
            return int(module.run(args) or 0)
    except BaseException as exc:  # every failure becomes one line and an exit code
        if isinstance(exc, SystemExit):
            raise
        code, line = failure(exc)
        if getattr(args, "debug", False) and not isinstance(exc, KeyboardInterrupt):
            import traceback

            traceback.print_exception(type(exc), exc, exc.__traceback__, file=sys.stderr)
        print(f"ftcontrol {args.command}: {line}", file=sys.stderr)
        return code


__all__ = ["COMMANDS", "EXIT_ENVIRONMENT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "build_parser", "check_usage", "failure", "main"]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
