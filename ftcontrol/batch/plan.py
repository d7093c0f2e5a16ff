"""The plan of a batch: its configuration, its chunks, each run's initial state.

A batch (a Monte Carlo or a sweep) is a list of `Chunk` s: a grid point (a dict of
dotted overrides such as ``{"trigger.eta": 0.1}``) and a range of run indices. Run
``i`` starts from an initial state drawn with ``numpy.random.SeedSequence(seed,
spawn_key=(i,))``, so a chunk's rows never depend on which worker runs it, on how
many workers there are, or on the order in which chunks finish.

`config_to_json` / `config_from_json` are the wire form of one task (configuration
and chunk) for remote workers: JSON, fields checked by name and type on the way back.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Iterable, Sequence

import numpy as np

from symbolic.errors import InputError

#: Chunk-file layout version, part of `BatchConfig.digest`: a resume never mixes chunk
#: files written with other columns (version 2 added `ftcontrol.batch.worker.WINDOW_COLUMNS`).
CHUNK_COLUMNS_VERSION = 2


@dataclasses.dataclass(frozen=True)
class Chunk:
    """One task: runs ``start .. stop - 1`` of grid point ``point``.

    Attributes
    ----------
    index : int
        Chunk id (its file is ``chunks/chunk-<index>.npz``).
    point : int
        Grid point index (0 for a Monte Carlo).
    overrides : tuple of (str, float)
        Dotted overrides of this point, e.g. ``(("trigger.eta", 0.1),)``.
    start, stop : int
        Run indices (spawn keys).
    """

    index: int
    point: int
    overrides: tuple
    start: int
    stop: int

    @property
    def runs(self) -> int:
        """Runs in the chunk."""
        return self.stop - self.start


@dataclasses.dataclass(frozen=True)
class BatchConfig:
    """What every chunk shares; its hash names the output directory's contents.

    Attributes
    ----------
    kind : {"montecarlo", "sweep"}
    problem_wire : str
        The problem as JSON (`symbolic.problem.wire.problem_to_wire`), for remote workers.
    problem_hash : str
        `ftcontrol.simulation.problem_hash` of the base problem.
    controller : str
    runs : int
        Runs per grid point.
    radius : float
        Initial states are uniform in the ball of this radius around ``x0``.
    seed : int
        Entropy of the root `numpy.random.SeedSequence`.
    chunk_size : int
    grid : tuple of (str, tuple of float)
        The sweep grid (empty for a Monte Carlo).
    vector_math : {"libmvec", "exact"}
        SIMD lanes with vector libm ("libmvec", default) or scalar compiled runs
        with scalar libm ("exact"); either way every row equals `ftcontrol.simulate`
        with the same ``vector_math`` (see `VECTOR_MATH`). Part of the digest, so a
        resume never mixes chunks of the two paths.
    """

    kind: str
    problem_wire: str
    problem_hash: str
    controller: str
    runs: int
    radius: float
    seed: int
    chunk_size: int
    grid: tuple = ()
    vector_math: str = "libmvec"

    def digest(self) -> str:
        """SHA-256 of the configuration (everything that changes a row)."""
        payload = {k: v for k, v in dataclasses.asdict(self).items() if k != "problem_wire"}
        payload["columns_version"] = CHUNK_COLUMNS_VERSION
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()

    def chunks(self) -> list:
        """The chunk plan: every grid point's runs cut into ``chunk_size`` pieces."""
        import itertools

        keys = [k for k, _ in self.grid]
        points = list(itertools.product(*[vals for _, vals in self.grid])) if self.grid else [()]
        out = []
        for p, values in enumerate(points):
            ov = tuple(zip(keys, values))
            for start in range(0, self.runs, self.chunk_size):
                out.append(Chunk(len(out), p, ov, start, min(start + self.chunk_size, self.runs)))
        return out


def initial_states(nominal: Sequence[float], radius: float, seed: int, start: int, stop: int) -> np.ndarray:
    """Initial states of runs ``start .. stop - 1``: uniform in a ball around ``nominal``.

    Parameters
    ----------
    nominal : sequence of float
        Centre (the problem's ``x0``).
    radius : float
        Ball radius (Euclidean, in state units); 0 gives ``nominal`` for every run.
    seed : int
        Root entropy.
    start, stop : int
        Run indices; run ``i`` uses ``SeedSequence(seed, spawn_key=(i,))``.
    """
    x = np.asarray(nominal, dtype=float)
    out = np.tile(x, (stop - start, 1))
    if radius == 0:
        return out
    n = x.size
    for r, i in enumerate(range(start, stop)):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,)))
        d = rng.standard_normal(n)
        out[r] += radius * rng.uniform() ** (1.0 / n) * d / np.linalg.norm(d)
    return out



def point_problem(problem, overrides: Iterable, source: str = "grid"):
    """The problem at one grid point, validated (`InputError` names the bad key).

    Parameters
    ----------
    problem : Problem
    overrides : iterable of (str, value)
        Dotted overrides.
    source : str
        Where the overrides came from, for messages.
    """
    from ..simulation import apply_overrides, validate_simulation

    ov = dict(overrides)
    for key in ov:
        if "." not in key:
            raise InputError(key, "a grid key is a dotted settings field such as 'trigger.eta' or 'simulation.sample_time'", source)
    try:
        p, opts = apply_overrides(problem, ov)
    except InputError as exc:
        raise exc.located(source) from None
    if opts:
        raise InputError(next(iter(opts)), "engine options cannot be swept; allowed: dotted settings fields", source)
    validate_simulation(p, source)
    from ..budgets import check_steps

    check_steps(p, source)
    return p


def config_to_json(config: BatchConfig, chunk: Chunk) -> str:
    """A batch configuration and one chunk as JSON text (what a Dask worker receives).

    Parameters
    ----------
    config : BatchConfig
    chunk : Chunk
    """
    return json.dumps({"config": dataclasses.asdict(config), "chunk": dataclasses.asdict(chunk)}, sort_keys=True, allow_nan=False)


def config_from_json(text: str) -> tuple:
    """`config_to_json` text back as ``(BatchConfig, Chunk)``, fields checked by name and type.

    Parameters
    ----------
    text : str

    Raises
    ------
    InputError
        For text that is not such a document.
    """
    try:
        doc = json.loads(text)
        c, k = doc["config"], doc["chunk"]
        grid = tuple((str(key), tuple(float(v) if isinstance(v, float) else int(v) for v in vals)) for key, vals in c.pop("grid"))
        cfg_fields = {f.name for f in dataclasses.fields(BatchConfig)}
        config = BatchConfig(grid=grid, **{n: v for n, v in c.items() if n in cfg_fields})
        ov = tuple((str(key), float(v) if isinstance(v, float) else int(v)) for key, v in k.pop("overrides"))
        chunk = Chunk(overrides=ov, **{n: int(k[n]) for n in ("index", "point", "start", "stop")})
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError("chunk", f"not a batch task document ({type(exc).__name__}: {str(exc)[:80]})") from None
    return config, chunk


__all__ = ["BatchConfig", "Chunk", "CHUNK_COLUMNS_VERSION", "initial_states", "point_problem", "config_to_json", "config_from_json"]
