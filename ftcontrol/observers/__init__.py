"""Disturbance observers, by name: the registry the controller schemes draw from.

An observer object estimates each channel's lumped disturbance ``D_j`` from the
measured last state ``x_n``, the applied channel input and the known drift and gain
of the last equation. It provides ``step`` (one sample, CasADi, used by
`ftcontrol.simulation.tick`), ``numpy_step`` (its NumPy twin, used by
`ftcontrol.simulation.reference_stepper`), ``rates`` (the continuous right-hand
side, used by `ftcontrol.simulation.interop`), ``input`` (``"applied"`` or
``"commanded"``: which input drives it) and ``RUNTIME``/``runtime_values``/
``with_runtime`` (the gains that are runtime inputs of the compiled step).

Registered (`OBSERVERS`):

- ``"ftdo"``: the fixed-time disturbance observer of Eqs. (7)-(9) with the
  problem's ``[observer]`` gains (`ObserverGains.from_settings`);
- ``"linear"``: the same structure with all exponents 1, a linear extended-state
  observer with a double pole at ``-bandwidth`` (`ObserverGains.linear`).

Adding an observer: a module here with its class, and one entry in `OBSERVERS`.
"""
from __future__ import annotations

from typing import Callable

from .ftdo import ObserverGains, ftdo_euler_step, ftdo_rates, sig, sig_shared


def _ftdo(problem, **options) -> ObserverGains:
    return ObserverGains.from_settings(problem.observer)


def _linear(problem, bandwidth: float = 20.0, **options) -> ObserverGains:
    return ObserverGains.linear(bandwidth)


#: Observer name -> ``builder(problem, **options) -> observer``.
OBSERVERS: dict[str, Callable] = {"ftdo": _ftdo, "linear": _linear}


def build_observer(name: str, problem, **options):
    """The registered observer ``name`` for ``problem``.

    Parameters
    ----------
    name : str
        A key of `OBSERVERS`.
    problem : symbolic.problem.Problem
    **options
        Passed to the builder (``bandwidth=`` for ``"linear"``).

    Raises
    ------
    ValueError
        For an unknown name, listing the registered ones.
    """
    if name not in OBSERVERS:
        raise ValueError(f"unknown observer {name!r}; allowed: {', '.join(OBSERVERS)}")
    return OBSERVERS[name](problem, **options)


__all__ = ["OBSERVERS", "build_observer", "ObserverGains", "ftdo_euler_step", "ftdo_rates", "sig", "sig_shared"]
