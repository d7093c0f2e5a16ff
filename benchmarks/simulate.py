"""Benchmark: the 10 s manipulator loop (1 kHz, RK4 x 4) four ways, and the ratios.

1. ftcontrol's compiled engine (`Engine.run`: the compiled ``mapaccum`` plus the
   Python around it: initial state, unpacking), and a whole `simulate()` call on a
   cached engine (validation, verification verdict, labelled result);
2. a bare CasADi JIT ``mapaccum`` of the *same* sample-step Function, compiled with
   CasADi's own JIT (``jit=True``, gcc) and called directly;
3. python-control: ``input_output_response`` of a discrete-time `control.nlsys`
   whose update function is the same sample step (evaluated per tick by CasADi);
4. a plain Python loop: `ftcontrol.reference_stepper` (the tick in NumPy/``math``;
   the plant, law and maps are CasADi numeric calls).

Times are the best of ``--repeat`` runs after one warm-up; compile times are
printed separately. Run: ``.venv/bin/python benchmarks/simulate.py``.
"""
from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np


def best(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--python-samples", type=int, default=2000,
                        help="ticks run by the two per-step Python baselines (their time is scaled to 10 s)")
    args = parser.parse_args(argv)

    import control

    from ftcontrol.simulation.runner import build_run, initial_state
    from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
    from ftcontrol.simulation import engine_for, simulate
    from symbolic.compiler import jit_options
    from symbolic.problem_file import load_problem

    problem = load_problem("manipulator")
    t0 = time.perf_counter()
    eng = engine_for(problem, "proposed")
    t_build = time.perf_counter() - t0
    model, N = eng.model, eng.samples
    print(f"manipulator: {N} samples of {model.sample_time} s, RK4 x {model.substeps}; derive + build + gcc: {t_build:.2f} s")

    t_engine = best(eng.run, args.repeat)
    t_simulate = best(lambda: simulate(problem, "proposed"), args.repeat)

    # Bare CasADi: the same step, mapaccum, CasADi's own JIT, called directly.
    z0 = initial_state(model)
    t0 = time.perf_counter()
    run = build_run(eng.step, N, z0.size)
    bare = ca.Function("bare", [run.mx_in(0)], run.call([run.mx_in(0)]), jit_options("-O2"))
    bare(z0)
    t_bare_compile = time.perf_counter() - t0
    t_bare = best(lambda: bare(z0), args.repeat)
    np.testing.assert_allclose(np.asarray(bare(z0)), np.asarray(eng.run_function(z0)), rtol=0, atol=1e-9)

    # python-control: discrete-time nlsys whose update is the sample step.
    n_py = min(args.python_samples, N)
    step = eng.step
    nz = z0.size

    def updfcn(t, z, u, params):
        return np.asarray(step(z, round(t / model.sample_time))[0]).reshape(-1)

    def outfcn(t, z, u, params):
        return z[: model.nx]

    sys = control.nlsys(updfcn, outfcn, states=nz, inputs=0, outputs=model.nx, dt=model.sample_time, name="manipulator_loop")
    tgrid = np.arange(n_py) * model.sample_time
    t_pc = best(lambda: control.input_output_response(sys, tgrid, X0=z0), 1) * N / n_py

    loop = from_loop_model(model)
    t_py = best(lambda: simulate_reference(loop, model.x0, n_py, p=model.p0), 1) * N / n_py

    print(f"{'ftcontrol Engine.run (compiled mapaccum)':52s} {t_engine * 1e3:9.2f} ms")
    print(f"{'ftcontrol simulate() (cached engine, full result)':52s} {t_simulate * 1e3:9.2f} ms")
    print(f"{'bare CasADi JIT mapaccum of the same step':52s} {t_bare * 1e3:9.2f} ms   (JIT compile {t_bare_compile:.2f} s)")
    print(f"{'python-control input_output_response (discrete nlsys)':52s} {t_pc * 1e3:9.1f} ms   (scaled from {n_py} ticks)")
    print(f"{'plain Python loop (reference_stepper)':52s} {t_py * 1e3:9.1f} ms   (scaled from {n_py} ticks)")
    print("ratios:")
    print(f"  python-control / ftcontrol engine      {t_pc / t_engine:8.1f} x   (goal >= 25)")
    print(f"  python-control / ftcontrol simulate()  {t_pc / t_simulate:8.1f} x")
    print(f"  Python loop / ftcontrol engine         {t_py / t_engine:8.1f} x")
    print(f"  ftcontrol engine / bare CasADi JIT     {t_engine / t_bare:8.2f} x   (goal <= 1.3)")
    print(f"  ftcontrol simulate() / bare CasADi JIT {t_simulate / t_bare:8.2f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
