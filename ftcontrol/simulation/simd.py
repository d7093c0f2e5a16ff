"""SIMD lock-step lanes: the scalar C of one lane, rewritten to act on W lanes at once.

CasADi generates straight-line scalar C for a Function (one ``aNNN = op(...)`` per
SX instruction). `vector_summary_source` takes that C for the one-lane lock-step
tick (`ftcontrol.simulation.lockstep.build_lockstep` with ``lanes=1``) and rewrites every
instruction to GCC vector extensions (``double __attribute__((vector_size))``), so
one instruction advances ``W`` runs; the tick loop over ``N`` samples is plain C
around it, and the file exports the CasADi external API of a ``summary_run`` with
the same signature and output layout as `ftcontrol.simulation.lockstep.build_summary_run`, so
`casadi.external` loads it and ``map``/threads work unchanged.

Semantics are kept instruction by instruction: ``+ - * /`` round per lane as the
scalar code does; comparisons and logic give exactly ``1.0``/``0.0``; a condition
is true when it is non-zero (NaN included, as in C); ``casadi_sign``, ``fabs`` and
``sq`` are exact bit operations. ``fmin``, ``fmax`` and every other call run the
scalar libm function per lane. ``sin``, ``cos`` and ``pow`` go either per lane
through scalar libm (``math="exact"``: results identical to the scalar engine) or
through glibc's vector maths library libmvec (``math="libmvec"``, at most 4 ulp
from the scalar result). No fast-math flag is used, so NaN and inf propagate and
the engine's fault detection still sees them.

An instruction outside the known set raises `Unsupported`; the caller then keeps
the scalar compiled path. `compile_simd` builds and caches the library
(`ftcontrol.simulation.cache`).
"""
from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Literal, Optional

import casadi as ca
import numpy as np

from .metrics import settle_index_after
from .interrupt import KERNEL_SWITCH_C, STOP_CHECK_TICKS
from .simd_translate import LIBMVEC, Unsupported, _body, _hoist

__all__ = ["Unsupported", "vector_summary_source", "LIBMVEC", "cpu_flags", "compile_simd", "lane_math_prelude",
           "resolve_vector_math", "reduced_summary", "simd_library", "reduced_rows", "CHANNEL_SUMS"]


def vector_summary_source(scalar_c: str, lanes: int, nz: int, k: int, samples: int,
                          math: Literal["exact", "libmvec"] = "libmvec", name: str = "summary_run",
                          reduce_from: Optional[int] = None, channels: Optional[int] = None) -> str:
    """C source of a ``name(Z0) -> S`` external advancing ``lanes`` runs per instruction.

    Parameters
    ----------
    scalar_c : str
        CasADi's C for the one-lane lock-step Function ``(Z (nz, 1), j) -> (Z_next, S (k, 1))``.
    lanes : int
        Vector width ``W`` (2, 4 or 8 with ``math="libmvec"``; any with ``"exact"``).
    nz : int
        Engine state length.
    k : int
        Summary signals per run and tick (`ftcontrol.simulation.lockstep.summary_rows`).
    samples : int
        Ticks ``N``.
    math : {"exact", "libmvec"}
        How ``sin``, ``cos`` and ``pow`` are evaluated (see the module docstring).
    name : str
        Exported Function name.
    reduce_from : int, optional
        Reduce the per-tick signals in the kernel, with the metrics window from this
        tick on: the output is then ``(reduced_rows(m, nu), W)``, per lane
        ``fault_index`` (-1: none), ``fault_code``, ``last_outside`` (-1: never),
        ``events`` (before the fault), then ``m`` rows of each of `CHANNEL_SUMS` and
        ``nu`` rows of ``sum_abs_du_after`` (`reduced_summary`).
    channels : int, optional
        Channels ``m`` (default ``k - 3``: signals without the applied input); the
        remaining ``nu = k - 3 - m`` signals are the applied input.

    Returns
    -------
    str
        The C file; input ``Z0`` dense ``(nz, W)``, output ``S`` dense ``(k, W * N)``
        (column ``n * W + b`` is lane ``b`` at tick ``n``), as `build_summary_run`,
        or the reduced ``(reduced_rows(m, nu), W)``.

    Raises
    ------
    Unsupported
        If the scalar C holds an instruction without a vector form.
    """
    W = int(lanes)
    mvec = _vector_calls(math, W)
    head, decls, stmts = _body(scalar_c)
    block, lane_stmts, slots = _hoist(stmts, mvec)
    protos = "\n".join(
        f"extern vd {sym}(vd{', vd' if fn == 'pow' else ''});" for fn, sym in sorted(mvec.items())
    )
    m = k - 3 if channels is None else int(channels)
    rows = reduced_rows(m, k - 3 - m) if reduce_from is not None else k
    api = _api(name, nz, rows, W, 1 if reduce_from is not None else samples)
    init, record, done = _per_tick_output(k, m, rows, reduce_from)
    return f"""{head}
/* ---- lane-vector rewrite (ftcontrol.simd): {W} lanes, math = {math} ---- */
#define W {W}
{_helpers(W, protos)}
{_step_functions(decls, block, lane_stmts)}
{_run_function(nz, k, max(1, slots), samples, init, record, done)}{api}
"""


