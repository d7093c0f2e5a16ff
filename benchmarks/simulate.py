"""Benchmark: one 10 s manipulator run (1 kHz, RK4 x 4) five ways, and the ratios, from one run.

1. ftcontrol: `Engine.run` (the compiled segment kernel with the default
   ``vector_math="libmvec"``, and with ``"exact"``), and a whole `simulate()` call
   on a cached engine (validation, labelled result; no verification verdict);
2. the anchor: a bare CasADi JIT ``mapaccum`` of the *same* sample-step Function
   over the whole run, compiled with CasADi's own JIT (``jit=True``, gcc -O2) and
   called directly (scalar libm);
3. python-control: ``input_output_response`` of a discrete-time `control.nlsys`
   whose update function is the same sample step (evaluated per tick by CasADi);
4. a plain Python loop: `ftcontrol.simulation.reference_stepper`;
5. a peer toolbox, opensmc (``pip install 'ftcontrol[bench]'``): its `Simulator`
   (RK4, one step per sample, NumPy per tick) on its `TwoLinkArm` with a fixed-time
   sliding-mode law per joint (`FixedTimeSMC` on the computed-torque channel), the
   same 10 s at 1 kHz. Skipped when opensmc is not installed.

Each measurement is the best of ``--repeat`` after one warm-up, CPU time
(``time.process_time``) and wall time; the measurements are interleaved round by
round so that load on the shared machine hits them alike. The ratios use CPU time.
Run: ``.venv/bin/python benchmarks/simulate.py``.
"""
from __future__ import annotations

import argparse
import os
import time

import casadi as ca
import numpy as np


