"""Benchmark: Monte Carlo throughput of the 10 s manipulator loop against the SIMD floor, from one run.

Prints, in one run, wall *and* CPU time (the machine may be shared: CPU time per
run is the figure that does not depend on what else runs):

1. `ftcontrol.monte_carlo` end to end (chunks, files, manifest) with the default
   options (``vector_math="libmvec"``, SIMD lanes) on ``--workers`` threads, and
   with ``vector_math="exact"``; runs/s measured (wall) and runs/s on that many
   free cores (``workers / CPU time per run``);
2. the kernels alone, one thread: `Engine.summaries` with SIMD libmvec lanes and
   with scalar lock-step lanes (``vector_math=None``);
3. the **SIMD floor**, estimated as follows: the instructions of one tick of the
   SIMD lane code (`ftcontrol.simulation.simd`) are counted by kind (libmvec calls,
   vector ``+ - *``, vector ``/``, lane helpers, per-lane scalar calls; the
   time-only block, vectorised over ``W`` ticks, counts ``1/W`` per tick), each kind's cost is measured by a C micro-benchmark compiled
   with the same flags (throughput: independent operations, no dependency chain),
   and ``floor = N / W * sum(count * cost)`` per run (``W`` lanes per instruction,
   ``N`` ticks). It is an estimate, not a strict bound: loads, stores and latency
   are left out (which would raise it), and the sum leaves out that the divider,
   the vector ALUs and the libmvec calls overlap in the core (which lowers it);
4. peak RSS of a --memory-runs Monte Carlo of short runs streamed to disk.

Run: ``.venv/bin/python benchmarks/montecarlo.py``.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def memory_child(runs: int, duration: float) -> None:
    import ftcontrol

    problem = ftcontrol.load_problem("manipulator")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        res = ftcontrol.monte_carlo(problem, runs=runs, radius=0.5, seed=0, out=os.path.join(out, "mc"), chunk_size=1024,
                                    **{"simulation.duration": duration, "simulation.metrics_from": 0.0})
        wall = time.perf_counter() - t0
        assert len(res) == runs and res.complete
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # VmHWM is reset by exec, so it is this process's own peak (ru_maxrss may carry the parent's).
    try:
        hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        hwm = float("nan")
    print(f"{runs} runs of {duration} s streamed to disk in {wall:.1f} s: peak RSS {hwm:.0f} MB (VmHWM), getrusage {peak:.0f} MB")


def tick_profile(code: str, W: int) -> Counter:
    """Instructions of one tick of the SIMD lane code, by kind (the time-only block counts 1/W per tick)."""
    c: Counter = Counter()
    block = code.split("static void time_block(")[1].split("static void lane_step(")[0]
    lanes = code.split("static void lane_step(")[1].split("static int lane_run")[0]
    for body, weight in ((lanes, 1.0), (block, 1.0 / W)):
        for line in (raw.strip() for raw in body.splitlines()):
            if not line or line.startswith(("vd ", "double ", "{", "}", "for ")):
                continue
            if "_ZGV" in line:
                c["libmvec call"] += weight
            elif line.startswith("LANES"):
                c["per-lane scalar call"] += weight
            elif re.match(r"(a\d+|H\[\d+\])=\([\w\[\]]+/[\w\[\]]+\);", line):
                c["vector /"] += weight
            elif re.match(r"(a\d+|H\[\d+\])=\([\w\[\]]+[-+*][\w\[\]]+\);", line) or re.match(r"(a\d+|H\[\d+\])=(b2d|sel|vfabs|vsign)\(", line):
                c["vector op"] += weight  # + - * and the bit-operation helpers
    return c


MICRO = r"""
typedef double vd __attribute__((vector_size(%(bytes)d)));
extern vd %(sin)s(vd); extern vd %(cos)s(vd); extern vd %(pow)s(vd, vd);
#include <math.h>
static vd bcv(double x) { vd r; for (int i = 0; i < %(W)d; ++i) r[i] = x; return r; }
/* four independent calls per iteration: throughput, as in the tick, where calls do not wait on each other */
#define CALLS(name, call) double name(long n) { vd x0 = bcv(0.3), x1 = bcv(0.5), x2 = bcv(0.7), x3 = bcv(0.9), \
  s0 = bcv(0.0), s1 = s0, s2 = s0, s3 = s0; \
  for (long k = 0; k < n; ++k) { s0 += call(x0); s1 += call(x1); s2 += call(x2); s3 += call(x3); \
    x0 += 1e-6; x1 += 1e-6; x2 += 1e-6; x3 += 1e-6; } return (s0 + s1 + s2 + s3)[0]; }
