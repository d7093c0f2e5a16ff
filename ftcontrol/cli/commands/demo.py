"""``ftcontrol demo``: the main job of ``make demo``; reproduces the manipulator study and prints where the report is."""
from __future__ import annotations

import argparse
import time

from .. import options


DESCRIPTION = """\
Run `ftcontrol reproduce manipulator --out DIR/manipulator`: the paper's two-link
manipulator under five controllers and the paper's theta sign, with figures and
report.md (well under a minute).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``demo``'s options to its parser.

    Only ``--out DIR`` (default ``out``) and ``--overwrite``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``demo`` subparser.
    """
    options.output(p, "output directory (default: ./out)", default="out",
                   overwrite="replace the results of an earlier demo in DIR/manipulator/")


def run(args: argparse.Namespace) -> int:
    """Run the manipulator reproduction and print the report's path and a summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``out`` and ``overwrite``.

    Returns
    -------
    int
        0 when done.
    """
    from pathlib import Path

    from ftcontrol.reproduction.manipulator import manipulator

    from ..paths import fresh_directories, output_directory

    fresh_directories([Path(args.out) / "manipulator"], "--out", args.overwrite)  # before any work
    out = output_directory(Path(args.out))
    t0 = time.perf_counter()
    res = manipulator(out / "manipulator", quick=False, progress_bar=True)
    m = res["metrics"]
    print("events (10 s at 1 ms): " + ", ".join(f"{n} {m[n]['events']}" for n in m))
    print(f"done in {time.perf_counter() - t0:.1f} s")
    print(f"report: {res['report']}")
    return 0