def interleaved(fns: dict, repeat: int) -> dict:
    """Best (CPU, wall) seconds of each callable, measured round-robin after a warm-up."""
    for fn in fns.values():
        fn()
    best = {k: (np.inf, np.inf) for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            c, w = time.process_time(), time.perf_counter()
            fn()
            c, w = time.process_time() - c, time.perf_counter() - w
            best[k] = (min(best[k][0], c), min(best[k][1], w))
    return best


def opensmc_run(samples: int, dt: float):
    """A callable running opensmc's two-link arm for ``samples`` ticks, or None without opensmc."""
    try:
        from opensmc.controllers import FixedTimeSMC
        from opensmc.core import Controller
        from opensmc.plants import TwoLinkArm
        from opensmc.simulator import Simulator
    except ImportError:
        return None

    class JointFixedTime(Controller):
        """Computed torque M(q) (qdd_r + v) + C(q, qdot) qdot + G(q), v from a FixedTimeSMC per joint."""

        def __init__(self):
            super().__init__()
            self.joint = [FixedTimeSMC(c=10.0, alpha=5.0, beta=5.0), FixedTimeSMC(c=10.0, alpha=5.0, beta=5.0)]

        def compute(self, t, x, xref, plant=None, **kw):
            v = np.array([self.joint[i].compute(t, x[2 * i : 2 * i + 2], xref[2 * i : 2 * i + 2])[0] for i in range(2)])
            q1, q1d, q2, q2d = x
            acc = np.array([-np.sin(t), -np.cos(t)]) + v  # the law's acceleration command on top of the reference's
            tau = plant.mass_matrix(q1, q2) @ acc + plant.coriolis_vector(q1, q2, q1d, q2d) + plant.gravity_vector(q1, q2)
            return tau, {"s": 0.0}

    arm = TwoLinkArm()
    sim = Simulator(dt=dt, T=samples * dt, method="rk4")
    ref = lambda t: np.array([np.sin(t), np.cos(t), np.cos(t), -np.sin(t)])  # noqa: E731
    run = lambda: sim.run(JointFixedTime(), arm, ref_fn=ref, x0=np.array([0.2, 0.0, 0.8, 0.0]))  # noqa: E731
    out = run()
    e = out["x"][:, [0, 2]] - np.c_[np.sin(out["t"]), np.cos(out["t"])]
    assert np.abs(e[out["t"] > 3.0]).max() < 1e-3, "the opensmc loop must track (a comparison with a broken loop says nothing)"
    return run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--python-samples", type=int, default=1000,
                        help="ticks run by the per-step Python baselines (their time is scaled to 10 s)")
    args = parser.parse_args(argv)

    import control

    from ftcontrol.simulation import engine_for, simulate
    from ftcontrol.simulation.reference_stepper import from_loop_model, simulate_reference
    from ftcontrol.simulation.runner import build_run, initial_state
    from symbolic.codegen.compiler import jit_options
    from symbolic.problem.file import load_problem

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    problem = load_problem("manipulator")
    t0 = time.perf_counter()
    eng = engine_for(problem, "proposed")
    eng.kernel("libmvec"), eng.kernel("exact")
    t_build = time.perf_counter() - t0
    model, N = eng.model, eng.samples
    print(f"manipulator: {N} samples of {model.sample_time} s, RK4 x {model.substeps}; derive + build + gcc (or cache): {t_build:.2f} s")

    z0 = initial_state(model)
    t0 = time.perf_counter()
    run = build_run(eng.step, N, z0.size)
    bare = ca.Function("bare", [run.mx_in(0)], run.call([run.mx_in(0)]), jit_options("-O2"))
    bare(z0)
    t_bare_compile = time.perf_counter() - t0
    exact = eng.run(vector_math="exact")
    y_bare = np.asarray(bare(z0))
    assert np.array_equal(np.vstack(list(exact.values())), y_bare), "the exact kernel must equal the bare anchor bit for bit"

    step = eng.step
    n_py = min(args.python_samples, N)

    def updfcn(t, z, u, params):
        return np.asarray(step(z, round(t / model.sample_time))[0]).reshape(-1)

    sys_pc = control.nlsys(updfcn, lambda t, z, u, params: z[: model.nx], states=z0.size, inputs=0, outputs=model.nx,
                           dt=model.sample_time, name="manipulator_loop")
    tgrid = np.arange(n_py) * model.sample_time
    loop = from_loop_model(model)
    peer = opensmc_run(N, model.sample_time)

    fast = {
        "engine": lambda: eng.run(),
        "engine_exact": lambda: eng.run(vector_math="exact"),
        "simulate": lambda: simulate(problem, "proposed", verify=False),
        "bare": lambda: bare(z0),
    }
    t = interleaved(fast, args.repeat)
    slow = {
        "python-control": lambda: control.input_output_response(sys_pc, tgrid, X0=z0),
        "python loop": lambda: simulate_reference(loop, model.x0, n_py, p=model.p0),
    }
    t.update({k: (v[0] * N / n_py, v[1] * N / n_py) for k, v in interleaved(slow, 1).items()})
    if peer is not None:
        t.update(interleaved({"opensmc": peer}, 1))

    label = {
        "engine": "ftcontrol Engine.run (segment kernel, libmvec default)",
        "engine_exact": "ftcontrol Engine.run, vector_math='exact'",
        "simulate": "ftcontrol simulate() (cached engine, full result)",
        "bare": "anchor: bare CasADi JIT mapaccum of the same step",
        "python-control": f"python-control input_output_response (scaled from {n_py} ticks)",
        "python loop": f"plain Python loop, reference_stepper (scaled from {n_py} ticks)",
        "opensmc": "opensmc Simulator, TwoLinkArm + FixedTimeSMC per joint",
    }
    print(f"\n{'per 10 s run':60s} {'CPU':>10s} {'wall':>10s}")
    for k, (c, w) in t.items():
        print(f"{label[k]:60s} {c * 1e3:7.2f} ms {w * 1e3:7.2f} ms")
    if peer is None:
        print("(opensmc not installed: pip install 'ftcontrol[bench]' for the peer comparison)")
    print(f"(bare JIT compile {t_bare_compile:.2f} s)\nratios (CPU time, same run):")
    e = t["engine"][0]
    print(f"  Engine.run / bare CasADi JIT anchor        {e / t['bare'][0]:7.2f} x   (goal <= 1.3)")
    print(f"  simulate() / bare CasADi JIT anchor        {t['simulate'][0] / t['bare'][0]:7.2f} x")
    print(f"  Engine.run exact / anchor                  {t['engine_exact'][0] / t['bare'][0]:7.2f} x")
    print(f"  python-control / Engine.run                {t['python-control'][0] / e:7.1f} x")
    print(f"  Python loop / Engine.run                   {t['python loop'][0] / e:7.1f} x")
    if peer is not None:
        print(f"  opensmc / Engine.run                       {t['opensmc'][0] / e:7.1f} x   (its arm, its law, RK4 x 1)")
        print(f"  opensmc / simulate()                       {t['opensmc'][0] / t['simulate'][0]:7.1f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
