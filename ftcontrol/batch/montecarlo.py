"""`monte_carlo(problem, runs=N, radius=R, seed=S) -> MonteCarloResult`: many initial states.

Fixed-time stability is a claim about *all* initial states; this samples them.
Run ``i`` starts at ``x0 + r d`` with ``(r, d)`` uniform in the ball of radius
``radius`` around the problem's ``x0``, drawn from
``SeedSequence(seed, spawn_key=(i,))``. Runs are simulated in chunks by the
compiled lock-step engine (`ftcontrol.simulation.runner.Engine.summaries`), each chunk
written to its own file as it completes (`ftcontrol.batch.store`), so memory stays
bounded by the per-run summaries whatever the run count.
"""
from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from symbolic.errors import InputError

from .executors import execute
from .frontend import option
from .plan import BatchConfig
from .results import BatchResult, MonteCarloResult
from .store import OutputDirectory, npz_bytes
from .worker import VECTOR_MATH

_ARG = "monte_carlo() argument"


def _whole(value, field: str, low: int, source: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise InputError(field, f"must be a whole number >= {low}, got {value!r}", source)
    return int(value)


def check_vector_math(value, source: str = _ARG) -> str:
    """``None`` or ``"libmvec"`` -> ``"libmvec"`` (the default); ``"exact"`` as is; anything else an `InputError`.

    Parameters
    ----------
    value : {None, "exact", "libmvec"}
        The ``vector_math`` argument.
    source : str
        Where it came from, for messages.
    """
    if value is None:
        return "libmvec"
    if value not in VECTOR_MATH:
        raise InputError("vector_math", f"must be one of {', '.join(map(repr, VECTOR_MATH))} (or None for 'libmvec'), got {value!r}",
                         source)
    return str(value)


def make_config(problem, controller: str, runs: int, radius: float, seed: int, chunk_size: int, kind: str = "montecarlo",
                grid: tuple = (), source: str = _ARG, vector_math: Optional[str] = None) -> BatchConfig:
    """Validate the batch arguments and build its `BatchConfig`.

    Parameters
    ----------
    problem : Problem
    controller : str
    runs : int
        Runs (per grid point), >= 1.
    radius : float
        Finite, >= 0.
    seed : int
        >= 0.
    chunk_size : int
        Runs per chunk (task), >= 1.
    kind : {"montecarlo", "sweep"}
    grid : tuple
        ``((key, (values...)), ...)``.
    source : str
        Where the arguments came from, for messages.
    vector_math : {None, "exact", "libmvec"}
        See `monte_carlo`.
    """
    from symbolic.problem.wire import problem_to_wire

    from ..controllers import check_controller_name
    from ..simulation import problem_hash, validate_simulation

    check_controller_name(controller)
    validate_simulation(problem)
    runs = _whole(runs, "runs", 1, source)
    seed = _whole(seed, "seed", 0, source)
    chunk_size = _whole(chunk_size, "chunk_size", 1, source)
    vector_math = check_vector_math(vector_math, source)
    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.floating)) or not np.isfinite(radius) or radius < 0:
        raise InputError("radius", f"must be a finite number >= 0 (state units), got {radius!r}", source)
    from ..budgets import check_batch

    check_batch(problem, runs, math.prod(len(v) for _, v in grid) if grid else 1, chunk_size, source)
    return BatchConfig(kind=kind, problem_wire=problem_to_wire(problem), problem_hash=problem_hash(problem), controller=controller,
                       runs=runs, radius=float(radius), seed=seed, chunk_size=chunk_size, grid=tuple(grid),
                       vector_math=vector_math)


def check_executor(workers, scheduler, source: str = _ARG) -> None:
    """Refuse a bad ``workers`` count, or ``workers`` with a Dask scheduler (the cluster decides).

    Parameters
    ----------
    workers : int or None
    scheduler : None, "processes", str or distributed.Client
    source : str
        Where the arguments came from, for messages.
    """
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError("workers", f"must be a whole number >= 1 (or left out for one per core), got {workers!r}", source)
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler == "processes"):
        raise InputError("workers", "a Dask scheduler runs the chunks on its own workers, so workers has no effect there; "
                                    f"leave it out, or use {option('scheduler', 'processes')} for a local pool", source)


def run_config(config: BatchConfig, problem, out=None, resume: bool = False, workers: Optional[int] = None, scheduler=None,
               progress: bool = False, result_type: type = BatchResult, overwrite: bool = False) -> BatchResult:
    """Execute a batch into ``out`` (a temporary directory if None) and load its table.

    Parameters
    ----------
    config : BatchConfig
    problem : Problem
        The base problem (labels for the table).
    out : str or path-like, optional
        Output directory (see `ftcontrol.batch.store.OutputDirectory`).
    resume : bool
    workers : int, optional
    scheduler : None, "processes", str or distributed.Client
    progress : bool
    result_type : type
        `BatchResult` subclass to return.
    overwrite : bool
        Replace a batch already in ``out``.

    When every chunk is done, ``results.npz`` (no pickle), ``results.csv`` and
    ``summary.md`` are written atomically from the chunks in chunk order, so they
    are byte-identical whatever the worker count or completion order; all three or
    none (a full disk leaves the chunks, and ``resume`` writes the tables).
    A batch refused or failed before its first chunk leaves ``out`` as it was.
    """
    check_executor(workers, scheduler)
    if scheduler is not None and scheduler != "processes":
        from .executors import connect

        connect(scheduler).close() if isinstance(scheduler, str) else None  # fail fast, before any file is written
    temp = out is None
    path = Path(tempfile.mkdtemp(prefix="ftcontrol-batch-")) if temp else Path(out)
    try:
        store = OutputDirectory(path, config, resume=resume, overwrite=overwrite)
        try:
            if not temp and "plant" in problem.raw and not (path / "problem.toml").exists():
                from symbolic.problem.file import dump_problem

                from .store import write_bytes

                write_bytes(path / "problem.toml", dump_problem(problem).encode())  # replayable with ftcontrol simulate
            failed = execute(store, workers=workers, scheduler=scheduler, progress=progress, problem=problem)
            result = _result(store, config, problem, failed, None if temp else path, result_type)
            if not failed and not temp and len(result):
                store.write_tables({"results.npz": npz_bytes(result.columns), "results.csv": result.to_csv().encode(),
                                    "summary.md": result.summary_markdown().encode()})
        except BaseException:
            store.discard()
            raise
        store.close()
        return result
    finally:
        if temp:
            shutil.rmtree(path, ignore_errors=True)


