"""Debounced, latest-only background computation for the explorer.

A slider sends dozens of values per second; each simulation takes a fraction of
a second. `LatestWorker` waits until the input has been quiet for ``delay``
seconds, computes only the newest value, and hands every result to ``publish``
with its generation number, so the screen can tell an up-to-date result from one
overtaken by a newer change, and the last result published is always the newest.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Callable, Optional


class LatestWorker:
    """Run ``compute`` on the newest submitted value, in one background thread.

    Parameters
    ----------
    compute : callable
        ``compute(value) -> result``; an exception becomes the result (it is
        published, never raised in the thread).
    publish : callable
        ``publish(generation, result)``, called in the worker thread after each
        computation; the app forwards it to the browser's document thread-safely.
    delay : float
        Quiet time in seconds before a computation starts (the debounce).
    """

    def __init__(self, compute: Callable[[Any], Any], publish: Callable[[int, Any], None], delay: float = 0.12):
        self._compute = compute
        self._publish = publish
        self.delay = float(delay)
        self._cond = threading.Condition()
        self._value: Any = None
        self._generation = 0
        self._done = 0
        self._running = 0
        self._last_submit = 0.0
        self._stopped = False
        self._thread = threading.Thread(target=self._loop, name="ftcontrol-explore-worker", daemon=True)
        self._thread.start()

    @property
    def generation(self) -> int:
        """Number of values submitted so far."""
        return self._generation

    @property
    def running(self) -> int:
        """Generation being computed now (0 when idle), for a progress note of that job."""
        return self._running

    @property
    def done(self) -> int:
        """Generation of the last published result (0 before the first)."""
        return self._done

    def submit(self, value: Any) -> int:
        """Queue ``value``, replacing any value not yet started.

        Parameters
        ----------
        value : object
            Passed to ``compute``.

        Returns
        -------
        int
            The value's generation.
        """
        with self._cond:
            self._generation += 1
            self._value = value
            self._last_submit = time.monotonic()
            self._cond.notify()
            return self._generation

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until the newest value's result is published (for tests and scripts).

        Parameters
        ----------
        timeout : float
            Seconds to wait at most.

        Returns
        -------
        bool
            True when idle, False on time-out.
        """
        end = time.monotonic() + timeout
        with self._cond:
            while self._done < self._generation:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def stop(self) -> None:
        """Stop the thread after the current computation (pending values are dropped)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=10)

    def _next(self) -> Optional[tuple]:
        with self._cond:
            while not self._stopped:
                if self._done < self._generation:
                    quiet = time.monotonic() - self._last_submit
                    if quiet >= self.delay:
                        return self._generation, self._value
                    self._cond.wait(self.delay - quiet)
                else:
                    self._cond.wait()
            return None

    def _loop(self) -> None:
        while True:
            job = self._next()
            if job is None:
                return
            generation, value = job
            self._running = generation
            try:
                result = self._compute(value)
            except Exception as exc:  # shown on screen; the app must keep running
                result = exc
            try:
                self._publish(generation, result)
            finally:
                with self._cond:
                    self._done = max(self._done, generation)
                    self._running = 0
                    self._cond.notify_all()


__all__ = ["LatestWorker"]
