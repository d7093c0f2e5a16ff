"""Symbolic pipeline of ftcontrol: plants, the fixed-time backstepping derivation, code generation.

This package knows nothing of simulation: it imports neither `ftcontrol` nor
`verification`. (A test enforces that.) Its names are loaded on first use, so that
the numbers-only modules (`symbolic.settings`, `symbolic.schema`, `symbolic.design`)
can be imported without SymPy; `verification` relies on that.
"""
import importlib

_EXPORTS = {
    "TIME": "plant",
    "GainProof": "plant",
    "StrictFeedbackPlant": "plant",
    "MultiChannelPlant": "plant",
    "Problem": "problem",
    "ControllerSettings": "settings",
    "ObserverSettings": "settings",
    "TriggerSettings": "settings",
    "SimulationSettings": "settings",
    "FtcontrolError": "errors",
    "InputError": "errors",
    "ExpressionError": "errors",
    "PlantStructureError": "errors",
    "NonSmoothTermError": "errors",
    "DerivationError": "errors",
}


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'symbolic' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


__all__ = list(_EXPORTS)
