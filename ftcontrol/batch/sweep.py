"""`sweep(problem, grid={"trigger.eta": [...], ...}) -> SweepResult`: a settings grid.

Every point of the Cartesian product of the grid is a problem with those dotted
settings replaced (validated like `ftcontrol.simulate` overrides). Each point runs
``runs`` initial states (default 1: the problem's ``x0``); run ``i`` uses the same
``SeedSequence(seed, spawn_key=(i,))`` at every point (common random numbers, so
points are compared on the same initial states). Every point compiles its own loop
once (cached on disk by content hash).
"""
from __future__ import annotations

from typing import Mapping, Optional

import numpy as np

from symbolic.errors import InputError
from symbolic.problem.validation import check_swept

from .results import SweepResult
from .plan import point_problem
from .montecarlo import make_config, run_config

_ARG = "sweep() argument"


def normalise_grid(grid: Mapping, source: str = _ARG) -> tuple:
    """``{key: values}`` -> ``((key, (float, ...)), ...)``, checked.

    Parameters
    ----------
    grid : mapping
        Dotted settings key -> non-empty sequence of finite numbers, each within
        the field's declared range and gain condition (`check_swept`).
    source : str
        Where the grid came from, for messages.
    """
    if not isinstance(grid, Mapping) or not grid:
        raise InputError("grid", "needs at least one dotted key with values, e.g. {'trigger.eta': [0.1, 0.2]}", source)
    out = []
    for key, values in grid.items():
        vals = list(values) if isinstance(values, (list, tuple, np.ndarray)) else None
        if not vals:
            raise InputError(f"grid[{key!r}]", "needs a non-empty list of numbers", source)
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
                raise InputError(f"grid[{key!r}]", f"values must be finite numbers, got {v!r}", source)
        vals = [int(v) if isinstance(v, (int, np.integer)) else float(v) for v in vals]
        check_swept(str(key), vals, source, f"grid[{key!r}]")  # the settings schema, conditions included
        out.append((str(key), tuple(vals)))
    return tuple(out)


def sweep(problem, grid: Mapping, controller: str = "proposed", runs: int = 1, radius: float = 0.0, seed: int = 0,
          workers: Optional[int] = None, scheduler=None, out=None, resume: bool = False, chunk_size: int = 64,
          progress: bool = False, vector_math: Optional[str] = None, overwrite: bool = False) -> SweepResult:
    """Simulate every point of a settings grid (optionally a Monte Carlo at each).

    Parameters
    ----------
    problem : Problem
    grid : mapping
        Dotted settings key -> values, e.g. ``{"trigger.eta": [0.1, 0.2],
        "trigger.sigma": [0.5, 0.9]}`` (4 points).
    controller : str
    runs : int
        Runs per point.
    radius : float
        Ball of initial states around ``x0`` (0: every run starts at ``x0``).
    seed : int
        Root entropy of the initial states.
    workers : int, optional
        Local threads (or processes with ``scheduler="processes"``).
    scheduler : None, "processes", str or distributed.Client
        As for `ftcontrol.monte_carlo`.
    out : str or path-like, optional
        Output directory (temporary if omitted).
    resume : bool
        Complete the sweep already in ``out``.
    chunk_size : int
        Runs per task (a task never spans two points).
    progress : bool
        Show a progress bar (runs/s).
    vector_math : {None, "exact", "libmvec"}
        SIMD lanes with vector libm (``None``/``"libmvec"``, default) or scalar
        libm (``"exact"``), as for `ftcontrol.monte_carlo`.
    overwrite : bool
        Replace a batch already in ``out``, as for `ftcontrol.monte_carlo`.

    Returns
    -------
    SweepResult
        One row per (point, run), with a column per grid key.
    """
    g = normalise_grid(grid)
    import itertools

    from .montecarlo import check_executor

    check_executor(workers, scheduler, _ARG)
    from ..budgets import check_batch
    from .montecarlo import _whole

    points = 1
    for _, vals in g:
        points *= len(vals)
    check_batch(problem, _whole(runs, "runs", 1, _ARG), points, _whole(chunk_size, "chunk_size", 1, _ARG), _ARG)
    keys = [key for key, _ in g]
    for values in itertools.product(*[vals for _, vals in g]):  # every point valid before anything runs
        point_problem(problem, zip(keys, values), _ARG)
    config = make_config(problem, controller, runs, radius, seed, chunk_size, kind="sweep", grid=g, source=_ARG,
                         vector_math=vector_math)
    return run_config(config, problem, out, resume, workers, scheduler, progress, SweepResult, overwrite)


__all__ = ["sweep", "normalise_grid"]
