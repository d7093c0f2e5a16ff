"""`load(DIR)`: compile an exported controller and drive it from Python through ctypes.

The loader reads the sizes from ``DIR/NAME.h`` (the contract), compiles ``NAME.c``
and ``NAME_tick.c`` with a fixed gcc command into this process's private build
directory (`symbolic.codegen.compiler.private_directory`), adds a one-line shim that
reports ``sizeof(NAME_state)``, and wraps ``NAME_init`` / ``NAME_step``. Nothing is
written into ``DIR``. One call of `ExportedController.step` is one C tick; the
Python overhead is the ctypes call (use the C directly for speed).
"""
from __future__ import annotations

import ctypes
import hashlib
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np

#: Flags of every build: the engine's (IEEE semantics, no FMA contraction) plus C99.
BUILD_FLAGS = ("-std=c99", "-O2", "-fno-math-errno", "-fno-trapping-math", "-ffp-contract=off")

_LIBRARIES: dict = {}


def _find_header(directory: Path) -> tuple:
    """``(prefix, header text)`` of the single exported controller in ``directory``."""
    from symbolic.errors import InputError

    found = []
    for h in sorted(directory.glob("*.h")):
        text = h.read_text(errors="replace")
        P = h.stem
        if re.search(rf"^int {re.escape(P)}_step\(", text, re.M) and (directory / f"{P}.c").is_file() and (directory / f"{P}_tick.c").is_file():
            found.append((P, text))
    if not found:
        raise InputError(str(directory), "no exported controller here (expected NAME.h, NAME.c and NAME_tick.c from `ftcontrol export`)")
    if len(found) > 1:
        raise InputError(str(directory), f"several exported controllers ({', '.join(p for p, _ in found)}); pass prefix=")
    return found[0]


def _macro(text: str, name: str) -> str:
    m = re.search(rf"^#define {re.escape(name)} (\S+)", text, re.M)
    if m is None:
        raise ValueError(f"the header does not define {name}")
    return m.group(1)


@dataclass(eq=False)
class ExportedController:
    """An exported controller compiled and loaded into this process.

    Attributes
    ----------
    prefix : str
    precision : {"double", "float"}
    nx, nu, nref, nz : int
        ``NAME_NX``, ``NAME_NU``, ``NAME_NREF``, ``NAME_NZ``.
    sample_time : float
        ``NAME_SAMPLE_TIME`` in seconds.
    blocks : dict
        Block name of ``NAME_state.z`` -> `slice` (from the ``NAME_Z_*`` macros).
    library : pathlib.Path
        The shared library built from the directory's sources.
    _lib : ctypes.CDLL
        The loaded library (internal).
    _real : type
        ``ctypes.c_double`` or ``ctypes.c_float`` (internal).
    _state : ctypes.Array
        The ``NAME_state`` storage, ``sizeof(NAME_state)`` bytes (internal).

    Examples
    --------
    >>> ctl = load("build/arm")                       # doctest: +SKIP
    >>> ctl.init(x0); code, u = ctl.step(0.0, x0)     # doctest: +SKIP
    """

    prefix: str
    precision: str
    nx: int
    nu: int
    nref: int
    nz: int
    sample_time: float
    blocks: dict
    library: Path
    _lib: ctypes.CDLL = field(repr=False)
    _real: type = field(repr=False)
    _state: ctypes.Array = field(repr=False)

    @property
    def dtype(self) -> type:
        """The NumPy type of ``NAME_real``."""
        return np.float32 if self.precision == "float" else np.float64

    def _array(self, values, n: int, what: str):
        a = np.ascontiguousarray(np.asarray(values, dtype=self.dtype).reshape(-1))
        if a.size != n:
            raise ValueError(f"{what} needs {n} entries, got {a.size}")
        return a, a.ctypes.data_as(ctypes.POINTER(self._real))

    def init(self, x0: Sequence[float]) -> None:
        """``NAME_init(&s, x0)``: reset the controller for the initial state ``x0``.

        Parameters
        ----------
        x0 : sequence of float
            ``nx`` measured states.
        """
        a, p = self._array(x0, self.nx, "x0")
        self._lib[f"{self.prefix}_init"](self._state, p)

    def step(self, t: float, x: Sequence[float], ref: Optional[Sequence[float]] = None) -> tuple:
        """``NAME_step(&s, t, x, ref, u)``: one controller tick.

        Parameters
        ----------
        t : float
            Tick time in seconds.
        x : sequence of float
            ``nx`` measured states.
        ref : sequence of float, optional
            ``nref`` reference values (``y_r`` and its derivatives per channel).

        Returns
        -------
        (int, numpy.ndarray)
            The return code (1 event, 0 held, < 0 fault) and the command ``u``.
        """
        xa, xp = self._array(x, self.nx, "x")
        if ref is None:
            ra, rp = None, None
        else:
            ra, rp = self._array(ref, self.nref, "ref")
        u = np.zeros(self.nu, dtype=self.dtype)
        code = self._lib[f"{self.prefix}_step"](self._state, self._real(t), xp, rp, u.ctypes.data_as(ctypes.POINTER(self._real)))
        del xa, ra
        return int(code), u

    @property
    def z(self) -> np.ndarray:
        """A copy of ``NAME_state.z`` (the controller state)."""
        return np.frombuffer(self._state, dtype=self.dtype, count=self.nz).copy()

    def block(self, name: str) -> np.ndarray:
        """One block of ``NAME_state.z`` by name (``"dhat"``, ``"theta"``, ...).

        Parameters
        ----------
        name : str
            A key of `blocks`.
        """
        return self.z[self.blocks[name]]


