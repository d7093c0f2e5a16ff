"""A runs-per-second progress bar on stderr for a batch."""
from __future__ import annotations

import sys
import time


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


__all__ = ["Progress"]
