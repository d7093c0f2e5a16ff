"""``ftcontrol explore``: the interactive explorer in the browser (needs ``ftcontrol[explore]``).

The parser imports nothing heavy, so ``--help`` works without the extra; running
without Panel installed is exit 2 with the install command.
"""
from __future__ import annotations

import argparse
import importlib.util

from .. import options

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


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``explore``'s options to its parser.

    An optional ``PROBLEM`` (default ``manipulator``), ``--port`` and ``--no-browser``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``explore`` subparser.
    """
    options.problem(p, default="manipulator")
    p.add_argument("--port", type=int, default=5006, help="TCP port on 127.0.0.1 (default 5006; 0 picks a free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open the page in a browser (print its address only)")


def run(args: argparse.Namespace) -> int:
    """Serve the explorer until Ctrl-C/SIGTERM.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``port`` and ``no_browser``.

    Returns
    -------
    int
        0 after a clean stop; a bad problem or port, or Panel not installed, is an
        `InputError` (exit 2).
    """
    from symbolic.errors import InputError

    if importlib.util.find_spec("panel") is None:
        raise InputError("explore", "needs the optional extra: pip install 'ftcontrol[explore]' (Panel)")
    from ftcontrol.explore.server import serve

    return serve(args.problem, port=args.port, open_browser=not args.no_browser)
