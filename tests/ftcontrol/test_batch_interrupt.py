"""Ctrl-C inside a Monte Carlo chunk: answered within the kernel's stop check, and --resume completes the batch.

A chunk is one call of the compiled lock-step kernel, so SIGINT used to wait until the
whole chunk had run (up to a minute). The SIMD kernel now reads its stop flag every
`ftcontrol.simulation.interrupt.STOP_CHECK_TICKS` ticks while armed, and the batch
leaves the chunk missing; the manifest and the done chunks are as after a Ctrl-C between
chunks, so ``--resume`` reruns only what is missing and the table equals an
uninterrupted batch byte for byte.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import ftcontrol
from ftcontrol.batch.lock import LOCK_NAME
from ftcontrol.cli import EXIT_INTERRUPTED, main
from ftcontrol.simulation.api import apply_overrides
from ftcontrol.simulation.simd import cpu_flags
from symbolic.codegen.compiler import find_compiler
from symbolic.problem.file import write_problem

pytestmark = pytest.mark.skipif(find_compiler() is None or "avx2" not in cpu_flags(), reason="needs gcc and an AVX2 CPU")

#: Two chunks of 4 runs of 6000 s (6e6 ticks each): several seconds of CPU per chunk on one thread.
RUNS, CHUNK, DURATION = 8, 4, 6000.0
#: Wall-clock bound from SIGINT to the exit. The kernel stops within 256 ticks (well
#: under 1 ms) and the batch then writes its manifest and exits (measured 0.3-2.8 s on 2
#: loaded cores); without the stop check the chunk would first run for the CPU time still
#: ahead of it, which the test checks is larger than this bound (so it fails without it).
EXIT_BOUND = 5.0


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _done(out) -> int:
    try:
        return json.loads((out / "manifest.json").read_text())["counts"]["done"]
    except (OSError, ValueError, KeyError):
        return 0


def _argv(problem_file, out, *extra):
    return ["montecarlo", str(problem_file), "--runs", str(RUNS), "--radius", "0.5", "--chunk-size", str(CHUNK),
            "--workers", "1", "--out", str(out), "--no-progress", *extra]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc for the child's CPU time")
def test_sigint_inside_a_chunk_exits_130_promptly_and_resume_equals_an_uninterrupted_run(tmp_path):
    problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), {"duration": DURATION})
    problem_file = tmp_path / "long.toml"
    write_problem(problem_file, problem)
    problem = ftcontrol.load_problem(str(problem_file))  # as the CLI reads it
    reference = tmp_path / "reference"
    ftcontrol.monte_carlo(problem, runs=1, radius=0.5, workers=1)  # derived and compiled (for the child too: disk cache)
    t0 = time.process_time()
    ftcontrol.monte_carlo(problem, runs=RUNS, radius=0.5, seed=0, workers=1, chunk_size=CHUNK, out=reference)  # uninterrupted
    chunk_cpu = (time.process_time() - t0) / (RUNS // CHUNK)

    out = tmp_path / "interrupted"
    driver = textwrap.dedent(f"""
        import sys
        from ftcontrol.cli import main
        sys.exit(main({_argv(problem_file, out)!r}))
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", driver], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline and _done(out) < 1:
            time.sleep(0.02)
        # Inside the second chunk's kernel call: the child has spent 1.5 s of CPU since the
        # first chunk was recorded (writing it and starting the next takes a small part of that).
        start = _cpu_seconds(proc.pid)
        while proc.poll() is None and _cpu_seconds(proc.pid) - start < 1.5 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the chunk ended before it could be interrupted"
        ahead = chunk_cpu - (_cpu_seconds(proc.pid) - start)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        waited = time.monotonic() - sent
    finally:
        proc.kill()
    print(f"SIGINT answered after {waited:.2f} s with {ahead:.1f} s of chunk CPU still ahead")  # shown with -s
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert err.strip().splitlines()[-1] == "ftcontrol montecarlo: interrupted" and "Traceback" not in err
    assert ahead > EXIT_BOUND + 1.0, f"the chunk is too short to tell ({ahead:.1f} s of CPU left)"
    assert waited < EXIT_BOUND, f"SIGINT answered after {waited:.2f} s; {ahead:.1f} s of CPU were still ahead"
    # consistent: the first chunk done (its file and hash in the manifest), the second missing, no table, no lock
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"]["done"] == 1 and manifest["chunks"]["1"]["state"] == "missing"
    assert not (out / "results.npz").exists() and not (out / LOCK_NAME).exists()
    first = (out / "chunks" / "chunk-000000.npz").read_bytes()

    assert main([*_argv(problem_file, out), "--resume"]) == 0
    assert (out / "chunks" / "chunk-000000.npz").read_bytes() == first  # kept, not recomputed
    for name in ("results.npz", "results.csv"):
        assert (out / name).read_bytes() == (reference / name).read_bytes(), name
    with np.load(out / "results.npz") as z:
        assert (z["status"] == "ok").all() and len(z["run"]) == RUNS
