"""Output files: atomic writes and the checks made before anything is written.

A file appears under its name only when it is complete (temporary file in the same
directory, fsync, `os.replace`), and with the permissions a plain ``open()`` would give
(0666 less the umask), not the 0600 of `tempfile.mkstemp`.

`probe_directory` finds out whether a place accepts a new file by creating and removing
one: permission bits say nothing to root, and only a write finds a read-only mount.
`special_file` names FIFOs, devices and sockets, which are neither read as problem files
nor written as results (a FIFO blocks, ``/dev/zero`` never ends).
"""
from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable, Optional, Union

from .errors import InputError


def special_file(path: Union[str, os.PathLike]) -> Optional[str]:
    """``"a FIFO (named pipe)"``, ``"a device"`` or ``"a socket"`` for such a path, else None.

    Parameters
    ----------
    path : str or path-like
        Any path; a missing one is not special.
    """
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return None


def probe_directory(directory: Union[str, os.PathLike], field: str, source: Optional[str] = None) -> Path:
    """Refuse ``directory`` (or its nearest existing ancestor) unless a new file can be made there.

    Nothing is left behind: the probe file is removed, and a missing directory is not
    created (a refused run must not leave an empty output directory).

    Parameters
    ----------
    directory : str or path-like
        Where something will be written; need not exist yet.
    field : str
        The option or argument named in errors (``--out``, ``out``).
    source : str, optional
        Where the request came from, for messages.

    Returns
    -------
    pathlib.Path
        The existing directory that was probed.

    Raises
    ------
    InputError
        When a component of the path is a file, or creating the probe fails
        (read-only file system, permission denied, no space left, ...).
    """
    base = Path(os.path.abspath(directory))
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise InputError(field, f"{base} is a file, so {directory} cannot be a directory", source)
    try:
        fd, probe = tempfile.mkstemp(dir=base, prefix=".ftcontrol-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(field, f"cannot write into {base}: {exc.strerror or exc}", source) from None
    return base


def atomic_write(target: Union[str, os.PathLike], write: Callable[[BinaryIO], object]) -> Path:
    """Write through ``write(fh)`` into a temporary file, then move it onto ``target``.

    Parameters
    ----------
    target : str or path-like
        The destination; its directory is created if missing. An existing file is
        replaced only once the new one is complete.
    write : callable
        Called with a binary file object; whatever it writes becomes the file.

    Returns
    -------
    pathlib.Path
        ``target``.

    Raises
    ------
    BaseException
        Whatever ``write`` raises; the temporary file is removed and an existing
        ``target`` is left untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target


__all__ = ["atomic_write", "probe_directory", "special_file"]