def _result(store, config: BatchConfig, problem, failed: list, path, result_type: type) -> BatchResult:
    cols = store.read_columns()
    values = {c.point: dict(c.overrides) for c in store.plan}
    ordered = {}
    for name, col in cols.items():
        if name == "chunk":  # bookkeeping (in the chunk files), not a result: the table must not depend on chunk_size
            continue
        ordered[name] = col
        if name == "point":
            for key, _ in config.grid:
                ordered[key] = np.array([float(values[int(p)][key]) for p in col])
    plant = problem.plant
    meta = {"kind": config.kind, "problem": problem.name, "controller": config.controller, "runs": config.runs,
            "radius": config.radius, "seed": config.seed, "chunk_size": config.chunk_size, "vector_math": config.vector_math,
            "grid": [[k, list(v)] for k, v in config.grid], "config_hash": store.digest, "problem_hash": config.problem_hash,
            "state_labels": [str(s) for s in plant.states], "channel_labels": [ch.name for ch in plant.channels],
            "input_labels": [str(u) for u in plant.inputs], **_units(plant), "failed_chunks": failed, "out": None if path is None else str(path)}
    return result_type(ordered, meta)


def _units(plant) -> dict:
    """The plant's declared units for the table's labels (`ftcontrol.batch.results`); "" where undeclared."""
    states = [str(u) for u in plant.state_units] or [""] * len(plant.states)
    return {"state_units": states, "input_units": [str(u) for u in plant.input_units] or [""] * len(plant.inputs),
            "output_units": [states[idx[0]] for idx in plant.channel_state_index]}


def monte_carlo(problem, controller: str = "proposed", runs: int = 100, radius: float = 0.5, seed: int = 0,
                workers: Optional[int] = None, scheduler=None, out=None, resume: bool = False, chunk_size: int = 64,
                progress: bool = False, vector_math: Optional[str] = None, overwrite: bool = False, **overrides) -> MonteCarloResult:
    """Simulate ``runs`` closed loops from initial states sampled around ``x0``.

    Parameters
    ----------
    problem : Problem
        E.g. ``ftcontrol.load_problem("manipulator")``.
    controller : str
        One of `ftcontrol.controllers.CONTROLLERS`.
    runs : int
        Number of runs.
    radius : float
        Initial states are uniform in the Euclidean ball of this radius around the
        problem's ``simulation.x0`` (state units).
    seed : int
        Root entropy; run ``i`` uses ``SeedSequence(seed, spawn_key=(i,))``.
    workers : int, optional
        Local threads (default: all cores) or, with ``scheduler="processes"``,
        processes. The results do not depend on it.
    scheduler : None, "processes", str or distributed.Client
        ``None`` runs in this process; an address such as ``"tcp://127.0.0.1:8786"``
        or a ``Client`` runs the chunks on a Dask cluster.
    out : str or path-like, optional
        Directory for the chunk files, manifest and aggregated table; a temporary
        directory (removed afterwards) when omitted.
    resume : bool
        Complete the batch already in ``out`` (only missing or failed chunks run).
    chunk_size : int
        Runs per task (and per chunk file).
    progress : bool
        Show a progress bar (runs/s) on stderr.
    vector_math : {None, "exact", "libmvec"}
        ``None``/``"libmvec"`` (default): SIMD lanes with glibc's vector
        sin/cos/pow, about 3x less CPU per run on the manipulator than scalar
        libm. `ftcontrol.simulate` uses the same calls by default, so every row
        equals `simulate` from its ``x0`` bit for bit (events, settling time,
        status). ``"exact"``: scalar libm, equal to ``simulate(vector_math="exact")``;
        the two differ by at most 4 ulp per libmvec call, which can tip a trigger
        decision (a few events of thousands). Deterministic for a given machine
        type and seed, and the same for any ``workers``. Falls back to "exact"
        arithmetic with a `RuntimeWarning` on a CPU without AVX2 (``simulate``
        too). Part of the configuration hash.
    overwrite : bool
        Replace a batch already in ``out`` (any configuration); without it such a
        directory is refused unless ``resume``. A directory that holds files but
        no batch is always refused.
    **overrides
        Dotted settings for every run, e.g. ``**{"simulation.duration": 5.0}``.

    Returns
    -------
    MonteCarloResult
        One row per run; ``.complete`` is False if a chunk failed (its index is in
        ``.meta["failed_chunks"]`` and in the manifest; rerun with ``resume=True``).

    Raises
    ------
    InputError
        Bad arguments, a directory holding another batch, an unreachable scheduler.
    """
    from .plan import point_problem

    check_executor(workers, scheduler)
    problem = point_problem(problem, overrides.items(), _ARG) if overrides else problem
    config = make_config(problem, controller, runs, radius, seed, chunk_size, vector_math=vector_math)
    return run_config(config, problem, out, resume, workers, scheduler, progress, MonteCarloResult, overwrite)


__all__ = ["monte_carlo", "make_config", "run_config", "check_vector_math", "check_executor"]
