"""Where the chunks of a batch run: in this process (default), a process pool or a Dask cluster.

`execute` runs the pending chunks of an `ftcontrol.batch.store.OutputDirectory`
and has it write each chunk as it completes:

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

import os
import re
import traceback
from typing import Callable, Optional

from symbolic.errors import InputError

from .frontend import leave_out, option
from .plan import Chunk, config_to_json
from .progress import Progress
from .store import OutputDirectory
from .worker import _columns_of, _run_chunk_task, _run_chunk_wire, run_chunk

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 3.0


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
                                      f"(e.g. tcp://127.0.0.1:8786), {option('scheduler', 'processes')} for a local process pool, or "
                                      f"{leave_out('scheduler')} to run in this process")
    try:
        return Client(str(scheduler), timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("scheduler", f"cannot reach a Dask scheduler at {scheduler!r} within {timeout:g} s "
                                      f"({type(exc).__name__}: {exc}); start one with `dask scheduler --host 127.0.0.1` "
                                      f"or {leave_out('scheduler')} to run locally") from None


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


__all__ = ["connect", "execute", "CONNECT_TIMEOUT"]