def _vector_calls(math: str, W: int) -> dict:
    """The libmvec symbol of each vectorised call for ``math`` (empty for "exact": scalar libm per lane)."""
    if math == "libmvec":
        if W not in LIBMVEC:
            raise Unsupported(f"libmvec has no {W}-lane variant")
        return LIBMVEC[W]
    if math == "exact":
        return {}
    raise ValueError(f"math must be 'exact' or 'libmvec', not {math!r}")


def _per_tick_output(k: int, m: int, rows: int, reduce_from: Optional[int]) -> tuple:
    """``(init, per tick, done)`` C: every signal of every tick, or the reduction in the kernel."""
    if reduce_from is None:
        return "", _RECORD.format(k=k), ""
    nu = k - 3 - m
    sizes = dict(m=m, nu=max(nu, 1), nu_in=nu, first=int(reduce_from), rows=rows)
    return _REDUCE_INIT.format(**sizes), _REDUCE.format(**sizes), _reduce_done(m, nu, rows)


def _step_functions(decls: list, block: list, lane_stmts: list) -> str:
    """C of ``time_block`` (the time-only values of ``W`` ticks) and ``lane_step`` (one tick of ``W`` lanes)."""
    declared = "\n".join(f"  vd {d}" for d in decls)
    body = "\n".join("  " + line for line in lane_stmts)
    timed = "\n".join("  " + line for line in block)
    return f"""/* the time-only values of ticks j0 .. j0 + W - 1, one tick per vector element */
static void time_block(double j0, vd* H) {{
  vd jv;
  for (int i = 0; i < W; ++i) jv[i] = j0 + (double)i;
{timed}
}}

static void lane_step(const vd* zin, const vd* H, int kk, vd* zout, vd* sout) {{
{declared}
{body}
}}"""


def _run_function(nz: int, k: int, slots: int, samples: int, init: str, record: str, done: str) -> str:
    """C of ``lane_run``: ``samples`` ticks of ``W`` lanes from ``z0``, output by ``record``.

    Every `STOP_CHECK_TICKS` ticks it reads the stop flag of the kernel's Ctrl-C switch
    (one load, so the normal path does not slow down measurably) and returns 1 when it
    is set: a Ctrl-C is answered within that many ticks (`ftcontrol.simulation.interrupt`).
    """
    return f"""
{KERNEL_SWITCH_C}
static int lane_run(const casadi_real* z0, casadi_real* s) {{
  vd za[{nz}], zb[{nz}], so[{k}], H[{slots}];
  vd *zin = za, *zout = zb, *tmp;
  for (int i = 0; i < {nz}; ++i) for (int b = 0; b < W; ++b) za[i][b] = z0 ? z0[b * {nz} + i] : 0.0;
{init}  for (long n = 0; n < {samples}; ++n) {{
    if ((n & {STOP_CHECK_TICKS - 1}) == 0 && ft_stop) return 1;
    int kk = (int)(n % W);
    if (kk == 0) time_block((double)n, H);
    lane_step(zin, H, kk, zout, so);
{record}    tmp = zin; zin = zout; zout = tmp;
  }}
{done}  return 0;
}}
"""


