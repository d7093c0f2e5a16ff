"""Compile CasADi Functions to native code, safely and once.

Two ways, both with hard-coded compiler options (reliability-anchors section 2.3:
CasADi's shell compiler hands its options to ``system()``, so none may come from a
user) and both writing only into a private temporary directory (mode 0700, made by
`tempfile.mkdtemp`), never into the working directory:

* `compile_function`: ``Function.generate`` -> ``gcc -shared -fPIC -O2`` ->
  ``casadi.external``. The shared library is cached per content hash of the
  generated C (plus the compiler flags) for the life of the process.
* `jit_options`: the option dict for CasADi's own JIT (``"compiler": "shell"``).

Without a C compiler both fall back to CasADi's virtual machine with a one-time
notice (a `CompilerNotice` warning), so every caller still gets a working Function.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Literal, Optional

import casadi as ca

OptLevel = Literal["-O0", "-O1", "-O2", "-O3"]

#: The only optimisation levels accepted; anything else is a programming error.
OPT_LEVELS: tuple = ("-O0", "-O1", "-O2", "-O3")

#: Code-generation flags added to every build. Each keeps IEEE semantics (NaN and inf
#: still propagate, so the engine's non-finite fault detection is unaffected; never
#: -ffast-math or -ffinite-math-only): -fno-math-errno lets gcc skip the errno
#: bookkeeping around libm calls (we never read errno), -fno-trapping-math assumes no
#: FP traps are enabled (they never are), -ffp-contract=off forbids fused
#: multiply-adds so results match the NumPy reference bit for bit on any CPU, and
#: -fno-semantic-interposition lets gcc inline CasADi's helpers (casadi_sq, ...)
#: instead of calling them through the PLT. Measured on the manipulator Monte Carlo
#: (benchmarks/montecarlo.py): about 7 % less CPU per run than plain -O2.
MATH_FLAGS: tuple = ("-fno-math-errno", "-fno-trapping-math", "-ffp-contract=off", "-fno-semantic-interposition")

_LOCK = threading.Lock()
_STATE: dict = {"dir": None, "cache": {}, "noticed": False}


class CompilerNotice(UserWarning):
    """No C compiler was found: the CasADi virtual machine is used instead."""


def private_directory() -> Path:
    """Return this process's private build directory (created on first use, mode 0700).

    It is removed at interpreter exit.
    """
    with _LOCK:
        if _STATE["dir"] is None:
            path = Path(tempfile.mkdtemp(prefix="ftcontrol-build-"))
            _STATE["dir"] = path
            atexit.register(shutil.rmtree, path, True)
        return _STATE["dir"]


def find_compiler() -> Optional[str]:
    """Absolute path of ``gcc`` (or ``cc``) on ``PATH``, or None."""
    for name in ("gcc", "cc"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _notice(reason: str) -> None:
    if not _STATE["noticed"]:
        _STATE["noticed"] = True
        warnings.warn(f"{reason}; using the CasADi virtual machine (slower, same results)", CompilerNotice, stacklevel=3)


def _check_level(opt: str) -> None:
    if opt not in OPT_LEVELS:
        raise ValueError(f"optimisation level {opt!r} is not one of {OPT_LEVELS}")


def generate_c(function: ca.Function, directory: Path, stem: str) -> Path:
    """Write ``function`` as standalone C to ``directory/stem.c`` and return the path.

    Uses `casadi.CodeGenerator` with an explicit prefix, so nothing is written to
    the working directory.

    Parameters
    ----------
    function : casadi.Function
        The Function to generate; it keeps its name in the C code.
    directory : pathlib.Path
        Existing directory to write into.
    stem : str
        File name without the ``.c`` suffix (also the generator's name).

    Returns
    -------
    pathlib.Path
        ``directory / (stem + ".c")``.
    """
    gen = ca.CodeGenerator(f"{stem}.c", {"with_header": False, "verbose": False})
    gen.add(function)
    prefix = str(directory) + os.sep
    gen.generate(prefix)
    return directory / f"{stem}.c"


def build_shared_library(source: Path, library: Path, opt: OptLevel = "-O2") -> None:
    """Compile ``source`` into the shared library ``library`` with gcc.

    The command is a fixed argument list (no shell); only the two paths vary, and
    both are chosen by this module. ``-lm`` links the maths library CasADi's C uses.

    Parameters
    ----------
    source : pathlib.Path
        The C file to compile.
    library : pathlib.Path
        Output path of the shared library (overwritten if it exists).
    opt : {"-O0", "-O1", "-O2", "-O3"}
        Optimisation level passed to the compiler.

    Raises
    ------
    ValueError
        If ``opt`` is not one of `OPT_LEVELS`.
    FileNotFoundError
        If neither ``gcc`` nor ``cc`` is on ``PATH``.
    symbolic.errors.CompilerError
        (a `RuntimeError`) If the compiler exits non-zero (the message holds the command and the
        first 2000 characters of its error output).
    subprocess.TimeoutExpired
        If compilation takes longer than 600 s.
    """
    _check_level(opt)
    cc = find_compiler()
    if cc is None:
        raise FileNotFoundError("no C compiler (gcc or cc) on PATH")
    cmd = [cc, "-shared", "-fPIC", opt, *MATH_FLAGS, "-o", str(library), str(source), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        from ..errors import CompilerError

        first = next((line.strip() for line in proc.stderr.splitlines() if line.strip()), f"exit status {proc.returncode}")
        raise CompilerError(f"C compilation failed ({' '.join(cmd)}):\n{proc.stderr.strip()[:2000]}", reason=f"{cc}: {first[:200]}")


def compile_function(function: ca.Function, opt: OptLevel = "-O2") -> ca.Function:
    """Return a compiled copy of ``function`` (same name, inputs and outputs).

    Parameters
    ----------
    function : casadi.Function
        Any CasADi Function that supports code generation.
    opt : {"-O0", "-O1", "-O2", "-O3"}
        Optimisation level. ``-O1`` compiles large laws several times faster than
        ``-O2`` and runs nearly as fast.

    Returns
    -------
    casadi.Function
        A `casadi.external` Function loaded from a shared library in the private
        build directory, cached per content hash of the generated C; or
        ``function`` itself (with a `CompilerNotice`) if no compiler is available.

    Raises
    ------
    ValueError
        If ``opt`` is not one of `OPT_LEVELS`.
    RuntimeError
        If a compiler is present but compilation fails (see `build_shared_library`).
    """
    _check_level(opt)
    if find_compiler() is None:
        _notice("no C compiler (gcc) found")
        return function
    build = private_directory()
    scratch = Path(tempfile.mkdtemp(dir=build))
    try:
        source = generate_c(function, scratch, "fn")
        digest = hashlib.sha256(source.read_bytes() + " ".join((opt, *MATH_FLAGS)).encode()).hexdigest()[:24]
        with _LOCK:
            cached = _STATE["cache"].get(digest)
        library = build / f"lib_{digest}.so"
        if cached is None:
            tmp_lib = scratch / "fn.so"
            build_shared_library(source, tmp_lib, opt)
            os.replace(tmp_lib, library)  # atomic: a half-built library is never visible
            with _LOCK:
                _STATE["cache"][digest] = str(library)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return ca.external(function.name(), str(library))


def jit_options(opt: OptLevel = "-O2") -> dict:
    """CasADi Function options for JIT compilation with gcc into the private directory.

    Pass them when building a Function: ``casadi.Function(name, ins, outs, names_in,
    names_out, jit_options())``.

    Parameters
    ----------
    opt : {"-O0", "-O1", "-O2", "-O3"}
        Optimisation level given to the compiler as its only flag.

    Returns
    -------
    dict
        The options (``jit``, ``compiler="shell"``, the compiler path, flags and
        the private directory, no cleanup); ``{}`` (the VM, with a
        `CompilerNotice`) when no compiler is available.

    Raises
    ------
    ValueError
        If ``opt`` is not one of `OPT_LEVELS`.
    """
    _check_level(opt)
    cc = find_compiler()
    if cc is None:
        _notice("no C compiler (gcc) found")
        return {}
    return {
        "jit": True,
        "compiler": "shell",
        # The private directory is removed at exit, so CasADi need not clean up (it would
        # otherwise warn when it finds the files already gone).
        "jit_cleanup": False,
        "jit_options": {"compiler": cc, "flags": [opt], "directory": str(private_directory()), "cleanup": False, "verbose": False},
    }


def clear_cache() -> None:
    """Forget compiled libraries (files stay until exit; loaded ones stay loaded)."""
    with _LOCK:
        _STATE["cache"].clear()


__all__ = [
    "CompilerNotice",
    "OPT_LEVELS",
    "MATH_FLAGS",
    "private_directory",
    "find_compiler",
    "generate_c",
    "build_shared_library",
    "compile_function",
    "jit_options",
    "clear_cache",
]
