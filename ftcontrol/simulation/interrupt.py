"""Compiled batch kernels that answer Ctrl-C while they run.

Python handles SIGINT between bytecodes only, so a long compiled call (a Monte Carlo
chunk is one call of the lock-step kernel) used to hold a Ctrl-C until it returned:
up to a minute for long runs. Every SIMD kernel (`ftcontrol.simulation.simd`) exports
``ft_arm``, ``ft_disarm`` and a stop flag. `call_interruptibly` arms the kernel (its
own SIGINT handler, which only sets the flag) for the duration of one call; the kernel
reads the flag every `STOP_CHECK_TICKS` ticks and returns; the call then restores
Python's handler and raises `KeyboardInterrupt`. Nothing else changes: no thread, no
copy, and one load per `STOP_CHECK_TICKS` ticks on the normal path. CasADi's own scalar
code has no such flag; `Engine.summaries` bounds those calls instead (one lock-step
group per thread per call).
"""
from __future__ import annotations

import ctypes
import signal
import threading
from pathlib import Path
from typing import Callable, Optional

#: The SIMD kernel reads its stop flag once per this many ticks (a power of two).
STOP_CHECK_TICKS = 256


class KernelInterrupt:
    """The Ctrl-C switch of one loaded kernel library (``ft_arm`` / ``ft_disarm``).

    Parameters
    ----------
    library : path-like
        The shared library, already loaded by ``casadi.external`` (``dlopen`` of the
        same file returns the same handle, so these are the kernel's own functions).
    """

    def __init__(self, library):
        self.library = Path(library)
        lib = ctypes.CDLL(str(self.library))
        self._arm, self._disarm = lib.ft_arm, lib.ft_disarm
        self._arm.restype = self._disarm.restype = ctypes.c_int

    def arm(self) -> bool:
        """Route SIGINT to the kernel's stop flag (cleared); False if that failed."""
        return self._arm() == 0

    def disarm(self) -> bool:
        """Give SIGINT back to Python; True if one arrived while armed."""
        return self._disarm() != 0


def call_interruptibly(evaluate: Callable[[], None], switch: Optional[KernelInterrupt]) -> None:
    """Run ``evaluate()``; a Ctrl-C meanwhile stops the kernel and raises `KeyboardInterrupt`.

    Parameters
    ----------
    evaluate : callable
        One call of a kernel of ``switch``'s library.
    switch : KernelInterrupt or None
        None, a call outside the main thread (Python delivers signals there only)
        or a SIGINT handler other than Python's default (the user's choice wins) run
        ``evaluate`` as it is.

    Raises
    ------
    KeyboardInterrupt
        After the kernel has returned early, when SIGINT arrived during the call
        (its outputs are then incomplete and must be discarded).
    """
    if (switch is None or threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler or not switch.arm()):
        evaluate()
        return
    try:
        evaluate()
    finally:
        interrupted = switch.disarm()
    if interrupted:
        raise KeyboardInterrupt


#: C of the switch, added to every SIMD kernel (`ftcontrol.simulation.simd`).
KERNEL_SWITCH_C = """
#include <signal.h>
/* Ctrl-C while armed (ftcontrol.simulation.interrupt): lane_run returns at its next check */
static volatile sig_atomic_t ft_stop = 0;
static struct sigaction ft_python_sigint;
static void ft_on_sigint(int sig) { (void)sig; ft_stop = 1; }
CASADI_SYMBOL_EXPORT int ft_arm(void) {
  struct sigaction sa = {0};
  sa.sa_handler = ft_on_sigint;
  sigemptyset(&sa.sa_mask);
  ft_stop = 0;
  return sigaction(SIGINT, &sa, &ft_python_sigint);
}
CASADI_SYMBOL_EXPORT int ft_disarm(void) {
  sigaction(SIGINT, &ft_python_sigint, 0);
  return ft_stop;
}
"""

__all__ = ["KernelInterrupt", "call_interruptibly", "STOP_CHECK_TICKS", "KERNEL_SWITCH_C"]
