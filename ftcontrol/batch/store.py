"""The files of one batch: chunk NPZs, the manifest, the aggregated tables.

Rules, in the order they are applied when a batch opens its directory:

1. The directory is locked (`ftcontrol.batch.lock.DirectoryLock`): a second batch on
   the same directory is refused while the first runs.
2. A directory with files but no ``manifest.json`` is not ours: refused, even with
   ``overwrite`` (we never delete what we did not write).
3. A manifest of *this* configuration: ``resume`` continues it, ``overwrite`` starts
   it afresh, neither is refused. A manifest of another configuration: ``overwrite``
   starts afresh, otherwise refused.
4. On resume, a chunk counts as done only if the manifest recorded it done *with its
   SHA-256* and the file's bytes still have that hash. A mismatch (a tampered or
   truncated chunk) is refused naming the chunk; a chunk file the manifest does not
   vouch for is recomputed, never read. Loads never allow pickles.

A batch that is refused or fails before its first chunk is written leaves the
directory as it found it (`OutputDirectory.discard`), so the corrected rerun is not
blocked by the debris of the refused one.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import shutil
import time
from pathlib import Path

import numpy as np

from symbolic.errors import InputError
from symbolic.files import atomic_write, probe_directory

from .frontend import option
from .lock import LOCK_NAME, DirectoryLock

MANIFEST = "manifest.json"
FORMAT = "ftcontrol-batch-1"
#: Files of a batch besides its chunks; only these (and chunks/) are ever removed.
OWN_FILES = (MANIFEST, "problem.toml", "problem.json", "results.npz", "results.csv", "summary.md", "summary.png", "summary.pdf")


def npz_bytes(columns: dict) -> bytes:
    """Columns as NPZ bytes (deterministic: equal columns give equal bytes).

    Parameters
    ----------
    columns : dict
        Name -> array; no object arrays (no pickle).

    Raises
    ------
    ValueError
        For an object array (it would need a pickle).
    """
    for name, col in columns.items():
        if np.asarray(col).dtype == object:
            raise ValueError(f"column {name!r} is an object array; chunk files hold numbers and fixed-width text only")
    buf = io.BytesIO()
    np.savez(buf, **columns)
    return buf.getvalue()


def write_bytes(target: Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically.

    Parameters
    ----------
    target : pathlib.Path
    data : bytes
    """
    atomic_write(target, lambda fh: fh.write(data))


