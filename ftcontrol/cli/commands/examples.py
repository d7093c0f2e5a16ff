"""``ftcontrol examples``: list the example problem files, or copy them into a directory.

The files of the repository's ``examples/`` folder are package data of `ftcontrol`
(``ftcontrol/examples`` in the source tree is a link to it), so the README's commands,
which read ``examples/*.toml``, work after ``pip install ftcontrol`` too:
``ftcontrol examples --to examples`` first.
"""
from __future__ import annotations

import argparse

from .. import options

EPILOG = """\
example:
  ftcontrol examples --to examples
  ftcontrol check examples/example.toml

A file already in DIR with the same content is left as it is; a different one is
refused (nothing is copied) unless --overwrite.
exit codes: 0 listed or copied; 2 bad input or usage (an existing, different file).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``examples``'s options to its parser.

    ``--to DIR`` (copy instead of list) and ``--overwrite``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``examples`` subparser.
    """
    p.add_argument("--to", metavar="DIR", default=None, help="copy the example files into DIR (created if missing); "
                                                             "default: list them")
    p.add_argument("--overwrite", action="store_true", help="replace files in DIR that differ from the examples (default: refuse them)")


def shipped() -> dict:
    """The example problem files installed with ftcontrol: ``{file name: bytes}``, sorted by name.

    Returns
    -------
    dict
        Every ``*.toml`` of the package's ``examples`` data folder.
    """
    from importlib.resources import files

    folder = files("ftcontrol") / "examples"
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir(), key=lambda f: f.name) if f.name.endswith(".toml")}


def _summary(data: bytes) -> str:
    """The first comment line of a problem file (its description)."""
    for line in data.decode("utf-8").splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
    return ""


def run(args: argparse.Namespace) -> int:
    """List the example files, or copy them into ``--to`` (every target checked first).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``to`` (None: list) and ``overwrite``.

    Returns
    -------
    int
        0 when listed or copied.
    """
    from pathlib import Path

    from symbolic.files import atomic_write

    from ..paths import OutputPlan

    examples = shipped()
    if args.to is None:
        width = max(map(len, examples))
        print("".join(f"{name.ljust(width)}  {_summary(data)}\n" for name, data in examples.items()), end="")
        print("copy them with: ftcontrol examples --to DIR")
        return 0
    out = Path(args.to)
    same = [n for n, data in examples.items() if (out / n).is_file() and (out / n).read_bytes() == data]
    plan = OutputPlan(overwrite=args.overwrite)
    todo = {n: data for n, data in examples.items() if n not in same}
    plan.directory(out, "--to", list(todo))  # refuses a different existing file before anything is written
    for name, data in todo.items():
        atomic_write(out / name, lambda fh, data=data: fh.write(data))
        print(f"wrote {out / name}")
    for name in same:
        print(f"{out / name} is already there (identical)")
    return 0