def lane_math_prelude(lanes: int) -> str:
    """C of ``ft_sin``, ``ft_cos``, ``ft_pow``: one libmvec call of ``lanes`` lanes on a broadcast argument.

    Every lane of libmvec computes its own value with the same instructions, so the
    first lane of a call on ``(x, x, ...)`` is the value a SIMD lane holding ``x``
    gets. Scalar code that calls these (the segment kernel of a single run,
    `ftcontrol.simulation.segments`) therefore agrees with the SIMD lanes bit for bit.

    Parameters
    ----------
    lanes : int
        4 (AVX2) or 8 (AVX-512).
    """
    sym = LIBMVEC[int(lanes)]
    return f"""
typedef double ft_vd __attribute__((vector_size({8 * int(lanes)})));
extern ft_vd {sym["sin"]}(ft_vd);
extern ft_vd {sym["cos"]}(ft_vd);
extern ft_vd {sym["pow"]}(ft_vd, ft_vd);
static inline ft_vd ft_bc(double x) {{ ft_vd r; for (int i = 0; i < {int(lanes)}; ++i) r[i] = x; return r; }}
static inline double ft_sin(double x) {{ return {sym["sin"]}(ft_bc(x))[0]; }}
static inline double ft_cos(double x) {{ return {sym["cos"]}(ft_bc(x))[0]; }}
static inline double ft_pow(double x, double y) {{ return {sym["pow"]}(ft_bc(x), ft_bc(y))[0]; }}
"""


def _helpers(W: int, protos: str) -> str:
    """The vector type and the lane helpers of the rewritten C (``W`` lanes)."""
    return f"""typedef double vd __attribute__((vector_size({8 * W})));
typedef long long vl __attribute__((vector_size({8 * W})));
{protos}
static inline vd bc(double x) {{ vd r; for (int i = 0; i < W; ++i) r[i] = x; return r; }}
static inline vl bcl(long long x) {{ vl r; for (int i = 0; i < W; ++i) r[i] = x; return r; }}
/* a comparison mask (-1/0 per lane) as 1.0/0.0 */
static inline vd b2d(vl m) {{ return (vd)(m & (vl)bc(1.0)); }}
/* C truth of a double: non-zero, NaN included */
static inline vl truth(vd x) {{ return x != 0.0; }}
static inline vd sel(vl m, vd a, vd b) {{ return (vd)((m & (vl)a) | (~m & (vl)b)); }}
static inline vd vfabs(vd x) {{ return (vd)((vl)x & bcl(0x7fffffffffffffffLL)); }}
/* casadi_sign: -1, 1, or x itself (0, -0, NaN) */
static inline vd vsign(vd x) {{ return sel(x < 0.0, bc(-1.0), sel(x > 0.0, bc(1.0), x)); }}
#define LANES1(r, f, x) do {{ for (int i_ = 0; i_ < W; ++i_) r[i_] = f(x[i_]); }} while (0)
#define LANES2(r, f, x, y) do {{ for (int i_ = 0; i_ < W; ++i_) r[i_] = f(x[i_], y[i_]); }} while (0)
"""


