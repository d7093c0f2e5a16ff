"""``ftcontrol export``: write the complete controller tick as embeddable C (`ftcontrol.export`).

Imports CasADi only when it runs (the CLI loads this module for ``--help``).
"""
from __future__ import annotations

import argparse
import sys

from .. import options

DESCRIPTION = """\
Write the complete controller of a problem as plain C99 for an embedded target:
one call of NAME_step per sample runs the whole controller tick of ftcontrol
simulate (observer output, u*, the event trigger with its state, hold,
saturation, and the observer update with the applied command). The C is
CasADi's code generation of the same Function the simulator runs; it needs
only libm: no heap, no mutable globals, every symbol starts with NAME_, so
several controllers link into one program. The network delay is the plant's
business, not the controller's.

files written into DIR:
  NAME.h        the contract: NAME_real, NAME_NX, NAME_NU, NAME_NREF,
                NAME_SAMPLE_TIME, NAME_state, NAME_init, NAME_step; units,
                gains and the problem hash in its comments
  NAME.c        finiteness checks and the state commit around the tick
  NAME_tick.c   the CasADi-generated tick (NAME_tick.h: its declarations)
"""

EPILOG = """\
build:  cc -std=c99 -O2 -c DIR/NAME.c DIR/NAME_tick.c  (link with -lm)
Python: ftcontrol.export.load(DIR) compiles and drives it through ctypes.
See docs/how-to/export-c.md for a complete firmware main loop.

exit codes: 0 success; 2 bad input or usage (the message names the option
or the file and field).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``export``'s options to its parser.

    ``PROBLEM``, ``--target``, ``--prefix NAME``, ``--precision``, ``--reference`` and the
    required ``--out DIR``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``export`` subparser.
    """
    options.problem(p)
    p.add_argument("--target", default="c", choices=("c",), help="what to write; only c (the default)")
    p.add_argument("--prefix", required=True, metavar="NAME",
                   help="C prefix of every symbol and file name: a letter, then letters, digits or '_' (e.g. arm_ctl)")
    p.add_argument("--precision", default="double", choices=("double", "float"),
                   help="NAME_real: double (default) or float, for targets without a double FPU")
    p.add_argument("--reference", default="compiled", choices=("compiled", "input"),
                   help="compiled: y_r(t) and its derivatives are computed inside from t (default); "
                        "input: NAME_step reads y_r and its first n derivatives per channel from ref")
    options.output(p, "directory to create (refused if it exists, unless --overwrite)", required=True,
                   overwrite="replace the controller's files in an existing DIR")


def run(args: argparse.Namespace) -> int:
    """Check every option, export, print the files written.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``prefix``, ``precision``, ``reference``, ``out``
        and ``overwrite``.

    Returns
    -------
    int
        0 on success. A derivation that fails raises `DerivationError` (exit 2).
    """
    from symbolic.problem.file import load_problem

    from ftcontrol.export import check_prefix, export_c
    from ftcontrol.export.writer import check_output

    # Every option is checked before the problem is loaded or anything is derived
    # (argparse has checked --target, --precision and --reference against their choices).
    check_prefix(args.prefix)
    out = check_output(args.out, args.overwrite)
    problem = load_problem(args.problem)
    written = export_c(problem, out, args.prefix, args.precision, args.reference, args.overwrite)
    if problem.simulation.delay:
        print(f"note: simulation.delay = {problem.simulation.delay:g} s is not part of the exported controller "
              "(the network is the plant's business); see the header", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
