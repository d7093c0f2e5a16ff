"""Long runs in bounded memory: the sample step compiled once, run segment by segment.

`Engine.run` no longer compiles ``step.mapaccum(N)`` for the whole run (CasADi's
C of that holds the ``N`` tick indices as a constant table, and building it took
about 12 kB of compiler memory per tick: 1.2 GB for 10^5 ticks). Instead the
one-tick step is compiled once per loop, independent of ``N``, into a C kernel
``segment(z, j0, count, Y)`` that advances the engine state ``z`` in place by
``count`` ticks starting at tick ``j0`` and writes one record row per tick into
``Y``. `run_segments` calls it on segments of `SEGMENT_TICKS` ticks:

- ``record="all"``: each segment writes straight into the preallocated
  ``(N, ny)`` record (no intermediate copy);
- ``record=k``: each segment writes into one reused scratch segment; the rows of
  ticks ``0, k, 2k, ...`` are copied into a preallocated ``(ceil(N/k), ny)``
  record, and `StreamSummary` reduces every tick (events, settling, RMS, first
  fault), so the run's headline metrics stay exact;
- ``record="metrics"``: as ``k`` with nothing kept but the summary.

Between segments control returns to Python, so Ctrl-C (``KeyboardInterrupt``) is
answered within one segment (a few milliseconds).

The kernel's arithmetic is that of `ftcontrol.simulation.simd`: with
``math="libmvec"`` every ``sin``, ``cos`` and ``pow`` is glibc's vector function of
the SIMD lanes, evaluated on a broadcast argument (`simd.lane_math_prelude`), so a
run equals its lane of a Monte Carlo batch bit for bit; ``math="exact"`` keeps
scalar libm. Without gcc or a trusted cache the kernel is CasADi's own
``mapaccum`` of one segment (compiled by `cache.compile_loop`, or the VM), with
scalar libm, as the SIMD path then also falls back to.
"""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Union

import casadi as ca
import numpy as np

from .summaries import StreamSummary

__all__ = ["SEGMENT_TICKS", "record_every", "recorded_samples", "record_bytes", "kernel_source", "compile_segment_kernel",
           "run_segments", "MAX_TICKS", "available_memory", "check_record", "first_tick_at"]

#: Ticks per segment: about 2-5 ms of compiled code on the manipulator, so an
#: interrupt is answered quickly and the per-call overhead (about 1 us) is lost in it.
SEGMENT_TICKS = 2048

Record = Union[str, int]


def record_every(record: Record) -> int:
    """Keep every ``k``-th tick: ``"all"`` -> 1, ``k`` -> ``k``, ``"metrics"`` -> 0 (nothing kept).

    Parameters
    ----------
    record : {"all", "metrics"} or int
        What a run keeps.

    Raises
    ------
    ValueError
        For anything else (``k`` must be a whole number >= 1).
    """
    if record == "all":
        return 1
    if record == "metrics":
        return 0
    if isinstance(record, (int, np.integer)) and not isinstance(record, bool) and record >= 1:
        return int(record)
    raise ValueError(f"record must be 'all', 'metrics' or a whole number k >= 1 (keep every k-th sample), not {record!r}")