#: The per-tick output of `vector_summary_source`: every signal of every lane.
_RECORD = """    if (s) for (int b = 0; b < W; ++b) for (int r = 0; r < {k}; ++r) s[(n * W + b) * {k} + r] = so[r][b];
"""
#: Per-channel running results of the kernel's reduction, in output order after the
#: four scalars (`reduced_summary`); then ``nu`` rows of ``sum_abs_du_after``. The C
#: arrays of `_REDUCE` are named ``ss sa sj ef el os`` in this order.
CHANNEL_SUMS = ("sum_sq_after", "sum_abs_after", "sum_tick_abs_after", "first_abs_after", "last_abs_after", "overshoot")


def reduced_rows(m: int, nu: int) -> int:
    """Rows per lane of the kernel's reduction: four scalars, `CHANNEL_SUMS` (``m`` each), ``nu``.

    Parameters
    ----------
    m, nu : int
        Channels and inputs.
    """
    return 4 + len(CHANNEL_SUMS) * m + nu


#: The reduction in the kernel (`reduce_from`): as `ftcontrol.simulation.lockstep.summarise`,
#: tick by tick (definitions: `ftcontrol.simulation.summaries.window_sums`, `overshoot_lanes`).
_REDUCE_INIT = """  double fi[W], fc[W], lo[W], ev[W];
  double ss[{m}][W], sa[{m}][W], sj[{m}][W], ef[{m}][W], el[{m}][W], os[{m}][W], sg[{m}][W], cr[{m}][W];
  double tv[{nu}][W], pu[{nu}][W];
  for (int b = 0; b < W; ++b) {{
    fi[b] = -1.0; fc[b] = 0.0; lo[b] = -1.0; ev[b] = 0.0;
    for (int r = 0; r < {m}; ++r) ss[r][b] = sa[r][b] = sj[r][b] = ef[r][b] = el[r][b] = os[r][b] = sg[r][b] = cr[r][b] = 0.0;
    for (int r = 0; r < {nu}; ++r) tv[r][b] = pu[r][b] = 0.0;
  }}
"""
# The overshoot follows `overshoot_lanes`: the sign of e1 at tick 0 (0 for 0 or NaN), the
# first tick on the other side (or on the reference), the running maximum after it
# (a NaN never wins the comparison, as np.fmax skips it).
_REDUCE = """    for (int b = 0; b < W; ++b) {{
      if (fi[b] < 0.0 && so[{m} + 2][b] != 0.0) {{ fi[b] = (double)n; fc[b] = so[{m} + 2][b]; }}
      if (so[0][b] > 0.5) lo[b] = (double)n;
      if (fi[b] < 0.0 && so[{m} + 1][b] > 0.5) ev[b] += 1.0;
      for (int r = 0; r < {m}; ++r) {{
        double e = so[1 + r][b], a = fabs(e);
        if (n == 0) sg[r][b] = (double)((e > 0.0) - (e < 0.0));
        if (sg[r][b] != 0.0 && cr[r][b] == 0.0 && sg[r][b] * e <= 0.0) cr[r][b] = 1.0;
        if (cr[r][b] != 0.0 && -sg[r][b] * e > os[r][b]) os[r][b] = -sg[r][b] * e;
        if (n >= {first}) {{
          ss[r][b] += e * e; sa[r][b] += a; sj[r][b] += (double)n * a;
          if (n == {first}) ef[r][b] = a;
          el[r][b] = a;
        }}
      }}
      for (int r = 0; r < {nu_in}; ++r) {{
        double v = so[{m} + 3 + r][b];
        if (n > {first}) tv[r][b] += fabs(v - pu[r][b]);
        pu[r][b] = v;
      }}
    }}
"""


