"""Atomic file writes, shared by every package that writes user-visible files.

A file appears under its name only when it is complete (temporary file in the same
directory, fsync, `os.replace`), and with the permissions a plain ``open()`` would give
(0666 less the umask), not the 0600 of `tempfile.mkstemp`.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable, Union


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


__all__ = ["atomic_write"]