def _build(directory: Path, prefix: str) -> Path:
    from symbolic.codegen import compiler as cc

    compiler = cc.find_compiler()
    if compiler is None:
        raise FileNotFoundError("loading an exported controller needs a C compiler (gcc or cc) on PATH")
    sources = [directory / f"{prefix}.c", directory / f"{prefix}_tick.c"]
    shim = f'#include <stddef.h>\n#include "{prefix}.h"\nsize_t {prefix}_loader_state_size(void) {{ return sizeof({prefix}_state); }}\n'
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in (*sources, directory / f"{prefix}_tick.h", directory / f"{prefix}.h"))
                            + shim.encode() + " ".join(BUILD_FLAGS).encode()).hexdigest()[:24]
    library = cc.private_directory() / f"export_{prefix}_{digest}.so"
    if library.exists():
        return library
    build = cc.private_directory() / f"export_{digest}"
    build.mkdir(exist_ok=True)
    (build / "shim.c").write_text(shim)
    tmp = build / "lib.so"
    cmd = [compiler, "-shared", "-fPIC", *BUILD_FLAGS, "-I", str(directory), "-o", str(tmp), *map(str, sources), str(build / "shim.c"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the exported controller failed ({' '.join(cmd)}):\n{proc.stderr.strip()[:2000]}")
    tmp.replace(library)
    return library


def load(directory: Union[str, Path], prefix: Optional[str] = None) -> ExportedController:
    """Compile the controller exported into ``directory`` and load it.

    Parameters
    ----------
    directory : str or pathlib.Path
        An ``--out`` directory of ``ftcontrol export``.
    prefix : str, optional
        ``NAME``, when the directory holds several controllers.

    Returns
    -------
    ExportedController

    Raises
    ------
    symbolic.errors.InputError
        No (or more than one) exported controller in ``directory``.
    FileNotFoundError
        No C compiler.
    RuntimeError
        The sources do not compile.
    """
    directory = Path(directory).resolve()
    if prefix is None:
        prefix, text = _find_header(directory)
    else:
        text = (directory / f"{prefix}.h").read_text()
    precision = "float" if re.search(rf"^typedef float {re.escape(prefix)}_real;", text, re.M) else "double"
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    library = _build(directory, prefix)
    lib = _LIBRARIES.get(library) or ctypes.CDLL(str(library))
    _LIBRARIES[library] = lib
    ptr = ctypes.POINTER(real)
    lib[f"{prefix}_init"].argtypes = [ctypes.c_void_p, ptr]
    lib[f"{prefix}_init"].restype = None
    lib[f"{prefix}_step"].argtypes = [ctypes.c_void_p, real, ptr, ptr, ptr]
    lib[f"{prefix}_step"].restype = ctypes.c_int
    size_fn = lib[f"{prefix}_loader_state_size"]
    size_fn.restype = ctypes.c_size_t
    state = (ctypes.c_ubyte * int(size_fn()))()
    nz = int(_macro(text, f"{prefix}_NZ"))
    offsets = [(int(m.group(2)), m.group(1).lower()) for m in re.finditer(rf"^#define {re.escape(prefix)}_Z_([A-Z_]+) (\d+)", text, re.M)]  # in z order
    blocks = {name: slice(off, offsets[i + 1][0] if i + 1 < len(offsets) else nz) for i, (off, name) in enumerate(offsets)}
    return ExportedController(prefix, precision, int(_macro(text, f"{prefix}_NX")), int(_macro(text, f"{prefix}_NU")),
                              int(_macro(text, f"{prefix}_NREF")), nz, float(_macro(text, f"{prefix}_SAMPLE_TIME")), blocks,
                              library, lib, real, state)


__all__ = ["BUILD_FLAGS", "ExportedController", "load"]
