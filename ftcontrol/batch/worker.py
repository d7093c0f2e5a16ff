"""What a worker does with one chunk: simulate its runs and return the table columns.

`run_chunk` is a pure function of its chunk (see `ftcontrol.batch.plan`). The
module-level ``_run_chunk_task`` (process pools, picklable by name) and
``_run_chunk_wire`` (Dask: JSON in, NPZ bytes out, nothing of ours pickled) wrap it
for the executors of `ftcontrol.batch.executors`.
"""
from __future__ import annotations

import hashlib
from typing import Optional

import numpy as np

from .plan import BatchConfig, Chunk, config_from_json, initial_states, point_problem
from .store import npz_bytes

#: Runs advanced in lock-step by one compiled group (measured: benchmarks/montecarlo.py).
DEFAULT_LANES = 4
#: How a batch evaluates its runs (`BatchConfig.vector_math`): "libmvec" (default) is
#: the SIMD path of `ftcontrol.simulation.simd` with glibc's vector sin/cos/pow, the
#: arithmetic `ftcontrol.simulate` uses by default too, so every row equals simulate()
#: bit for bit; "exact" is CasADi's scalar C with scalar libm (= simulate(vector_math="exact")).
VECTOR_MATH = ("exact", "libmvec")
#: The window-metric columns of every chunk file, as `ftcontrol.simulation.metrics.compute_metrics`
#: defines them (``(runs, m)``; ``control_tv`` ``(runs, nu)``).
WINDOW_COLUMNS = ("ise", "iae", "itae", "overshoot", "control_tv")
#: The ``status`` column of a fault code.
STATUS_OF_FAULT = {0: "ok", 4: "diverged"}  # every other fault code is "non-finite"

# A remote worker rebuilds the problem from its JSON once per batch, not once per chunk.
_PROBLEMS: dict = {}


def _problem(text: str):
    from symbolic.problem.wire import problem_from_wire

    key = hashlib.sha256(text.encode()).hexdigest()
    if key not in _PROBLEMS:
        _PROBLEMS.clear()
        _PROBLEMS[key] = problem_from_wire(text, "<batch problem>")
    return _PROBLEMS[key]


def simd_lanes() -> int:
    """SIMD lanes of the ``"libmvec"`` path on this CPU: 8 with AVX-512, else 4 (AVX2).

    Measured on the manipulator (benchmarks/montecarlo.py): x8 2.3-2.5 ms CPU/run
    against 3.3-3.6 for x4. Every lane is computed on its own (vector instructions
    act elementwise), so the rows do not depend on the lane count's grouping of
    runs, but AVX2 and AVX-512 libmvec may round differently: a ``"libmvec"`` batch
    is deterministic per machine type, not across them.
    """
    from ..simulation.simd import resolve_vector_math

    return resolve_vector_math("libmvec")[1]


def run_chunk(config: BatchConfig, chunk: Chunk, threads: int = 1, lanes: Optional[int] = None, problem=None) -> dict:
    """Simulate one chunk and return its table columns (NumPy arrays, one row per run).

    Parameters
    ----------
    config : BatchConfig
    chunk : Chunk
    threads : int
        CasADi map threads for this chunk's lock-step groups.
    lanes : int, optional
        Runs per lock-step group; default `DEFAULT_LANES` ("exact") or
        `simd_lanes` ("libmvec").
    problem : Problem, optional
        The base problem; default rebuilt from ``config.problem_wire``.

    Returns
    -------
    dict
        ``chunk, point, run, x0, status, fault_time, settling_time, rms_after, ise,
        iae, itae, overshoot, control_tv, events, update_reduction`` (see
        `ftcontrol.batch.results`).
    """
    from ..simulation import metrics as _metrics
    from ..simulation import summaries as _summaries
    from ..simulation import engine_for

    problem = point_problem(problem if problem is not None else _problem(config.problem_wire), chunk.overrides)
    s = problem.simulation
    eng = engine_for(problem, config.controller)
    x0s = initial_states(eng.model.x0, config.radius, config.seed, chunk.start, chunk.stop)
    from ..simulation.simd import resolve_vector_math

    math, width = resolve_vector_math(config.vector_math)  # the same resolution as simulate()
    if math == "libmvec":
        vm, lanes = "libmvec", lanes or width
    else:
        # "exact" is CasADi's scalar C, not the SIMD "exact" rewrite: both are
        # bit-identical to simulate(), and the scalar one is as fast (libm-bound).
        vm, lanes = None, lanes or DEFAULT_LANES
    summ = eng.summaries(x0s, band=float(s.settle_band), metrics_from=float(s.metrics_from), lanes=lanes, threads=threads,
                         vector_math=vm)
    dt, N = eng.model.sample_time, eng.samples
    code = summ["fault_code"]
    status = np.array([STATUS_OF_FAULT.get(int(c), "non-finite") for c in code], dtype="<U10")
    ok = code == 0
    settle = np.where(ok & (summ["settle_index"] >= 0), summ["settle_index"] * dt, np.nan)
    fault_time = np.where(ok, np.nan, (summ["fault_index"] + 1) * dt)
    # The definitions live in ftcontrol.simulation.metrics (one place for simulate() and batches).
    rms = np.where(ok[:, None], _summaries.rms_from_sums(summ["sum_sq_after"], summ["ticks_after"]), np.nan)
    window = _summaries.from_window_sums(summ, N - summ["ticks_after"], N, dt)
    window["overshoot"] = summ["overshoot"]
    live = np.where(ok, N, np.maximum(summ["fault_index"], 0))
    reduction = np.where(live > 0, _metrics.update_reduction(summ["events"], live), np.nan)
    B = chunk.runs
    return {
        "chunk": np.full(B, chunk.index, dtype=np.int64),
        "point": np.full(B, chunk.point, dtype=np.int64),
        "run": np.arange(chunk.start, chunk.stop, dtype=np.int64),
        "x0": x0s,
        "status": status,
        "fault_time": fault_time,
        "settling_time": settle,
        "rms_after": rms,
        # ise, iae, itae, overshoot (B, m) and control_tv (B, nu), NaN for a faulty run as rms_after
        **{name: np.where(ok[:, None], window[name], np.nan) for name in WINDOW_COLUMNS},
        "events": summ["events"],
        "update_reduction": reduction,
    }


def _run_chunk_task(config: BatchConfig, chunk: Chunk, threads: int = 1, problem=None) -> dict:
    """`run_chunk` for a process-pool worker (module-level, so it is picklable by name)."""
    return run_chunk(config, chunk, threads, problem=problem)


def _run_chunk_wire(task: str, threads: int = 1) -> bytes:
    """A Dask task: JSON in (configuration, chunk, problem), NPZ bytes out; nothing pickled of ours."""
    config, chunk = config_from_json(task)
    return npz_bytes(run_chunk(config, chunk, threads))


def _columns_of(data: bytes) -> dict:
    import io

    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


__all__ = ["run_chunk", "simd_lanes", "DEFAULT_LANES", "VECTOR_MATH", "STATUS_OF_FAULT", "WINDOW_COLUMNS"]
