"""Chunked, resumable execution of many runs: locally (default) or on a Dask cluster.

A batch (a Monte Carlo or a sweep) is a list of `Chunk` s: a grid point (a dict of
dotted overrides such as ``{"trigger.eta": 0.1}``) and a range of run indices.
`run_chunk` is a pure function of its chunk: run ``i`` starts from an initial state
drawn with ``numpy.random.SeedSequence(seed, spawn_key=(i,))``, so a chunk's rows
never depend on which worker runs it, on how many workers there are, or on the
order in which chunks finish.

`OutputDirectory` owns the files: one NPZ per chunk (no pickle), written
atomically as it completes, and ``manifest.json`` naming every chunk as ``done``,
``failed`` (with the error) or ``missing``. ``resume=True`` reruns only the chunks
that are not done; a directory that holds another configuration's manifest (or
files that are not ours) is refused, so two sweeps never mix their results.

Executors (`execute`):

* ``scheduler=None``: in this process; each chunk's lock-step groups run on
  ``workers`` CasADi ``map`` threads (one compile, no pickling, no start-up);
* ``scheduler="processes"``: a local process pool of ``workers`` processes;
* any other string (``"tcp://host:8786"``) or a ``distributed.Client``: Dask.
  Workers get the configuration, the chunk and the problem as JSON text
  (`symbolic.problem.wire`, rebuilt through a whitelist and validated again) and send the
  chunk back as NPZ bytes (loaded without pickles): nothing of ours is pickled over
  the network. Results come back to this process, which alone writes files (no
  shared file system).

In-process and process-pool workers get the `Problem` object itself (a pool pickles
it between this machine's own processes), so a problem built in Python runs too.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from symbolic.errors import InputError

#: Runs advanced in lock-step by one compiled group (measured: benchmarks/montecarlo.py).
DEFAULT_LANES = 4
#: How a batch evaluates its runs (`BatchConfig.vector_math`): "libmvec" (default) is
#: the SIMD path of `ftcontrol.simulation.simd` with glibc's vector sin/cos/pow, the
#: arithmetic `ftcontrol.simulate` uses by default too, so every row equals simulate()
#: bit for bit; "exact" is CasADi's scalar C with scalar libm (= simulate(vector_math="exact")).
VECTOR_MATH = ("exact", "libmvec")
#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 3.0
#: The window-metric columns of every chunk file, as `ftcontrol.simulation.metrics.compute_metrics`
#: defines them (``(runs, m)``; ``control_tv`` ``(runs, nu)``).
WINDOW_COLUMNS = ("ise", "iae", "itae", "overshoot", "control_tv")
#: Chunk-file layout version, part of `BatchConfig.digest`: a resume never mixes chunk
#: files written with other columns (version 2 added `WINDOW_COLUMNS`).
CHUNK_COLUMNS_VERSION = 2
STATUS_OF_FAULT = {0: "ok", 4: "diverged"}  # every other fault code is "non-finite"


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


# ------------------------------------------------------------------------ worker side
_PROBLEMS: dict = {}


def _problem(text: str):
    from symbolic.problem.wire import problem_from_wire

    key = hashlib.sha256(text.encode()).hexdigest()
    if key not in _PROBLEMS:
        _PROBLEMS.clear()
        _PROBLEMS[key] = problem_from_wire(text, "<batch problem>")
    return _PROBLEMS[key]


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
    rms = np.where(ok[:, None], _metrics.rms_from_sums(summ["sum_sq_after"], summ["ticks_after"]), np.nan)
    window = _metrics.from_window_sums(summ, N - summ["ticks_after"], N, dt)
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


def _run_chunk_wire(task: str, threads: int = 1) -> bytes:
    """A Dask task: JSON in (configuration, chunk, problem), NPZ bytes out; nothing pickled of ours."""
    config, chunk = config_from_json(task)
    return npz_bytes(run_chunk(config, chunk, threads))


def _columns_of(data: bytes) -> dict:
    import io

    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# ------------------------------------------------------------------------ files
# The store moved to ftcontrol.batch.store (with the directory lock and the hash checks);
# these names stay importable from here.
from .store import FORMAT, MANIFEST, OutputDirectory, npz_bytes, write_bytes as _atomic_bytes  # noqa: E402


# ------------------------------------------------------------------------ progress
class Progress:
    """A runs-per-second progress bar: tqdm when installed, else a line every few seconds.

    Parameters
    ----------
    total : int
        Runs to do.
    desc : str
    enabled : bool
    """

    def __init__(self, total: int, desc: str, enabled: bool = True):
        self.total, self.done, self.t0, self._last = total, 0, time.perf_counter(), 0.0
        self.enabled, self.desc, self.bar = enabled, desc, None
        if enabled:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, desc=desc, unit="run", unit_scale=False, smoothing=0.1, file=sys.stderr)
            except ImportError:
                self.bar = None

    def update(self, runs: int) -> None:
        """Count ``runs`` more finished runs.

        Parameters
        ----------
        runs : int
        """
        self.done += runs
        if self.bar is not None:
            self.bar.update(runs)
        elif self.enabled and (time.perf_counter() - self._last > 2.0 or self.done == self.total):
            self._last = time.perf_counter()
            rate = self.done / max(self._last - self.t0, 1e-9)
            print(f"{self.desc}: {self.done}/{self.total} runs, {rate:.0f} runs/s", file=sys.stderr)

    def close(self) -> None:
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()


# ------------------------------------------------------------------------ executors
def connect(scheduler, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` for ``scheduler`` (an address or a Client), or a clear error.

    Parameters
    ----------
    scheduler : str or distributed.Client
    timeout : float
        Seconds to wait for the scheduler.

    Raises
    ------
    InputError
        ``scheduler``: distributed is not installed, or nothing answers at the address.
    """
    try:
        from distributed import Client
    except ImportError:
        raise InputError("scheduler", "a Dask scheduler needs the optional 'distributed' package: pip install 'ftcontrol[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler
    # An address without a port cannot name a scheduler; refusing it here also avoids a
    # half-built Client whose finaliser prints a traceback at exit.
    if not re.fullmatch(r"((tcp|tls|ws|wss|inproc)://)?[^\s/:]+(:\d{1,5})(/.*)?|(tcp|tls|ws|wss|inproc)://\[[0-9a-fA-F:]+\]:\d{1,5}", str(scheduler)):
        raise InputError("scheduler", f"{str(scheduler)[:60]!r} is not a scheduler address; give HOST:PORT or tcp://HOST:PORT "
                                      "(e.g. tcp://127.0.0.1:8786), 'processes' for a local process pool, or leave it out")
    try:
        return Client(str(scheduler), timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("scheduler", f"cannot reach a Dask scheduler at {scheduler!r} within {timeout:g} s "
                                      f"({type(exc).__name__}: {exc}); start one with `dask scheduler --host 127.0.0.1` "
                                      f"or leave --scheduler out to run locally") from None


def execute(store: OutputDirectory, workers: Optional[int] = None, scheduler=None, progress: bool = True, problem=None) -> list:
    """Run the pending chunks of ``store``; write each as it completes.

    Parameters
    ----------
    store : OutputDirectory
    workers : int, optional
        Local threads (``scheduler=None``) or processes (``"processes"``); default
        ``os.cpu_count()``. Ignored for Dask (the cluster decides).
    scheduler : None, "processes", str or distributed.Client
        Where to run (see the module docstring).
    progress : bool
        Show a progress bar on stderr.
    problem : Problem, optional
        The base problem, given to in-process and pool workers as an object
        (default: rebuilt from the configuration's JSON form).

    Returns
    -------
    list of int
        Failed chunk indices (also in the manifest).
    """
    pending = store.pending()
    total = sum(c.runs for c in pending)
    bar = Progress(total, f"{store.config.kind} {store.config.problem_hash[:8]}", progress and total > 0)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("workers", f"must be a whole number >= 1 (or left out for one per core), got {workers!r}")
    W = int(workers or os.cpu_count() or 1)
    try:
        if scheduler is None:
            for c in pending:
                _one(store, c, lambda: run_chunk(store.config, c, threads=W, problem=problem), bar)
        elif scheduler == "processes":
            _pool(store, pending, W, bar, problem)
        else:
            _dask(store, pending, connect(scheduler), scheduler, bar)
    finally:
        bar.close()
        store.write_manifest(force=True)
    return store.failed()


def _error_text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)[-3:])


