"""``ftcontrol explore``: the interactive explorer in the browser (needs ``ftcontrol[explore]``).

The parser imports nothing heavy, so ``--help`` works without the extra; running
without Panel installed is exit 2 with the install command.
"""
from __future__ import annotations

import argparse
import importlib.util

EPILOG = """\
The page shows, live for the settings on screen: the check verdict with the
failing rows and the bounds T_L1, T* and T(phi); the derived law in LaTeX; the
simulated response (tracking, errors, input against its limit, theta, events)
and its metrics; a small Monte Carlo of settling time against the bound. It
saves the settings as a problem file (never overwriting without the box ticked)
and shows the CLI command that reproduces them.

The server listens on 127.0.0.1 only. Ctrl-C or SIGTERM stops it (exit 0).
exit codes: 0 stopped cleanly; 2 bad input (problem, port) or the extra missing.
"""


def add_parser(subparsers, name: str, helptext: str) -> argparse.ArgumentParser:
    """Register ``explore`` with its options.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``ArgumentParser.add_subparsers``.
    name : str
        The subcommand's name.
    helptext : str
        One-line help shown in ``ftcontrol --help``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser.
    """
    p = subparsers.add_parser(name, help=helptext, description=helptext, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("problem", metavar="PROBLEM", nargs="?", default="manipulator",
                   help="a problem file (.toml) or a built-in problem name (default: manipulator)")
    p.add_argument("--port", type=int, default=5006, help="TCP port on 127.0.0.1 (default 5006; 0 picks a free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open the page in a browser (print its address only)")
    return p


def run(args: argparse.Namespace) -> int:
    """Serve the explorer until Ctrl-C/SIGTERM.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the parser made by `add_parser`.

    Returns
    -------
    int
        0 after a clean stop.

    Raises
    ------
    symbolic.errors.InputError
        A bad problem or port, or Panel not installed (exit code 2).
    """
    from symbolic.errors import InputError

    if importlib.util.find_spec("panel") is None:
        raise InputError("explore", "needs the optional extra: pip install 'ftcontrol[explore]' (Panel)")
    from ftcontrol.explore.server import serve

    return serve(args.problem, port=args.port, open_browser=not args.no_browser)
