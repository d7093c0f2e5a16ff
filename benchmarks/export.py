"""Benchmark: ns per ``NAME_step`` of the exported manipulator controller vs the CasADi VM, same run.

1. ``ftcontrol export manipulator`` (double and float) into a temporary directory;
2. the states of a 10 s ``simulate`` run (1 kHz) are the measurements fed to every
   variant, so each one takes the same trigger decisions;
3. C: a small program (``gcc -O2``) calls ``NAME_init`` and then ``NAME_step`` once per
   recorded tick, ``--repeat`` times; best time per call;
4. CasADi VM: the same exported tick Function (``NAME_tick``, before code
   generation) run by CasADi's virtual machine over the same ticks through
   ``mapaccum`` (no Python per call), and, for scale, one Python-level call.

The command sequences of C and VM are compared (same events, commands to 1e-12).
Run: ``.venv/bin/python benchmarks/export.py``.
"""
from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{P}.h"

int main(int argc, char **argv) {{
    long n = atol(argv[2]), j;
    int reps = atoi(argv[3]), r, events = 0;
    double *data = malloc(sizeof(double) * (size_t)n * {P}_NX), best = 1e300;
    {P}_real *xs = malloc(sizeof({P}_real) * (size_t)n * {P}_NX), *us = malloc(sizeof({P}_real) * (size_t)n * {P}_NU);
    FILE *f = fopen(argv[1], "rb");
    static {P}_state s;
    if (!f || fread(data, sizeof(double), (size_t)n * {P}_NX, f) != (size_t)n * {P}_NX) return 2;
    fclose(f);
    for (j = 0; j < n * {P}_NX; ++j) xs[j] = ({P}_real)data[j];
    for (r = 0; r < reps; ++r) {{
        struct timespec a, b;
        double ns;
        events = 0;
        clock_gettime(CLOCK_MONOTONIC, &a);
        {P}_init(&s, xs);
        for (j = 0; j < n; ++j)
            events += {P}_step(&s, ({P}_real)(j * {P}_SAMPLE_TIME), xs + j * {P}_NX, NULL, us + j * {P}_NU) == 1;
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n;
        if (ns < best) best = ns;
    }}
    printf("%.3f %d\n", best, events);
    f = fopen(argv[4], "wb");
    fwrite(us, sizeof({P}_real), (size_t)n * {P}_NU, f);
    fclose(f);
    return 0;
}}
"""


def time_c(directory: Path, prefix: str, states: np.ndarray, repeat: int, build: Path) -> tuple:
    """Best ns per NAME_step, the number of events and the commands (N x nu)."""
    src = build / f"bench_{prefix}.c"
    src.write_text(C_MAIN.format(P=prefix))
    exe = build / f"bench_{prefix}"
    subprocess.run(["gcc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L", "-I", str(directory), str(src),
                    str(directory / f"{prefix}.c"), str(directory / f"{prefix}_tick.c"), "-o", str(exe), "-lm"], check=True)
    data = build / "states.bin"
    np.ascontiguousarray(states.T, dtype=np.float64).tofile(data)
    out = build / f"u_{prefix}.bin"
    fields = subprocess.run([str(exe), str(data), str(states.shape[1]), str(repeat), str(out)], capture_output=True,
                            text=True, check=True).stdout.split()
    dtype = np.float32 if prefix.endswith("f") else np.float64
    return float(fields[0]), int(fields[1]), np.fromfile(out, dtype=dtype).reshape(-1, 2)


def time_vm(tick: ca.Function, z0: np.ndarray, states: np.ndarray, dt: float, repeat: int) -> tuple:
    """Best ns per tick on the CasADi VM (``mapaccum``, no Python per call), events, commands; one Python call."""
    n = states.shape[1]
    z, t, x = ca.MX.sym("z", tick.size1_in(3)), ca.MX.sym("t"), ca.MX.sym("x", tick.size1_in(1))
    zn, u, sent, _ = tick(t, x, ca.MX(0, 1), z)
    f = ca.Function("f", [z, t, x], [zn, ca.vertcat(u, sent)])
    acc = f.mapaccum("acc", n)
    tt = (np.arange(n) * dt).reshape(1, -1)
    best = 1e300
    for _ in range(repeat):
        t0 = time.perf_counter()
        _, y = acc(z0, tt, states)
        best = min(best, time.perf_counter() - t0)
    y = np.asarray(y)
    t0 = time.perf_counter()
    for k in range(200):
        tick(0.0, states[:, k], ca.DM(0, 1), z0)
    per_call = (time.perf_counter() - t0) / 200
    return best / n * 1e9, int(np.sum(y[-1] > 0.5)), y[:-1].T, per_call * 1e9


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)

    from ftcontrol.export import export_c
    from ftcontrol.export.tick import build_exported_tick
    from ftcontrol.simulation import build_loop, simulate
    from symbolic.problem.file import load_problem

    problem = load_problem("manipulator")
    result = simulate(problem, verify=False, vector_math="exact")  # the exported C calls scalar libm
    states = result.states
    dt = problem.simulation.sample_time
    exported = build_exported_tick(problem, build_loop(problem, "proposed"), "compiled", "arm")
    z0 = np.asarray(exported.start(states[:, 0])).reshape(-1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = []
        for precision, prefix in (("double", "arm"), ("float", "armf")):
            export_c(problem, tmp / prefix, prefix, precision)
            rows.append((precision, *time_c(tmp / prefix, prefix, states, args.repeat, tmp)))
        vm_ns, vm_events, vm_u, py_ns = time_vm(exported.tick, z0, states, dt, args.repeat)
    print(f"manipulator, {states.shape[1]} ticks, tick Function: {exported.tick.n_instructions()} instructions")
    print("| variant | ns per tick | events | max |u - u_VM| |")
    print("|---|---|---|---|")
    for precision, ns, events, u in rows:
        print(f"| C NAME_step ({precision}) | {ns:.0f} | {events} | {np.max(np.abs(u - vm_u)):.3g} |")
    print(f"| CasADi VM (mapaccum) | {vm_ns:.0f} | {vm_events} | 0 |")
    print(f"| CasADi VM, one Python call | {py_ns:.0f} | | |")
    print(f"ratio VM / C (double): {vm_ns / rows[0][1]:.1f}x; simulate recorded {int(result.events.any(axis=0).sum())} events")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