class OutputDirectory:
    """The files of one batch (see the module docstring for the rules).

    Parameters
    ----------
    path : str or path-like
    config : ftcontrol.batch.plan.BatchConfig
    resume : bool
        Continue a batch of the same configuration found there.
    overwrite : bool
        Replace a batch found there (of any configuration).

    Raises
    ------
    InputError
        ``out``: in use by another batch, files that are not a batch, another
        batch without ``overwrite``, this batch without ``resume``, a chunk whose
        SHA-256 does not match the manifest, or ``resume`` with ``overwrite``.
    """

    def __init__(self, path, config, resume: bool = False, overwrite: bool = False):
        self.path = Path(path)
        self.config = config
        self.digest = config.digest()
        self.plan = config.chunks()
        self.status: dict = {c.index: {"state": "missing"} for c in self.plan}
        self._last_write = 0.0
        if resume and overwrite:
            raise InputError("out", f"{option('resume')} continues the batch in the directory and {option('overwrite')} replaces it; "
                                    "give one of them")
        if self.path.exists() and not self.path.is_dir():
            raise InputError("out", f"{str(self.path)!r} exists and is not a directory")
        probe_directory(self.path, "out")
        self.created = not self.path.exists()
        self.lock = None
        try:
            self.lock = DirectoryLock(self.path).acquire()
            self._open(resume, overwrite)
            (self.path / "chunks").mkdir(parents=True, exist_ok=True)
            self.write_manifest(force=True)
        except BaseException:
            self.discard()
            raise

    def _open(self, resume: bool, overwrite: bool) -> None:
        manifest = self.path / MANIFEST
        others = [p.name for p in self.path.iterdir() if p.name != LOCK_NAME]
        self.fresh = not others
        if not manifest.exists():
            if others:
                raise InputError("out", f"{str(self.path)!r} is not empty and has no {MANIFEST} (so it is not a batch of ours); "
                                        "choose an empty or new directory")
            return
        try:
            old = json.loads(manifest.read_text())
            if not isinstance(old, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as exc:
            raise InputError("out", f"{str(manifest)!r} is not a readable manifest ({exc}); choose another directory") from None
        if overwrite:
            self._clear()
            self.fresh = True
            return
        if old.get("config_hash") != self.digest:
            raise InputError("out", f"{str(self.path)!r} holds another batch (configuration {str(old.get('config_hash'))[:12]}, "
                                    f"this one is {self.digest[:12]}); choose another directory, or pass {option('overwrite')} to replace it")
        if not resume:
            raise InputError("out", f"{str(self.path)!r} already holds this batch; pass {option('resume')} to complete it, "
                                    f"{option('overwrite')} to start it again, or choose another directory")
        self._resume(old.get("chunks") if isinstance(old.get("chunks"), dict) else {})

    def _clear(self) -> None:
        """Remove the files of the batch found in the directory (ours only)."""
        for name in OWN_FILES:
            (self.path / name).unlink(missing_ok=True)
        chunks = self.path / "chunks"
        if chunks.is_dir():
            for f in chunks.glob("chunk-*.npz"):
                f.unlink()

    def _resume(self, recorded: dict) -> None:
        for c in self.plan:
            prev = recorded.get(str(c.index))
            prev = prev if isinstance(prev, dict) else {}
            if prev.get("state") == "done" and prev.get("sha256") and self.chunk_file(c).is_file():
                self._verify(c, str(prev["sha256"]))
                self.status[c.index] = {"state": "done", "file": self.chunk_file(c).name, "sha256": prev["sha256"]}
            elif prev.get("state") == "failed":
                self.status[c.index] = {"state": "failed", "error": str(prev.get("error", ""))}

    def _verify(self, chunk, sha: str) -> None:
        """Refuse a chunk whose bytes no longer have the recorded SHA-256, or that is not this batch's."""
        f = self.chunk_file(chunk)
        name = f"chunk {chunk.index} ({f.relative_to(self.path)})"
        if hashlib.sha256(f.read_bytes()).hexdigest() != sha:
            raise InputError("out", f"{name} does not match the SHA-256 recorded in {MANIFEST}: it was changed or truncated "
                                    "after it was written; delete that file to recompute the chunk, or choose another directory")
        try:
            with np.load(f, allow_pickle=False) as data:
                ok = str(data["config_hash"]) == self.digest and data["run"].size == chunk.runs
        except (OSError, KeyError, ValueError) as exc:
            raise InputError("out", f"{name} cannot be read ({exc}); delete it to recompute the chunk") from None
        if not ok:
            raise InputError("out", f"{name} belongs to another configuration; delete it to recompute the chunk")

    def discard(self) -> None:
        """Release the lock; if no chunk was written, leave the directory as it was found."""
        if getattr(self, "fresh", False) and not any(v["state"] == "done" for v in self.status.values()):
            for name in (MANIFEST, "problem.toml", "problem.json"):
                (self.path / name).unlink(missing_ok=True)
            shutil.rmtree(self.path / "chunks", ignore_errors=True)
        if getattr(self, "lock", None) is not None:
            self.lock.release()
        if getattr(self, "created", False) and self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()

    def close(self) -> None:
        """Write the manifest a last time and release the lock."""
        try:
            if self.lock.held:
                self.write_manifest(force=True)
        finally:
            self.lock.release()

    def chunk_file(self, chunk) -> Path:
        """Path of a chunk's NPZ file.

        Parameters
        ----------
        chunk : ftcontrol.batch.plan.Chunk
        """
        return self.path / "chunks" / f"chunk-{chunk.index:06d}.npz"

    def pending(self) -> list:
        """Chunks not done yet (missing or failed), in chunk order."""
        return [c for c in self.plan if self.status[c.index]["state"] != "done"]

    def write_chunk(self, chunk, columns: dict) -> None:
        """Write one chunk's columns atomically and mark it done with its SHA-256.

        Parameters
        ----------
        chunk : ftcontrol.batch.plan.Chunk
        columns : dict
        """
        data = npz_bytes({**columns, "config_hash": np.array(self.digest)})
        write_bytes(self.chunk_file(chunk), data)
        self.status[chunk.index] = {"state": "done", "file": self.chunk_file(chunk).name, "sha256": hashlib.sha256(data).hexdigest()}
        self.write_manifest()

    def fail_chunk(self, chunk, error: str) -> None:
        """Mark a chunk failed with its error text.

        Parameters
        ----------
        chunk : ftcontrol.batch.plan.Chunk
        error : str
        """
        self.status[chunk.index] = {"state": "failed", "error": error[-2000:]}
        self.write_manifest(force=True)

    def write_manifest(self, force: bool = False) -> None:
        """Rewrite ``manifest.json`` atomically (at most twice a second unless ``force``).

        Parameters
        ----------
        force : bool
        """
        now = time.monotonic()
        if not force and now - self._last_write < 0.5:
            return
        self._last_write = now
        from ..simulation.result import package_versions

        cfg = {k: v for k, v in dataclasses.asdict(self.config).items() if k != "problem_wire"}
        counts = {s: sum(1 for v in self.status.values() if v["state"] == s) for s in ("done", "failed", "missing")}
        doc = {"format": FORMAT, "config_hash": self.digest, "config": cfg, "counts": counts, "versions": package_versions(),
               "chunks": {str(c.index): {"point": c.point, "runs": [c.start, c.stop], **self.status[c.index]} for c in self.plan}}
        write_bytes(self.path / MANIFEST, json.dumps(doc, sort_keys=True, indent=1, allow_nan=False).encode())
        if not (self.path / "problem.json").exists():  # the problem as the workers got it (symbolic.problem.wire)
            write_bytes(self.path / "problem.json", self.config.problem_wire.encode())

    def failed(self) -> list:
        """Indices of failed chunks."""
        return [i for i, v in self.status.items() if v["state"] == "failed"]

    def read_columns(self) -> dict:
        """Concatenate the done chunks' columns in chunk order (not completion order)."""
        parts = []
        for c in self.plan:
            if self.status[c.index]["state"] == "done":
                with np.load(self.chunk_file(c), allow_pickle=False) as data:
                    parts.append({k: data[k] for k in data.files if k != "config_hash"})
        if not parts:
            return {}
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def write_tables(self, files: dict) -> None:
        """Write the aggregated files all or none: on an OS error the ones written are removed.

        Parameters
        ----------
        files : dict
            File name -> bytes.

        Raises
        ------
        OSError
            The first write that failed, with a note that the chunks are kept and
            a resume writes the tables.
        """
        written = []
        try:
            for name, data in files.items():
                write_bytes(self.path / name, data)
                written.append(name)
        except OSError as exc:
            for name in written:
                (self.path / name).unlink(missing_ok=True)
            raise OSError(exc.errno, f"{exc.strerror or exc} (every chunk is kept in {self.path / 'chunks'}: "
                                     f"rerun with {option('resume')} to write the tables)", exc.filename) from None


__all__ = ["OutputDirectory", "npz_bytes", "write_bytes", "MANIFEST", "FORMAT", "OWN_FILES"]
