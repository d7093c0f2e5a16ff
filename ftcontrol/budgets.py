"""Budgets: refuse a request whose memory or work is out of reach *before* allocating it.

A request that is accepted must run: ``--runs 1e12`` or a 1000^3 grid used to exhaust
memory while the chunk plan was built, ``substeps = 1e9`` hung, and 10^6 recorded
samples of the manipulator peaked above 5 GB. Each check here estimates the request
from the problem and the arguments alone (nothing is built or compiled) and raises
`symbolic.errors.InputError` naming the field, the estimate and the limit.

Limits (module constants, so the documentation and the messages quote the same numbers):

* one recorded run (`check_recorded_run`): estimated peak at most `MAX_RECORD_BYTES`
  (and at most the memory the system reports available);
* integration work of one run: ``samples x substeps <= MAX_STEPS_PER_RUN``, and
  ``substeps <= MAX_SUBSTEPS``;
* a batch (`check_batch`): at most `MAX_BATCH_ROWS` rows (runs x grid points),
  `MAX_GRID_POINTS` grid points and `MAX_CHUNKS` chunks.
"""
from __future__ import annotations

import math
from typing import Optional

from symbolic.errors import InputError

#: Estimated peak bytes one recorded run may take (``ftcontrol simulate``).
MAX_RECORD_BYTES = 4 * 1024**3
#: Peak bytes allowed per recorded value (one row of the record at one sample): 3 x the
#: 8 B it takes. The segmented runner (`ftcontrol.simulation.segments`) writes the
#: record into one preallocated array: benchmarks/memory.py measured the manipulator
#: (21 rows) 10^6 samples at 1.09 x the recorded bytes above a 10 s run for the run,
#: 1.57 x with its metrics. Re-measure when the engine's record changes.
BYTES_PER_RECORDED_VALUE = 24
#: Most integrator substeps per sample.
MAX_SUBSTEPS = 10_000
#: Most integrator steps (samples x substeps) in one run.
MAX_STEPS_PER_RUN = 10**8
#: Most rows of one batch table (runs per point x grid points).
MAX_BATCH_ROWS = 10**7
#: Most points of one sweep grid (each point is its own problem to check and compile).
MAX_GRID_POINTS = 10_000
#: Most chunks (tasks, files) of one batch.
MAX_CHUNKS = 10**6


def samples_of(problem) -> int:
    """Samples of one run: ``duration / sample_time``, rounded as the engine does.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    """
    s = problem.simulation
    try:
        return max(1, int(round(float(s.duration) / float(s.sample_time))))
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):
        return 1  # not a valid setting: `validate_simulation` names it


def record_rows(problem) -> int:
    """Rows of the per-sample record: ``x`` (nx), seven per channel, three flags.

    The layout is `ftcontrol.simulation.layout.RECORD`: ``x, u, u_star, dhat, theta, e1, D``
    (one per channel, ``x`` one per state) and ``event, fault, clipped``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    """
    plant = problem.plant
    return len(plant.states) + 7 * len(plant.channels) + 3


def available_memory() -> Optional[int]:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes, or None where it cannot be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_steps(problem, source: Optional[str] = None) -> None:
    """Refuse ``substeps`` above `MAX_SUBSTEPS` or ``samples x substeps`` above `MAX_STEPS_PER_RUN`.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    source : str, optional
        Where the settings came from, for messages.
    """
    sub = problem.simulation.substeps
    if isinstance(sub, bool) or not isinstance(sub, int):
        return  # not a whole number: `validate_simulation` names it
    if sub > MAX_SUBSTEPS:
        raise InputError("simulation.substeps", f"is {sub}; at most {MAX_SUBSTEPS} substeps per sample are allowed "
                                                "(use a smaller sample_time, or another integrator, for a stiff plant)", source)
    steps = samples_of(problem) * int(sub)
    if steps > MAX_STEPS_PER_RUN:
        raise InputError("simulation.substeps", f"{samples_of(problem)} samples x {sub} substeps = {steps:.3g} integrator steps "
                                                f"per run; the limit is {MAX_STEPS_PER_RUN:.0e} (shorten the run or lower substeps)",
                         source)


def check_recorded_run(problem, source: Optional[str] = None) -> int:
    """Refuse a recorded run whose estimated peak memory exceeds the limit; return the estimate.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    source : str, optional
        Where the settings came from, for messages.

    Returns
    -------
    int
        The estimated peak in bytes (``samples x record rows x``
        `BYTES_PER_RECORDED_VALUE`).
    """
    check_steps(problem, source)
    n, rows = samples_of(problem), record_rows(problem)
    need = n * rows * BYTES_PER_RECORDED_VALUE
    free = available_memory()
    limit = MAX_RECORD_BYTES if free is None else min(MAX_RECORD_BYTES, free)
    if need > limit:
        which = f"the limit is {_gb(MAX_RECORD_BYTES)}" + (f" and {_gb(free)} is available" if free is not None else "")
        raise InputError("simulation.duration", f"records {n:.3g} samples x {rows} values, an estimated {_gb(need)} at peak; "
                                                f"{which}. Shorten the run, raise sample_time, or run it with "
                                                "montecarlo (summaries only, no record)", source)
    return need


def check_batch(problem, runs: int, points: int, chunk_size: int, source: Optional[str] = None) -> None:
    """Refuse a batch larger than `MAX_BATCH_ROWS` rows, `MAX_GRID_POINTS` points or `MAX_CHUNKS` chunks.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The base problem (its per-run work is checked too).
    runs : int
        Runs per grid point.
    points : int
        Grid points (1 for a Monte Carlo).
    chunk_size : int
        Runs per chunk.
    source : str, optional
        Where the arguments came from, for messages.
    """
    if points > MAX_GRID_POINTS:
        raise InputError("grid", f"has {points:.3g} points; at most {MAX_GRID_POINTS} are allowed in one sweep "
                                 "(each point is checked and compiled on its own)", source)
    rows = runs * points
    if rows > MAX_BATCH_ROWS:
        raise InputError("runs", f"{runs:.3g} runs x {points} point(s) = {rows:.3g} rows; at most {MAX_BATCH_ROWS:.0e} rows "
                                 "in one batch (split it into several output directories)", source)
    chunks = math.ceil(runs / chunk_size) * points
    if chunks > MAX_CHUNKS:
        raise InputError("chunk_size", f"{runs} runs in chunks of {chunk_size} x {points} point(s) = {chunks:.3g} chunks; "
                                       f"at most {MAX_CHUNKS:.0e} (raise chunk_size)", source)
    check_steps(problem, source)


__all__ = ["check_batch", "check_recorded_run", "check_steps", "record_rows", "samples_of", "available_memory",
           "MAX_RECORD_BYTES", "BYTES_PER_RECORDED_VALUE", "MAX_SUBSTEPS", "MAX_STEPS_PER_RUN", "MAX_BATCH_ROWS",
           "MAX_GRID_POINTS", "MAX_CHUNKS"]
