"""Check every output location before any work starts, so a bad ``--out`` costs nothing.

A run that has computed for a minute and then fails on ``--out`` with a traceback is
the worst outcome; these checks raise `symbolic.errors.InputError` (exit 2) first.

`OutputPlan` collects every file a command is going to write and checks them
together: each target is not a directory, not a FIFO, device or socket, not one of
the command's input files, and not an existing file unless ``--overwrite`` was
given; its directory (or the nearest existing ancestor, for a directory still to be
made) must accept a new file. That last check *creates and removes a probe file*:
permission bits say nothing to root, and only a write finds a read-only mount
(EROFS). Nothing else is created: a refused run leaves no empty ``--out`` behind;
the directories are made by the atomic writes themselves.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Sequence

from symbolic.errors import InputError
from symbolic.files import probe_directory, special_file


class OutputPlan:
    """Every file a command will write, checked before any work.

    Parameters
    ----------
    overwrite : bool
        Whether existing files may be replaced (``--overwrite``).
    inputs : iterable of path-like
        The command's input files; no output may be one of them.
    """

    def __init__(self, overwrite: bool = False, inputs: Iterable = ()):
        self.overwrite = bool(overwrite)
        self.inputs = [Path(p) for p in inputs if p is not None and Path(p).is_file()]
        self.targets: list = []

    def file(self, path, option: str, make_parent: bool = False) -> Path:
        """Check one output file and add it to the plan.

        Parameters
        ----------
        path : str or path-like
            The file to be written (atomically).
        option : str
            The command-line option named in errors.
        make_parent : bool
            Whether a missing parent directory will be made (an output directory);
            otherwise it is refused (a mistyped path is more likely than a wish).

        Returns
        -------
        pathlib.Path
        """
        out = Path(path)
        if out.is_dir():
            raise InputError(option, f"{out} is a directory; give a file name")
        kind = special_file(out)
        if kind:
            raise InputError(option, f"{out} is {kind}; give a regular file to write")
        for src in self.inputs:
            if out.exists() and os.path.samefile(out, src):
                raise InputError(option, f"{out} is the input file {src}; write the result to another file")
        if out.exists() and not self.overwrite:
            raise InputError(option, f"{out} exists; pass --overwrite to replace it, or choose another name")
        if out in self.targets:
            raise InputError(option, f"{out} would be written twice by this command")
        parent = out.parent if str(out.parent) else Path(".")
        if not make_parent and not parent.is_dir():
            raise InputError(option, f"the directory {parent} does not exist")
        probe_directory(parent, option)
        self.targets.append(out)
        return out

    def directory(self, path, option: str, files: Sequence[str] = ()) -> Path:
        """Check an output directory and the ``files`` the command will write into it.

        The directory is not created here (a refused run must leave nothing behind).

        Parameters
        ----------
        path : str or path-like
        option : str
            The command-line option named in errors.
        files : sequence of str
            Names of the files to be written inside.

        Returns
        -------
        pathlib.Path
        """
        out = Path(path)
        if out.exists() and not out.is_dir():
            raise InputError(option, f"{out} exists and is not a directory; give a directory to write into")
        probe_directory(out, option)
        for name in files:
            self.file(out / name, option, make_parent=True)
        return out


def fresh_directories(paths: Sequence, option: str, overwrite: bool) -> None:
    """Refuse directories that already hold files unless ``overwrite`` (commands that write a tree of results).

    Parameters
    ----------
    paths : sequence of path-like
        The directories the command will fill.
    option : str
        The command-line option named in errors.
    overwrite : bool
        ``--overwrite`` was given.
    """
    for d in map(Path, paths):
        if d.exists() and not d.is_dir():
            raise InputError(option, f"{d} exists and is not a directory")
        if d.is_dir() and any(d.iterdir()) and not overwrite:
            raise InputError(option, f"{d} already holds results; pass --overwrite to replace them, or choose another --out")
        probe_directory(d, option)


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
    probe_directory(out, option)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, f"cannot create the directory {out}: {exc.strerror or exc}") from None
    return out


def output_file(path, option: str = "--out") -> Path:
    """Return ``path`` after checking that its directory exists and accepts a new file.

    Parameters
    ----------
    path : str or path-like
        The file the command will write (atomically).
    option : str
        The command-line option named in errors.

    Raises
    ------
    InputError
        If the path is a directory, a FIFO or device, or its parent is missing or
        not writable.
    """
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise InputError(option, f"{out} is a directory; give a file name such as {out / 'tuned.toml'}")
    kind = special_file(out)
    if kind:
        raise InputError(option, f"{out} is {kind}; give a regular file to write")
    if not parent.is_dir():
        raise InputError(option, f"the directory {parent} does not exist")
    probe_directory(parent, option)
    return out