def _reduce_done(m: int, nu: int, rows: int) -> str:
    """C that writes the reduction of every lane: the layout of `reduced_summary`."""
    blocks = "\n".join(f"    for (int r = 0; r < {m}; ++r) o[{4 + q * m} + r] = {name}[r][b];"
                       for q, name in enumerate(("ss", "sa", "sj", "ef", "el", "os")))
    return f"""  if (s) for (int b = 0; b < W; ++b) {{
    double* o = s + b * {rows};
    o[0] = fi[b]; o[1] = fc[b]; o[2] = lo[b]; o[3] = ev[b];
{blocks}
    for (int r = 0; r < {nu}; ++r) o[{4 + len(CHANNEL_SUMS) * m} + r] = tv[r][b];
  }}
"""


def reduced_summary(R: np.ndarray, samples: int, first: int, m: int) -> dict:
    """The dict of `ftcontrol.simulation.lockstep.summarise` from the kernel's reduction.

    Parameters
    ----------
    R : ndarray, shape (B, reduced_rows(m, nu))
        Per run: ``fault_index, fault_code, last_outside, events``, then ``m`` values
        of each of `CHANNEL_SUMS`, then ``nu`` of ``sum_abs_du_after``.
    samples : int
        Ticks ``N``.
    first : int
        First tick of the metrics window.
    m : int
        Channels.
    """
    settle = settle_index_after(R[:, 2].astype(np.int64), samples)  # the one definition of the settling tick
    out = {"fault_index": R[:, 0].astype(np.int64), "fault_code": R[:, 1].astype(np.int64), "settle_index": settle,
           "events": R[:, 3].astype(np.int64)}
    for q, name in enumerate(CHANNEL_SUMS):
        out[name] = R[:, 4 + q * m : 4 + (q + 1) * m].copy()
    out["sum_abs_du_after"] = R[:, 4 + len(CHANNEL_SUMS) * m :].copy()
    out["ticks_after"] = samples - first
    return out


def _api(name: str, nz: int, k: int, W: int, samples: int) -> str:
    return f"""
static const casadi_int lane_s_in[3] = {{{nz}, {W}, 1}};
static const casadi_int lane_s_out[3] = {{{k}, {W * samples}, 1}};
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  return lane_run(arg[0], res[0]);
}}
CASADI_SYMBOL_EXPORT int {name}_checkout(void) {{ return 0; }}
CASADI_SYMBOL_EXPORT void {name}_release(int mem) {{ }}
CASADI_SYMBOL_EXPORT void {name}_incref(void) {{ }}
CASADI_SYMBOL_EXPORT void {name}_decref(void) {{ }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return 1; }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_out(void) {{ return 1; }}
CASADI_SYMBOL_EXPORT casadi_real {name}_default_in(casadi_int i) {{ return 0; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_in(casadi_int i) {{ return i == 0 ? "Z0" : 0; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_out(casadi_int i) {{ return i == 0 ? "S" : 0; }}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{ return i == 0 ? lane_s_in : 0; }}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{ return i == 0 ? lane_s_out : 0; }}
CASADI_SYMBOL_EXPORT int {name}_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {{
  if (sz_arg) *sz_arg = 1;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}}
#ifdef __cplusplus
}} /* extern "C" */
#endif
"""