#define POW07(x) %(pow)s(x, bcv(0.7))
CALLS(m_sin, %(sin)s)
CALLS(m_cos, %(cos)s)
CALLS(m_pow, POW07)
double m_op(long n) { vd a[8], b = bcv(1.0000001), c = bcv(1e-9);
  for (int i = 0; i < 8; ++i) a[i] = bcv(1.0 + i);
  for (long k = 0; k < n; ++k) for (int i = 0; i < 8; ++i) a[i] = a[i] * b + c;  /* 16 ops */
  vd s = bcv(0.0); for (int i = 0; i < 8; ++i) s += a[i]; return s[0]; }
double m_div(long n) { vd a[8], b = bcv(1.0000001);
  for (int i = 0; i < 8; ++i) a[i] = bcv(1.0 + i);
  for (long k = 0; k < n; ++k) for (int i = 0; i < 8; ++i) a[i] = a[i] / b;
  vd s = bcv(0.0); for (int i = 0; i < 8; ++i) s += a[i]; return s[0]; }
double m_fmin(long n) { volatile double x = 0.3; double s = 0; for (long k = 0; k < n; ++k) s += fmin(x, 0.5); return s; }
"""


def micro_costs(W: int) -> dict:
    """Seconds per instruction of each kind (`tick_profile`), measured in C with the engine's flags."""
    from ftcontrol.simulation.simd import LIBMVEC, SIMD_ISA
    from symbolic.codegen import compiler as cc

    sym = LIBMVEC[W]
    with tempfile.TemporaryDirectory() as tmp:
        src, lib = Path(tmp) / "micro.c", Path(tmp) / "micro.so"
        src.write_text(MICRO % {"bytes": 8 * W, "W": W, **sym})
        subprocess.run([cc.find_compiler(), "-shared", "-fPIC", "-O2", SIMD_ISA[W][1], *cc.MATH_FLAGS, "-o", str(lib), str(src),
                        "-lmvec", "-lm"], check=True)
        so = ctypes.CDLL(str(lib))

        def per(name: str, n: int, ops: int) -> float:
            fn = getattr(so, name)
            fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_long]
            fn(n // 10)
            best = np.inf
            for _ in range(5):
                c = time.process_time()
                fn(n)
                best = min(best, time.process_time() - c)
            return best / (n * ops)

        call = (per("m_sin", 50_000, 4) + per("m_cos", 50_000, 4) + per("m_pow", 50_000, 4)) / 3
        return {"libmvec call": call, "vector op": per("m_op", 200_000, 16), "vector /": per("m_div", 200_000, 8),
                "per-lane scalar call": W * per("m_fmin", 2_000_000, 1)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=512, help="runs of the throughput measurement")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--memory-runs", type=int, default=100_000)
    parser.add_argument("--memory-duration", type=float, default=0.01)
    parser.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.memory_child:
        memory_child(args.memory_runs, args.memory_duration)
        return 0

    import ftcontrol
    from ftcontrol.batch.plan import initial_states
    from ftcontrol.simulation import engine_for
    from ftcontrol.simulation.lockstep import build_lockstep, summary_rows
    from ftcontrol.simulation.simd import resolve_vector_math, vector_summary_source
    from symbolic.codegen import compiler as cc

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    problem = ftcontrol.load_problem("manipulator")
    eng = engine_for(problem, "proposed")
    model, N = eng.model, eng.samples
    s = problem.simulation
    math, W = resolve_vector_math("libmvec")
    print(f"default arithmetic on this CPU: {math}, {W} lanes per instruction")

    # 1. monte_carlo end to end, default options, and exact.
    mc, rows = {}, {}
    for vm in (None, "exact"):
        with tempfile.TemporaryDirectory() as out:
            ftcontrol.monte_carlo(problem, runs=16, radius=0.5, seed=1, workers=args.workers, out=os.path.join(out, "warm"),
                                  vector_math=vm)
            best = (np.inf, np.inf)
            for r in range(args.repeat):
                res, w, c = timed(lambda: ftcontrol.monte_carlo(problem, runs=args.runs, radius=0.5, seed=0, workers=args.workers,
                                                               out=os.path.join(out, f"mc{r}"), vector_math=vm))
                best = (min(best[0], w), min(best[1], c))
        mc[vm] = best
        rows[vm] = res
        name = "default (libmvec)" if vm is None else vm
        print(f"monte_carlo {name:17s} {args.workers} threads: {args.runs / best[0]:6.0f} runs/s wall, "
              f"{best[1] / args.runs * 1e3:5.2f} ms CPU/run = {args.workers * args.runs / best[1]:6.0f} runs/s on "
              f"{args.workers} free cores")

    a, b = rows[None], rows["exact"]
    dev = np.abs(a["events"] - b["events"])
    ds = np.abs(a["settling_time"] - b["settling_time"])
    print(f"  default vs exact rows: statuses {'equal' if np.array_equal(a['status'], b['status']) else 'DIFFER'}, events "
          f"differ in {np.count_nonzero(dev)} of {len(dev)} runs (max {dev.max()}), settling time max |diff| "
          f"{np.nanmax(ds) if np.isfinite(ds).any() else 0.0:.3g} s")

    # 1b. a batch's cost against its size (default options).
    sizes, cpu = (64, 256, 1024), []
    with tempfile.TemporaryDirectory() as out:
        for n in sizes:
            _, w, c = timed(lambda: ftcontrol.monte_carlo(problem, runs=n, radius=0.5, seed=2, workers=args.workers,
                                                         out=os.path.join(out, f"size{n}")))
            cpu.append(c)
    slope = np.polyfit(np.log(sizes), np.log(cpu), 1)[0]
    print(f"  batch CPU time for {sizes} runs: {', '.join(f'{c:.2f} s' for c in cpu)} -> cost ~ runs^{slope:.3f}")

    # 2. the kernels alone, one thread.
    x0s = initial_states(model.x0, 0.5, 0, 0, 128)
    kern = {}
    for label, vm, lanes in (("SIMD libmvec", "libmvec", W), ("scalar lock-step (exact)", None, 4)):
        eng.summaries(x0s[:lanes], band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes, vector_math=vm)
        _, w, c = timed(lambda: eng.summaries(x0s, band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes, vector_math=vm))
        kern[label] = c / len(x0s)
        print(f"Engine.summaries {label:26s} x{lanes}: {c / len(x0s) * 1e3:5.2f} ms CPU/run (1 thread)")

    # 3. the SIMD floor.
    with tempfile.TemporaryDirectory() as tmp:
        scalar = cc.generate_c(build_lockstep(eng.step, model, 1, s.settle_band), Path(tmp), "lane").read_text()
    code = vector_summary_source(scalar, W, eng.step.size1_in(0), summary_rows(model), N, math="libmvec", channels=model.m)
    counts = tick_profile(code, W)
    costs = micro_costs(W)
    per_tick = sum(counts[k] * costs[k] for k in counts)
    floor = per_tick * N / W
    print(f"\nestimated SIMD floor: one tick of {W} lanes =")
    for k in sorted(counts):
        print(f"  {counts[k]:7.1f} x {k:22s} {costs[k] * 1e9:6.2f} ns = {counts[k] * costs[k] * 1e6:6.2f} us")
    print(f"  per run: {per_tick * 1e6:.2f} us x {N} ticks / {W} lanes = {floor * 1e3:.2f} ms CPU "
          f"-> {args.workers / floor:.0f} runs/s on {args.workers} cores")

    rate = args.workers * args.runs / mc[None][1]
    print("\nratios (CPU time, same run):")
    print(f"  monte_carlo default, runs/s on {args.workers} free cores   {rate:7.0f}     (goal >= 500, stretch 700; "
          f"wall measured {args.runs / mc[None][0]:.0f} on this machine's load)")
    print(f"  monte_carlo default / estimated SIMD floor (runs/s) {rate / (args.workers / floor):5.2f}")
    print(f"  monte_carlo exact / default (CPU per run)     {mc['exact'][1] / mc[None][1]:7.2f} x")
    print(f"  monte_carlo default / SIMD kernel alone (CPU) {mc[None][1] / args.runs / kern['SIMD libmvec']:7.2f} x")

    # 4. memory, in a fresh process so the peak is this run's alone.
    print()
    sys.stdout.flush()
    subprocess.run([sys.executable, __file__, "--memory-child", "--memory-runs", str(args.memory_runs),
                    "--memory-duration", str(args.memory_duration)], check=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
