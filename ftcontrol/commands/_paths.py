"""Check output locations before any work starts, so a bad ``--out`` costs nothing.

A run that has computed for a minute and then fails on ``--out`` with a traceback is
the worst outcome; these checks raise `symbolic.errors.InputError` (exit 2) first.
"""
from __future__ import annotations

import os
from pathlib import Path

from symbolic.errors import InputError


def output_directory(path, option: str = "--out") -> Path:
    """Create (if needed) and return a writable output directory.

    Parameters
    ----------
    path : str or path-like
        The directory the command will write into.
    option : str
        The command-line option named in errors.

    Raises
    ------
    InputError
        If the path exists and is not a directory, or cannot be created or written.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError(option, f"{out} exists and is not a directory; give a directory to write into")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, f"cannot create the directory {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(option, f"the directory {out} is not writable")
    return out


def output_file(path, option: str = "--out") -> Path:
    """Return ``path`` after checking that its directory exists and is writable.

    Parameters
    ----------
    path : str or path-like
        The file the command will write (atomically).
    option : str
        The command-line option named in errors.

    Raises
    ------
    InputError
        If the path is a directory, or its parent is missing or not writable.
    """
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise InputError(option, f"{out} is a directory; give a file name such as {out / 'tuned.toml'}")
    if not parent.is_dir():
        raise InputError(option, f"the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(option, f"the directory {parent} is not writable")
    return out
