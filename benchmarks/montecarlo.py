"""Benchmark: Monte Carlo throughput of the 10 s manipulator loop, and the baselines.

Prints, in one run, wall *and* CPU time (the second core may be busy with other work):

1. ftcontrol `monte_carlo` runs/s (in process, CasADi ``map`` threads = --workers),
   with the default ``vector_math="exact"`` and with ``"libmvec"``;
2. the lock-step lane count: 1 (scalar compiled code, one run per call of the
   group function) against 4 and 8 runs advanced together (time-only signals shared
   after common-subexpression elimination): the faster is the engine's default;
   and SIMD lanes (`ftcontrol.simd`, ``vector_math="exact"`` and ``"libmvec"``);
3. a single run: `Engine.run` against a bare CasADi JIT ``mapaccum`` of the same step;
4. Python tick loops, scaled from --numpy-ticks: the NumPy reference stepper
   (`ftcontrol.reference_stepper`, one run at a time), and the same tick loop
   vectorised across 16 runs (one numeric call of the step mapped over the runs'
   ``(nz, 16)`` array per tick);
5. python-control ``input_output_response`` of the loop as a discrete `nlsys`, per run;
6. peak RSS (``resource.getrusage``) of a --memory-runs Monte Carlo of short runs
   streamed to disk (per-run summaries only are kept).

Run: ``.venv/bin/python benchmarks/montecarlo.py`` (about 2 minutes on 2 cores).
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def best(fn, repeat):
    fn()
    res = [timed(fn) for _ in range(repeat)]
    return min(r[1] for r in res), min(r[2] for r in res)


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
    # Linux carries ru_maxrss across fork + exec (a child started by a big parent reports
    # the parent's peak); VmHWM is reset by exec, so it is this process's own peak.
    try:
        hwm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM")) / 1024
    except (OSError, StopIteration):
        hwm = float("nan")
    print(f"{runs} runs of {duration} s streamed to disk in {wall:.1f} s: peak RSS {hwm:.0f} MB (VmHWM), getrusage {peak:.0f} MB")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=256, help="runs of the throughput measurement")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--numpy-ticks", type=int, default=200, help="ticks of the NumPy baseline (scaled to 10 s)")
    parser.add_argument("--pc-ticks", type=int, default=1000, help="ticks of the python-control baseline (scaled to 10 s)")
    parser.add_argument("--memory-runs", type=int, default=100_000)
    parser.add_argument("--memory-duration", type=float, default=0.01)
    parser.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.memory_child:
        memory_child(args.memory_runs, args.memory_duration)
        return 0

    import casadi as ca
    import control

    import ftcontrol
    from ftcontrol.simulation.runner import build_run, initial_state
    from ftcontrol.execution import initial_states
    from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
    from ftcontrol.simulation import engine_for
    from symbolic.compiler import jit_options

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    problem = ftcontrol.load_problem("manipulator")
    eng = engine_for(problem, "proposed")
    model, N = eng.model, eng.samples
    s = problem.simulation
    x0s = initial_states(model.x0, 0.5, 0, 0, args.runs)
    step = eng.step

    # 2. lanes: scalar vs lock-step, one thread, CPU time per run.
    print(f"\nlock-step lanes ({args.runs} runs of {N} ticks, 1 thread):")
    per_lane = {}
    for lanes in (1, 4, 8):
        _, wc, cc = timed(lambda: eng.summaries(x0s[:lanes], band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes))
        _, w, c = timed(lambda: eng.summaries(x0s, band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes))
        per_lane[lanes] = c / args.runs
        print(f"  lanes {lanes}: {c / args.runs * 1e3:6.2f} ms CPU/run, {args.runs / w:6.0f} runs/s wall   (first call incl. compile {wc:.1f} s)")

    # 2b. SIMD lanes (ftcontrol.simd): one vector instruction advances 4 (AVX2) or 8
    # (AVX-512) runs; "exact" keeps scalar libm per lane (bit-identical to the scalar
    # lanes), "libmvec" uses glibc's vector sin/cos/pow (within 4 ulp per call).
    import warnings

    ref = eng.summaries(x0s, band=s.settle_band, metrics_from=s.metrics_from, lanes=8)
    print(f"\nSIMD lanes ({args.runs} runs, 1 thread; same runs as above):")
    simd = {}
    for vm in ("exact", "libmvec"):
        for lanes in (4, 8):
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)
                try:
                    eng.summaries(x0s[:lanes], band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes, vector_math=vm)
                except RuntimeWarning as exc:
                    print(f"  {vm} x{lanes}: unavailable ({exc})")
                    continue
            got, w, c = timed(lambda: eng.summaries(x0s, band=s.settle_band, metrics_from=s.metrics_from, lanes=lanes, vector_math=vm))
            simd[(vm, lanes)] = c / args.runs
            same = all(np.array_equal(got[k], ref[k]) for k in ref)
            dev = np.max(np.abs(got["events"] - ref["events"]))
            print(f"  {vm:7s} x{lanes}: {c / args.runs * 1e3:6.2f} ms CPU/run, {args.runs / w:6.0f} runs/s wall   "
                  f"{'bit-identical to scalar lanes' if same else f'events differ by <= {dev} per run'}")

    # 1. monte_carlo end to end (chunks, files, manifest), threads = workers, for the
    # default exact path (rows bit-identical to simulate()) and the libmvec SIMD path.
    mc = {}
    for vm in ("exact", "libmvec"):
        with tempfile.TemporaryDirectory() as out:
            ftcontrol.monte_carlo(problem, runs=8, radius=0.5, seed=1, workers=args.workers, out=os.path.join(out, "warm"),
                                  vector_math=vm)
            res, w, c = timed(lambda: ftcontrol.monte_carlo(problem, runs=args.runs, radius=0.5, seed=0, workers=args.workers,
                                                             out=os.path.join(out, "mc"), vector_math=vm))
        mc[vm] = (args.runs / w, c / args.runs, res)
        print(f"\nftcontrol monte_carlo, vector_math={vm}, {args.workers} threads: {args.runs / w:.0f} runs/s wall, "
              f"{c / args.runs * 1e3:.2f} ms CPU/run (= {args.runs / c:.0f} runs/s per free core; {res.summary()[0]['ok']} ok)")
    mc_rate, mc_cpu, _ = mc["exact"]
    a, b = mc["exact"][2], mc["libmvec"][2]
    dev = np.abs(b["events"] - a["events"])
    ds = np.abs(b["settling_time"] - a["settling_time"])
    print(f"  libmvec rows vs exact rows: statuses {'equal' if np.array_equal(a['status'], b['status']) else 'DIFFER'}, "
          f"events differ in {np.count_nonzero(dev)} of {len(dev)} runs (max {dev.max()}), "
          f"settling time max |diff| {np.nanmax(ds) if np.isfinite(ds).any() else 0.0:.3g} s")

    # 3. single run vs bare CasADi JIT mapaccum of the same step.
    z0 = initial_state(model)
    run = build_run(eng.step, N, z0.size)
    bare = ca.Function("bare", [run.mx_in(0)], run.call([run.mx_in(0)]), jit_options("-O2"))
    t_eng_w, t_eng_c = best(eng.run, args.repeat)
    t_bare_w, t_bare_c = best(lambda: bare(z0), args.repeat)
    np.testing.assert_allclose(np.asarray(bare(z0)), np.asarray(eng.run_function(z0)), rtol=0, atol=1e-9)

    # 4. baselines with a Python tick loop: (a) the NumPy reference stepper, one run
    # at a time; (b) the same tick loop vectorised across B runs: one numeric call of
    # the step mapped over B columns per tick (arrays (nz, B)), no compiled loop.
    loop = from_loop_model(model)
    B = 16
    _, w_np, c_np = timed(lambda: [simulate_reference(loop, x0s[b], args.numpy_ticks, p=model.p0) for b in range(B)])
    np_per_run = c_np / B * N / args.numpy_ticks
    wide = step.map(B)
    Z = np.column_stack([initial_state(model, x0s[b]) for b in range(B)])

    def vec_loop():
        z = Z
        for j in range(args.numpy_ticks):
            z = np.asarray(wide(z, float(j))[0])
        return z

    _, w_vec, c_vec = timed(vec_loop)
    vec_per_run = c_vec / B * N / args.numpy_ticks

    # 5. python-control input_output_response, per run.

    def updfcn(t, z, u, params):
        return np.asarray(step(z, round(t / model.sample_time))[0]).reshape(-1)

    sys_pc = control.nlsys(updfcn, lambda t, z, u, params: z[: model.nx], states=z0.size, inputs=0, outputs=model.nx,
                           dt=model.sample_time, name="loop")
    tgrid = np.arange(args.pc_ticks) * model.sample_time
    _, w_pc, c_pc = timed(lambda: control.input_output_response(sys_pc, tgrid, X0=z0))
    pc_per_run = c_pc * N / args.pc_ticks

    best_lane = min(per_lane, key=per_lane.get)
    print(f"\nper 10 s run (CPU time):")
    print(f"  {'ftcontrol Monte Carlo (per run, lanes ' + str(best_lane) + ')':48s} {per_lane[best_lane] * 1e3:9.2f} ms")
    print(f"  {'ftcontrol Engine.run (single run, full record)':48s} {t_eng_c * 1e3:9.2f} ms   (wall {t_eng_w * 1e3:.2f})")
    print(f"  {'bare CasADi JIT mapaccum of the same step':48s} {t_bare_c * 1e3:9.2f} ms   (wall {t_bare_w * 1e3:.2f})")
    print(f"  {'NumPy loop (reference_stepper), per run':48s} {np_per_run * 1e3:9.1f} ms   (scaled from {args.numpy_ticks} ticks)")
    print(f"  {'Python tick loop vectorised across 16 runs':48s} {vec_per_run * 1e3:9.1f} ms   (scaled from {args.numpy_ticks} ticks)")
    print(f"  {'python-control input_output_response':48s} {pc_per_run * 1e3:9.1f} ms   (scaled from {args.pc_ticks} ticks)")
    print("ratios:")
    print(f"  Engine.run / bare CasADi JIT (CPU)        {t_eng_c / t_bare_c:7.2f} x   (goal <= 1.3)")
    print(f"  lanes 1 / lanes {best_lane} (CPU per run)           {per_lane[1] / per_lane[best_lane]:7.2f} x")
    print(f"  NumPy loop / ftcontrol Monte Carlo        {np_per_run / per_lane[best_lane]:7.1f} x")
    print(f"  vectorised loop / ftcontrol Monte Carlo   {vec_per_run / per_lane[best_lane]:7.1f} x")
    print(f"  python-control / ftcontrol Monte Carlo    {pc_per_run / per_lane[best_lane]:7.1f} x")
    print(f"  runs/s on 2 free cores (from CPU/run)     {2 / mc_cpu:7.0f}     (goal >= 300, stretch 400; wall measured {mc_rate:.0f})")
    print(f"  same, monte_carlo vector_math='libmvec'   {2 / mc['libmvec'][1]:7.0f}     (wall measured {mc['libmvec'][0]:.0f})")
    for (vm, lanes), c in simd.items():
        print(f"  runs/s on 2 free cores, SIMD {vm} x{lanes} {2 / c:7.0f}     (from CPU/run, Engine.summaries)")

    # 6. memory, in a fresh process so the peak is this run's alone.
    print()
    sys.stdout.flush()
    subprocess.run([sys.executable, __file__, "--memory-child", "--memory-runs", str(args.memory_runs),
                    "--memory-duration", str(args.memory_duration)], check=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