def recorded_samples(samples: int, every: int) -> int:
    """Rows kept of a run of ``samples`` ticks when every ``every``-th is kept (0: none).

    Parameters
    ----------
    samples : int
    every : int
    """
    return 0 if every == 0 else -(-int(samples) // int(every))


def record_bytes(samples: int, rows: int, every: int) -> int:
    """Bytes the run allocates: the kept record plus one scratch segment when thinning.

    Parameters
    ----------
    samples : int
        Ticks of the run.
    rows : int
        Record rows per tick (``ny``).
    every : int
        As `record_every`.
    """
    scratch = 0 if every == 1 else min(SEGMENT_TICKS, samples) * rows * 8
    return recorded_samples(samples, every) * rows * 8 + scratch


# ---------------------------------------------------------------------------- kernel
_TRANSCENDENTAL = re.compile(r"\b(sin|cos|pow)\(")


def kernel_source(step_c: str, step: ca.Function, math: str, lanes: int) -> str:
    """C source of ``segment(z, j0, count, Y)`` around CasADi's C of the sample step.

    Parameters
    ----------
    step_c : str
        `symbolic.codegen.compiler.generate_c` of ``step`` (``casadi_f0`` is its body).
    step : casadi.Function
        The sample step ``(z, j) -> (z_next, y)``.
    math : {"exact", "libmvec"}
        ``"libmvec"`` replaces every ``sin``, ``cos`` and ``pow`` of the generated
        functions by the ``lanes``-wide libmvec call on a broadcast argument.
    lanes : int
        The SIMD width whose libmvec variant is used (4 or 8).

    Returns
    -------
    str
    """
    from .simd import lane_math_prelude

    nz, ny = step.size1_in(0), step.size1_out(1)
    head, sep, body = step_c.partition("static int casadi_f0(")
    if not sep:
        raise ValueError("the generated C of the sample step has no casadi_f0")
    prelude = ""
    if math == "libmvec":
        body = _TRANSCENDENTAL.sub(r"ft_\1(", body)
        prelude = lane_math_prelude(lanes)
    return f"""{head}{prelude}{sep}{body}
/* ---- segment loop (ftcontrol.simulation.segments) ---- */
CASADI_SYMBOL_EXPORT long ft_segment(casadi_real* z, double j0, long count, casadi_real* y) {{
  casadi_real za[{nz}], zb[{nz}], jj, w[{max(1, step.sz_w())}];
  casadi_int iw[{max(1, step.sz_iw())}];
  const casadi_real* arg[{max(2, step.sz_arg())}];
  casadi_real* res[{max(2, step.sz_res())}];
  casadi_real *zin = za, *zout = zb, *tmp;
  for (int i = 0; i < {nz}; ++i) za[i] = z[i];
  for (long n = 0; n < count; ++n) {{
    jj = j0 + (double)n;
    arg[0] = zin; arg[1] = &jj; res[0] = zout; res[1] = y + n * {ny};
    if (casadi_f0(arg, res, iw, w, 0)) return n;
    tmp = zin; zin = zout; zout = tmp;
  }}
  for (int i = 0; i < {nz}; ++i) z[i] = zin[i];
  return count;
}}
"""


@dataclass(eq=False)
class SegmentKernel:
    """``kernel(z, j0, count, Y)``: advance ``z`` (in place) ``count`` ticks from ``j0``, rows into ``Y``.

    Attributes
    ----------
    math : {"exact", "libmvec"}
        The arithmetic it was built with (after any fallback).
    rows : int
        Record rows per tick.
    """

    math: str
    rows: int
    _native: Optional[Callable] = field(default=None, repr=False)
    _casadi: dict = field(default_factory=dict, repr=False)
    _step: Optional[ca.Function] = field(default=None, repr=False)
    _compiled: bool = True

    def __call__(self, z: np.ndarray, j0: int, count: int, Y: np.ndarray) -> None:
        """Run one segment; ``z`` (float64, contiguous) is updated, ``Y[:count]`` written."""
        if self._native is not None:
            done = self._native(z.ctypes.data, float(j0), int(count), Y.ctypes.data)
            if done != count:  # pragma: no cover - the generated step never fails
                raise RuntimeError(f"the compiled sample step failed at tick {j0 + done}")
            return
        fn = self._casadi.get(count)
        if fn is None:
            from .cache import compile_loop

            acc = self._step.mapaccum("segment", int(count))
            z0, j = ca.MX.sym("z0", self._step.size1_in(0)), ca.MX.sym("j0")
            zs, ys = acc(z0, j + ca.DM(np.arange(count, dtype=float)).T)
            seg = ca.Function("segment", [z0, j], [zs[:, -1], ys], ["z0", "j0"], ["z", "y"])
            fn = self._casadi[count] = compile_loop(seg, self._compiled)
        buf, evaluate = fn.buffer()
        z_in, j_in, z_out = z.copy(), np.array([float(j0)]), np.empty_like(z)
        buf.set_arg(0, memoryview(z_in))
        buf.set_arg(1, memoryview(j_in))
        buf.set_res(0, memoryview(z_out))
        buf.set_res(1, memoryview(Y[:count]))
        evaluate()
        z[:] = z_out


def compile_segment_kernel(step: ca.Function, math: str, lanes: int, compiled: bool = True) -> SegmentKernel:
    """The segment kernel of ``step``, built once per content (`cache.cached_library`).

    Parameters
    ----------
    step : casadi.Function
        The sample step.
    math : {"exact", "libmvec"}
        Resolved arithmetic (`simd.resolve_vector_math`).
    lanes : int
        SIMD width of the libmvec variant (ignored for ``"exact"``).
    compiled : bool
        ``False``: CasADi VM segments (scalar libm).

    Returns
    -------
    SegmentKernel
        Falls back to CasADi segments (``math="exact"``) without gcc or a trusted cache.
    """
    from symbolic.codegen import compiler as cc

    from .cache import OPT, cache_directory, cached_library
    from .simd import SIMD_ISA

    rows = step.size1_out(1)
    if not compiled or cc.find_compiler() is None or cache_directory() is None:
        return SegmentKernel("exact", rows, _step=step, _compiled=compiled)
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        step_c = cc.generate_c(step, scratch, "step").read_text()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    code = kernel_source(step_c, step, math, lanes)
    flags = [OPT, *cc.MATH_FLAGS] + ([SIMD_ISA[lanes][1]] if math == "libmvec" else [])
    libs = ["-lmvec", "-lm"] if math == "libmvec" else ["-lm"]

    def build(target: Path) -> None:
        source = target.with_name("segment.c")
        source.write_text(code)
        cmd = [cc.find_compiler(), "-shared", "-fPIC", *flags, "-o", str(target), str(source), *libs]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            from symbolic.errors import CompilerError

            raise CompilerError(f"C compilation of the segment kernel failed:\n{proc.stderr.strip()[:2000]}",
                                reason=proc.stderr.strip()[:200])

    library = cached_library("segment", code.encode(), " ".join(flags + libs), build)
    native = ctypes.CDLL(str(library)).ft_segment
    native.restype = ctypes.c_long
    native.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_long, ctypes.c_void_p]
    return SegmentKernel(math, rows, _native=native)