def _one(store: OutputDirectory, chunk: Chunk, work: Callable[[], dict], bar: Progress) -> None:
    try:
        cols = work()
    except InputError:
        raise  # bad settings are the user's to fix, not a chunk failure
    except Exception as exc:  # one broken chunk must not stop the batch
        store.fail_chunk(chunk, _error_text(exc))
    else:
        store.write_chunk(chunk, cols)
    bar.update(chunk.runs)


def _pool(store: OutputDirectory, pending: list, workers: int, bar: Progress, problem=None) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    todo = list(pending)
    while todo:
        # spawn, not fork: CasADi and BLAS threads do not survive a fork safely.
        with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(_run_chunk_task, store.config, c, 1, problem): c for c in todo}
            todo = []
            broken = False
            for fut in cf.as_completed(futures):
                c = futures[fut]
                try:
                    cols = fut.result()
                except cf.process.BrokenProcessPool as exc:
                    # A killed worker breaks every unfinished future of the pool; only
                    # the first of them is blamed, the rest are retried in a fresh pool.
                    if not broken:
                        store.fail_chunk(c, _error_text(exc))
                        bar.update(c.runs)
                        broken = True
                    else:
                        todo.append(c)
                    continue
                except InputError:
                    raise
                except Exception as exc:
                    store.fail_chunk(c, _error_text(exc))
                else:
                    store.write_chunk(c, cols)
                bar.update(c.runs)


def _dask(store: OutputDirectory, pending: list, client, scheduler, bar: Progress) -> None:
    from distributed import as_completed

    owned = not isinstance(scheduler, type(client))  # we opened it from an address: we close it
    try:
        futures = {client.submit(_run_chunk_wire, config_to_json(store.config, c), key=f"ftcontrol-chunk-{store.digest[:16]}-{c.index}",
                                 pure=False): c
                   for c in pending}
        for fut in as_completed(list(futures)):
            c = futures[fut]
            try:
                cols = _columns_of(fut.result())
            except InputError:
                raise
            except Exception as exc:  # KilledWorker, a worker-side error, a lost connection
                store.fail_chunk(c, _error_text(exc))
            else:
                store.write_chunk(c, cols)
            bar.update(c.runs)
            fut.release()
    finally:
        if owned:
            client.close()


__all__ = ["BatchConfig", "Chunk", "OutputDirectory", "Progress", "connect", "execute", "initial_states", "npz_bytes",
           "config_to_json", "config_from_json",
           "point_problem", "run_chunk", "simd_lanes", "DEFAULT_LANES", "CONNECT_TIMEOUT", "VECTOR_MATH"]
