"""The one content-hashed cache of compiled loops, on disk and in the process.

Every compiled loop (the scalar run of `ftcontrol.simulation.runner`, the lock-step
summary runs, the SIMD rewrite of `ftcontrol.simulation.simd`) is a shared library
named by the SHA-256 of its C source, every compiler flag and the CasADi version,
in a private directory (`cache_directory`). A library is built at most once per
content; a second process loads the first one's file. `COMPILE_COUNTS` counts the
loops asked for in this process (a parameter sweep is meant to ask once).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import stat
import tempfile
from collections import Counter
from pathlib import Path
from typing import Callable, Optional

import casadi as ca

#: Compiled code requested in this process, by kind: the `cached_library` prefix
#: (``"loop"``, ``"segment"``, ``"simd"``: built, or loaded from the disk cache),
#: ``"loop"`` also for a `compile_loop` without a trusted cache, ``"vm"`` for a CasADi
#: VM Function (no compiler asked).
COMPILE_COUNTS: Counter = Counter()

OPT = "-O2"  # measured on the manipulator run: 17 ms vs 31 ms at -O1, ~0.7 s of gcc either way


def cache_directory() -> Optional[Path]:
    """The private on-disk cache of compiled loops, or None if it cannot be trusted.

    ``$FTCONTROL_CACHE_DIR`` if set, else ``<tempdir>/ftcontrol-cache-<uid>``. The
    directory is created with mode 0700; it is used only if it is a real directory
    owned by this user and not accessible to group or others (a directory planted by
    someone else in a shared temp dir is refused, so no foreign library is loaded).
    """
    root = os.environ.get("FTCONTROL_CACHE_DIR") or os.path.join(tempfile.gettempdir(), f"ftcontrol-cache-{os.getuid()}")
    path = Path(root)
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        return None
    return path


def trusted_file(path: Path) -> bool:
    """Whether ``path`` is a regular file of this user that nobody else may write.

    Parameters
    ----------
    path : pathlib.Path
    """
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def cached_library(prefix: str, source: bytes, flags: str, build: Callable[[Path], None]) -> Path:
    """The cached shared library of ``source`` compiled with ``flags``; built once by ``build``.

    Parameters
    ----------
    prefix : str
        File name prefix (``"loop"``, ``"simd"``).
    source : bytes
        The complete C source.
    flags : str
        Every compiler flag (part of the key: a library built for one CPU's ISA is
        never loaded for another).
    build : callable
        ``build(target)`` writes the library to ``target`` (a scratch path).

    Returns
    -------
    pathlib.Path
        The library in `cache_directory` (which must be trusted: the caller checks).
    """
    from symbolic.codegen import compiler as cc

    COMPILE_COUNTS[prefix] += 1
    cache = cache_directory()
    digest = hashlib.sha256(source + flags.encode() + ca.__version__.encode()).hexdigest()[:32]
    library = cache / f"{prefix}_{digest}.so"
    if trusted_file(library):
        return library
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        built = scratch / "lib.so"
        build(built)
        staged = cache / f".{prefix}_{digest}.{os.getpid()}.tmp"
        shutil.copyfile(built, staged)
        os.chmod(staged, 0o700)
        os.replace(staged, library)  # atomic: a half-written library is never visible
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return library


def compile_loop(fn: ca.Function, compiled: bool) -> ca.Function:
    """Compile ``fn`` to C, cached by the SHA-256 of the generated C on disk and in-process.

    Uses `symbolic.codegen.compiler` (fixed gcc options, private build directory). Without a
    compiler, or with ``compiled=False``, the CasADi VM Function is returned (the
    former with a `CompilerNotice`). Without a trustworthy cache directory only the
    in-process cache of `symbolic.codegen.compiler.compile_function` is used.

    Parameters
    ----------
    fn : casadi.Function
    compiled : bool
    """
    if not compiled:
        COMPILE_COUNTS["vm"] += 1
        return fn
    from symbolic.codegen import compiler as cc

    if cc.find_compiler() is None or cache_directory() is None:
        COMPILE_COUNTS["loop"] += 1
        return cc.compile_function(fn, OPT)
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        source = cc.generate_c(fn, scratch, "fn")
        flags = " ".join((OPT, *cc.MATH_FLAGS))  # the cache keys on every flag, not just -O
        library = cached_library("loop", source.read_bytes(), flags, lambda target: cc.build_shared_library(source, target, OPT))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return ca.external(fn.name(), str(library))


__all__ = ["COMPILE_COUNTS", "OPT", "cache_directory", "trusted_file", "cached_library", "compile_loop"]
