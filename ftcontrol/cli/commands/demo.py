"""``ftcontrol demo``: the main job of ``make demo``; reproduces the manipulator study and prints where the report is."""
from __future__ import annotations

import argparse
import sys
import time


def add_parser(subparsers, name: str, helptext: str) -> argparse.ArgumentParser:
    """Register ``demo``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
    name : str
        The subcommand name.
    helptext : str
        One-line help.
    """
    desc = ("Run `ftcontrol reproduce manipulator --out DIR/manipulator`: the paper's two-link manipulator under five "
            "controllers and the paper's theta sign, with figures and report.md (well under a minute).")
    p = subparsers.add_parser(name, help=helptext, description=desc)
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default: ./out)")
    p.add_argument("--overwrite", action="store_true", help="replace the results of an earlier demo in DIR/manipulator/")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the manipulator reproduction and print the report's path and a summary.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of `add_parser`.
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