def run_segments(kernel: SegmentKernel, z0: np.ndarray, samples: int, every: int,
                 summary: Optional[StreamSummary] = None, segment: int = SEGMENT_TICKS) -> np.ndarray:
    """Run ``samples`` ticks from ``z0`` in segments; return the kept record ``(kept, ny)``.

    Parameters
    ----------
    kernel : SegmentKernel
    z0 : ndarray
        Engine state at ``t = 0`` (not modified).
    samples : int
        Ticks ``N``.
    every : int
        Keep ticks ``0, every, 2 every, ...`` (`record_every`; 0 keeps none).
    summary : StreamSummary, optional
        Fed every tick when given (it must be, to thin or drop the record).
    segment : int
        Ticks per call of the kernel (results do not depend on it).

    Returns
    -------
    ndarray, shape (ceil(N / every), ny)
        Row-major: ``.T`` is the ``(ny, kept)`` record of `Engine.run`.
    """
    z = np.array(z0, dtype=float, copy=True)
    ny = kernel.rows
    out = np.empty((recorded_samples(samples, every), ny))
    scratch = None if every == 1 else np.empty((min(segment, samples), ny))
    for j0 in range(0, samples, segment):
        count = min(segment, samples - j0)
        Y = out[j0 : j0 + count] if every == 1 else scratch
        kernel(z, j0, count, Y)
        if summary is not None:
            summary.update(Y[:count], j0)
        if every > 1:
            first = -j0 % every  # first kept tick of this segment, relative to j0
            kept = Y[first:count:every]
            k0 = (j0 + first) // every
            out[k0 : k0 + kept.shape[0]] = kept
    return out


# ---------------------------------------------------------------------------- options
#: Most ticks one run may take whatever it keeps (10^9: 11.6 days at 1 kHz).
MAX_TICKS = 1_000_000_000
#: Share of the memory the kernel reports available that one run may allocate.
MEMORY_SHARE = 0.8


def available_memory() -> Optional[int]:
    """Bytes the kernel reports available (``MemAvailable`` of ``/proc/meminfo``), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_record(record: Record, samples: int, rows: int, max_samples: int, source: str) -> int:
    """Check ``record=`` for a run of ``samples`` ticks; return `record_every`, before anything is allocated.

    Parameters
    ----------
    record : {"all", "metrics"} or int
    samples : int
        Ticks of the run.
    rows : int
        Record rows per tick.
    max_samples : int
        Most rows one run may keep.
    source : str
        Where the option came from, for messages.

    Raises
    ------
    InputError
        Naming ``record`` or ``simulation.duration``, with the memory the run would need.
    """
    from symbolic.errors import InputError

    try:
        every = record_every(record)
    except ValueError as exc:
        raise InputError("record", str(exc).replace("record must", "must"), source) from None
    kept = recorded_samples(samples, every)
    need = record_bytes(samples, rows, every)
    hint = f"record=k keeps every k-th sample (k = {max(2, -(-samples // max_samples))} keeps {max_samples:.0e}), record='metrics' none"
    if samples > MAX_TICKS:
        raise InputError("simulation.duration", f"{samples:.3g} ticks; one run takes at most {MAX_TICKS:.0e}", source)
    if kept > max_samples:
        raise InputError("simulation.duration", f"{samples:.3g} ticks would keep {kept:.3g} samples; at most {max_samples:.0e} "
                         f"are recorded in one run ({need / 2**20:.0f} MiB): {hint}", source)
    avail = available_memory()
    if avail is not None and need > MEMORY_SHARE * avail:
        raise InputError("record", f"keeping {kept:.3g} samples of {rows} values needs {need / 2**20:.0f} MiB, more than "
                         f"{MEMORY_SHARE:.0%} of the {avail / 2**20:.0f} MiB available: {hint}", source)
    return every


def first_tick_at(t: float, sample_time: float) -> int:
    """First tick ``j`` with ``j * sample_time >= t - 1e-12`` (the metrics window of `ftcontrol.simulation.metrics`).

    Parameters
    ----------
    t : float
    sample_time : float
    """
    j = max(0, int(np.ceil((t - 1e-12) / sample_time)))
    while j > 0 and (j - 1) * sample_time >= t - 1e-12:
        j -= 1
    while j * sample_time < t - 1e-12:
        j += 1
    return j
