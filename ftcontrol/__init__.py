"""ftcontrol: fixed-time, event-triggered control of uncertain strict-feedback systems.

The top-level names are imported lazily (PEP 562), so that ``import ftcontrol``
and the CLI start quickly; CasADi and Matplotlib load only when used.

>>> import ftcontrol
>>> problem = ftcontrol.load_problem("manipulator")        # doctest: +SKIP
>>> result = ftcontrol.simulate(problem, controller="proposed")  # doctest: +SKIP
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> module that defines it
_LAZY = {
    "load_problem": "symbolic.problem.file",
    "derive": "symbolic.design.backstepping",
    "check": "ftcontrol.checking",
    "simulate": "ftcontrol.simulation",
    "SimulationResult": "ftcontrol.simulation.result",
    "monte_carlo": "ftcontrol.batch.montecarlo",
    "sweep": "ftcontrol.batch.sweep",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ftcontrol' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_LAZY])


__all__ = ["__version__", *_LAZY]