def cpu_flags() -> frozenset:
    """The CPU's feature flags from ``/proc/cpuinfo`` (empty off Linux/x86-64)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


#: Vector width -> (CPU flag it needs, gcc ISA flag); the x86-64 vector-ABI variants of libmvec.
SIMD_ISA = {4: ("avx2", "-mavx2"), 8: ("avx512f", "-mavx512f")}


def resolve_vector_math(vector_math: str = "libmvec") -> tuple:
    """``(math, lanes)`` this machine runs for ``vector_math``: the widest libmvec variant, or exact.

    Parameters
    ----------
    vector_math : {"libmvec", "exact"}

    Returns
    -------
    tuple
        ``("libmvec", 8)`` with AVX-512, ``("libmvec", 4)`` with AVX2, else
        ``("exact", 4)`` (a `RuntimeWarning` says why); ``("exact", 4)`` for "exact".
        `Engine.run` and `Engine.summaries` both ask here, so a single run and a
        batch always use the same arithmetic.
    """
    if vector_math == "exact":
        return "exact", 4
    if vector_math != "libmvec":
        raise ValueError(f"vector_math must be 'libmvec' or 'exact', not {vector_math!r}")
    from symbolic.codegen import compiler as cc

    from .cache import cache_directory

    flags = cpu_flags()
    lanes = 8 if "avx512f" in flags else 4 if "avx2" in flags else 0
    why = ("the CPU has neither AVX2 nor AVX-512" if not lanes else "no C compiler" if cc.find_compiler() is None
           else "no trusted cache directory" if cache_directory() is None else None)
    if why is None:
        return "libmvec", lanes
    import warnings

    warnings.warn(f"vector_math='libmvec' unavailable ({why}); using exact scalar libm", RuntimeWarning, stacklevel=3)
    return "exact", 4


def compile_simd(step: ca.Function, model, lanes: int, band: float, samples: int, math: str,
                 reduce_from: Optional[int] = None) -> ca.Function:
    """The SIMD summary run for ``lanes`` lanes, compiled and cached on disk (`simd_library`), loaded.

    Parameters
    ----------
    step, model, lanes, band, samples, math, reduce_from
        As `simd_library`, which also says what it raises.
    """
    return ca.external("summary_run", str(simd_library(step, model, lanes, band, samples, math, reduce_from)))


def simd_library(step: ca.Function, model, lanes: int, band: float, samples: int, math: str,
                 reduce_from: Optional[int] = None) -> Path:
    """The shared library of the SIMD summary run for ``lanes`` lanes, compiled and cached on disk.

    Parameters
    ----------
    step : casadi.Function
        The engine's sample step.
    model : LoopModel
    lanes : int
        Vector width (4 needs AVX2, 8 AVX-512).
    band : float
        Settling band.
    samples : int
        Ticks ``N``.
    math : {"exact", "libmvec"}
        See `vector_summary_source`.
    reduce_from : int, optional
        Reduce in the kernel, RMS window from this tick (see `vector_summary_source`).

    Returns
    -------
    pathlib.Path
        The library; it exports ``summary_run`` (CasADi's external API) and the
        Ctrl-C switch of `ftcontrol.simulation.interrupt` (``ft_arm``, ``ft_disarm``).

    Raises
    ------
    Unsupported
        When the CPU, the compiler or the step cannot take the vector path (the
        caller keeps the scalar one). The ISA flag is chosen from the running CPU,
        and the cache key holds the source and every flag, so a library built for
        one CPU is never loaded on another that lacks the instructions.
    """
    from symbolic.codegen import compiler as cc

    from .cache import OPT, cache_directory, cached_library
    from .lockstep import build_lockstep, summary_rows

    isa = SIMD_ISA.get(int(lanes))
    if isa is None or isa[0] not in cpu_flags():
        raise Unsupported(f"{lanes} SIMD lanes need the CPU flag {isa[0] if isa else '(none)'}")
    if cc.find_compiler() is None or cache_directory() is None:
        raise Unsupported("the SIMD path needs gcc and a trusted cache directory")
    one = build_lockstep(step, model, 1, band)
    scratch = Path(tempfile.mkdtemp(dir=cc.private_directory()))
    try:
        scalar = cc.generate_c(one, scratch, "lane").read_text()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    code = vector_summary_source(scalar, lanes, step.size1_in(0), summary_rows(model), samples, math=math, reduce_from=reduce_from,
                                 channels=model.m)
    flags = [OPT, isa[1], *cc.MATH_FLAGS]

    def build(target) -> None:
        source = target.with_name("simd.c")
        source.write_text(code)
        cmd = [cc.find_compiler(), "-shared", "-fPIC", *flags, "-o", str(target), str(source), "-lmvec", "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise Unsupported(f"the SIMD build failed: {proc.stderr.strip()[:500]}")

    return cached_library("simd", code.encode(), " ".join(flags), build)
