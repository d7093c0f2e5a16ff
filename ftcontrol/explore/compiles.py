"""Compiling the explorer's loops in the background, newest first, once per structure.

A change of a compiled-in setting (a controller gain, the sample time, the trigger
kind, the input limit, an exponent: everything but the runtime gains and the
initial state, `ftcontrol.simulation.runtime`) needs a new C loop. Built by gcc it
takes 0.9 s on an idle machine and 2-3 s on a busy one (manipulator, measured); a
loop whose C is already in the disk cache (`ftcontrol.simulation.cache`) is loaded in
about 0.1 s. `BackgroundCompiles` builds one loop at a time in a daemon thread, so the
page keeps working (and shows the CasADi VM run meanwhile, `ftcontrol.explore.evaluate`).
Only the newest request waits: one not yet started is cancelled by a newer one, as a
slider dragged over ten values of ``k1`` needs the last loop only.
"""
from __future__ import annotations

import os
import threading
from collections import OrderedDict
from concurrent.futures import Future
from typing import Hashable, Optional

#: How long (seconds) the live run waits for its compiled loop before it runs on the
#: CasADi VM instead (then the compiled run replaces it when ready). Above the ~0.1-0.3 s
#: that loading a disk-cached loop takes, well below a gcc compile (0.9-3 s).
#: ``FTCONTROL_EXPLORE_WAIT`` overrides it (``inf``: always wait for the compiled loop).
COMPILE_WAIT = float(os.environ.get("FTCONTROL_EXPLORE_WAIT", "0.35"))

#: Structures remembered (LRU, `BackgroundCompiles.size`): a finished entry is a
#: `Future` holding ``True`` (the engine and its library live in the engine cache of
#: `ftcontrol.simulation.api.engine_for`, bounded there).
REMEMBERED = 64


class BackgroundCompiles:
    """One compile at a time, in a daemon thread; a `Future` per loop structure.

    Parameters
    ----------
    size : int
        Finished entries kept (least recently asked for dropped first).
    """

    def __init__(self, size: int = REMEMBERED):
        self.size = int(size)
        self._cond = threading.Condition()
        self._futures: "OrderedDict[Hashable, Future]" = OrderedDict()
        self._pending: Optional[tuple] = None  # (key, engine, future) not started yet
        self._thread: Optional[threading.Thread] = None
        self.started = 0  # compiles begun (tests read it)

    def future(self, key: Hashable, engine) -> Future:
        """The compile of ``engine``'s run kernel (`Engine.kernel`), started if new.

        Parameters
        ----------
        key : hashable
            The loop's structure (equal keys share one compiled loop).
        engine : ftcontrol.simulation.runner.Engine
            Its compiled engine (``compiled=True``); ``kernel()`` is what is run.

        Returns
        -------
        concurrent.futures.Future
            Done (result ``True``) once the kernel is loaded; cancelled when a newer
            key was asked for before this one started; its exception if the compile failed.
        """
        with self._cond:
            fut = self._futures.get(key)
            if fut is not None and not fut.cancelled():
                self._futures.move_to_end(key)
                return fut
            if self._pending is not None:  # overtaken before it started: never built
                old_key, _, old = self._pending
                old.cancel()
                self._futures.pop(old_key, None)
            fut = Future()
            self._futures[key] = fut
            self._pending = (key, engine, fut)
            self._trim()
            if self._thread is None:
                self._thread = threading.Thread(target=self._loop, name="ftcontrol-explore-compile", daemon=True)
                self._thread.start()
            self._cond.notify_all()
            return fut

    def _trim(self) -> None:
        done = [k for k, f in self._futures.items() if f.done()]
        for k in done[: max(0, len(self._futures) - self.size)]:
            del self._futures[k]

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._pending is None:
                    self._cond.wait()
                key, engine, fut = self._pending
                self._pending = None
            try:
                if fut.set_running_or_notify_cancel():
                    self.started += 1
                    engine.kernel()
                    fut.set_result(True)
            except Exception as exc:  # shown on the page (the VM run goes on); never kills the thread
                fut.set_exception(exc)
            finally:
                del engine  # the engine cache owns it; this idle thread must not keep it alive


#: The process's compiles (engines are cached per process, so are their compiles).
COMPILES = BackgroundCompiles()

__all__ = ["COMPILE_WAIT", "REMEMBERED", "BackgroundCompiles", "COMPILES"]
