"""Symbolic pipeline of ftcontrol: plants, the fixed-time backstepping derivation, code generation.

This package knows nothing of simulation: it imports neither `ftcontrol` nor
`verification`. (A test enforces that.)
"""
from .errors import DerivationError, ExpressionError, FtcontrolError, InputError, PlantStructureError
from .plant import TIME, GainProof, MultiChannelPlant, StrictFeedbackPlant
from .problem import Problem
from .settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings

__all__ = [
    "TIME",
    "GainProof",
    "StrictFeedbackPlant",
    "MultiChannelPlant",
    "Problem",
    "ControllerSettings",
    "ObserverSettings",
    "TriggerSettings",
    "SimulationSettings",
    "FtcontrolError",
    "InputError",
    "ExpressionError",
    "PlantStructureError",
    "DerivationError",
]
