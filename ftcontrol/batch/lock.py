"""One batch per output directory at a time.

Two batches writing into one directory mix their chunks silently (one trial left one
batch's ``results.npz`` holding 36 of 48 rows of the other). `DirectoryLock` makes the
second one fail at once with the holder's PID.

The lock is ``DIR/.ftcontrol.lock``, held with ``fcntl.flock``: the kernel drops the
lock when its process dies, however it dies, so a lock file left by a killed batch is
*stale* by construction and is taken over (with a note naming the dead PID). The
file's content (PID, host, start time) is only for the message. After taking the
lock, the holder checks that the file it locked is still the one at that path, so a
file removed and recreated meanwhile cannot be held by two processes.
"""
from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Optional

from symbolic.errors import InputError

#: Name of the lock file inside a batch directory.
LOCK_NAME = ".ftcontrol.lock"


class DirectoryLock:
    """An exclusive, non-blocking lock on a batch directory.

    Parameters
    ----------
    directory : str or path-like
        The batch directory (created if missing).
    field : str
        The argument named in errors (``out``).

    Examples
    --------
    >>> with DirectoryLock(path):          # doctest: +SKIP
    ...     run_the_batch()
    """

    def __init__(self, directory, field: str = "out"):
        self.directory = Path(directory)
        self.path = self.directory / LOCK_NAME
        self.field = field
        self._fd: Optional[int] = None
        #: The PID of a dead holder whose lock was taken over, if any.
        self.stale_pid: Optional[int] = None

    def acquire(self) -> "DirectoryLock":
        """Take the lock or raise.

        Returns
        -------
        DirectoryLock
            ``self``.

        Raises
        ------
        InputError
            ``out``: another living process holds the lock (its PID is named).
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read(fd)
                os.close(fd)
                pid = holder.get("pid", "?")
                host = holder.get("host", "?")
                raise InputError(self.field, f"{self.directory} is in use by another batch (process {pid} on {host}, "
                                             f"lock file {self.path}); wait for it to finish, or choose another directory") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # removed (by its holder's release) while we waited: lock the new one
                os.close(fd)
                continue
            old = _read(fd)
            if old.get("pid") and old.get("pid") != os.getpid():
                self.stale_pid = old.get("pid")
                print(f"note: {self.path} was left by process {self.stale_pid}, which is no longer running; taking it over",
                      file=sys.stderr)
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": time.time()}).encode(), 0)
            self._fd = fd
            return self
        raise InputError(self.field, f"could not lock {self.path}: it keeps being replaced by another process")

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def __enter__(self) -> "DirectoryLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read(fd: int) -> dict:
    try:
        text = os.pread(fd, 4096, 0).decode("utf-8", "replace")
        data = json.loads(text) if text.strip() else {}
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


__all__ = ["DirectoryLock", "LOCK_NAME"]
