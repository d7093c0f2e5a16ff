"""Benchmark: peak memory and cost of long runs (manipulator, proposed controller, 1 kHz).

For each length (10 s = 1e4 samples, 1e5, 1e6, 1e7) a fresh process builds the
engine (the compiled segment kernel comes from the cache after the first), then
runs `ftcontrol.simulate` once and reports:

- its peak resident memory (``VmHWM`` of ``/proc/self/status``, which ``exec``
  resets, so it is that process's own) before and after the run;
- the peak *above a 10 s run* (the 10 s process's peak is the baseline), against
  the bytes of the arrays the run records (``samples x rows x 8``);
- the CPU time of `Engine.run` (best of --repeat), and of `SimulationResult.metrics`.

``--record`` chooses what the 1e7 run keeps (default every 10th sample; ``all``
keeps 1.7 GB). The exponent of ``cost = a N^b`` is fitted over the lengths by
least squares in log-log. Run: ``.venv/bin/python benchmarks/memory.py``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def vm_hwm_mib() -> float:
    """This process's peak resident set (``VmHWM``), in MiB."""
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmHWM")) / 1024


def child(duration: float, record: str, repeat: int) -> dict:
    """Measure one length in this (fresh) process; return the figures as a dict."""
    import ftcontrol
    from ftcontrol.simulation import engine_for
    from ftcontrol.simulation.api import apply_overrides
    from ftcontrol.simulation.segments import record_every

    rec = record if record in ("all", "metrics") else int(record)
    problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), {"duration": duration})
    eng = engine_for(problem)
    eng.kernel()  # compiled (or loaded from the cache) before the baseline
    before = vm_hwm_mib()
    t0 = time.perf_counter()
    res = ftcontrol.simulate(problem, verify=False, record=rec)
    wall = time.perf_counter() - t0
    after_run = vm_hwm_mib()
    c0 = time.process_time()
    res.metrics()
    metrics_cpu = time.process_time() - c0
    after_metrics = vm_hwm_mib()
    del res
    cpu = []
    for _ in range(repeat):
        from ftcontrol.simulation.layout import record_slices
        from ftcontrol.simulation.summaries import StreamSummary

        summ = None if rec == "all" else StreamSummary(record_slices(eng.model), 0.01, 0)
        c0 = time.process_time()
        eng.run(record=rec, summary=summ)
        cpu.append(time.process_time() - c0)
    rows = eng.kernel().rows
    every = record_every(rec)
    kept = 0 if every == 0 else -(-eng.samples // every)
    return {"samples": eng.samples, "record": record, "recorded_mib": kept * rows * 8 / 2**20, "hwm_before": before,
            "hwm_run": after_run, "hwm_metrics": after_metrics, "run_cpu": min(cpu), "simulate_wall": wall,
            "metrics_cpu": metrics_cpu}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[10.0, 100.0, 1000.0, 10000.0], help="seconds (1 kHz)")
    parser.add_argument("--record", default="10", help="what the 1e7-sample run keeps: all, metrics or k (default 10)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--child-record", default="all", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        print(json.dumps(child(args.child, args.child_record, args.repeat)))
        return 0
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; each length in a fresh process")
    rows = []
    for duration in args.durations:
        record = args.record if duration * 1000 >= 1e7 else "all"
        out = subprocess.run([sys.executable, __file__, "--child", str(duration), "--child-record", record,
                              "--repeat", str(args.repeat)], check=True, capture_output=True, text=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    base_run, base_metrics = rows[0]["hwm_run"], rows[0]["hwm_metrics"]
    print(f"\n{'samples':>9} {'record':>7} {'recorded':>10} {'peak run':>9} {'above 10 s':>11} {'ratio':>6} "
          f"{'+metrics':>9} {'ratio':>6} {'Engine.run CPU':>15} {'metrics CPU':>12}")
    for r in rows:
        above = r["hwm_run"] - base_run
        above_m = r["hwm_metrics"] - base_metrics
        rec = r["recorded_mib"]
        ratio = f"{above / rec:6.2f}" if rec > 1 and r is not rows[0] else "     -"
        ratio_m = f"{above_m / rec:6.2f}" if rec > 1 and r is not rows[0] else "     -"
        print(f"{r['samples']:>9.0e} {r['record']:>7} {rec:>7.1f} MiB {r['hwm_run']:>5.0f} MiB {above:>7.0f} MiB {ratio} "
              f"{r['hwm_metrics']:>5.0f} MiB {ratio_m} {r['run_cpu'] * 1e3:>12.1f} ms {r['metrics_cpu'] * 1e3:>9.1f} ms")
    n = np.array([r["samples"] for r in rows], dtype=float)
    c = np.array([r["run_cpu"] for r in rows])
    b, a = np.polyfit(np.log(n), np.log(c), 1)
    print(f"\ncost of a run ~ N^{b:.3f} over N = {n[0]:.0e} .. {n[-1]:.0e} (least squares in log-log, Engine.run CPU time); "
          f"{c[-1] / n[-1] * 1e6:.2f} us per tick at the longest, {c[0] / n[0] * 1e6:.2f} at 10 s")
    print("peak above a 10 s run / recorded bytes: goal <= 3 for 1e6 samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
