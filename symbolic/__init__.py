"""Symbolic pipeline of ftcontrol: plants, the fixed-time backstepping derivation, code generation.

Laid out by concept, each a subpackage. At import time dependencies inside point one way:
``errors``, ``files`` <- ``design.rules``, ``design.sig``, ``design.patch`` (leaves) <-
``problem`` <- ``models``, ``design`` <- ``codegen``. Two calls reach back lazily, at use:
the problem-file reader builds a ``model = ...`` plant through `symbolic.models`, and
`symbolic.problem.setup_values` evaluates terms through `symbolic.codegen`.

* `symbolic.problem`: what the user states: the plant, references, settings (one schema),
  the expression language, the problem file and its wire form;
* `symbolic.models`: the built-in plants and the Euler-Lagrange route to them;
* `symbolic.design`: the derivation (Eqs. (18)-(25)), ``sig`` and its patch, the
  numbers-only design rules, LaTeX;
* `symbolic.codegen`: SymPy -> CasADi, the AD route, the compiler and its cache, C emission;
* `symbolic.errors`, `symbolic.files`: the exceptions and the atomic file writes every
  layer (and ftcontrol) uses.

This package knows nothing of simulation: it imports neither `ftcontrol` nor
`verification`. (A test enforces that.) Its names are loaded on first use, so that
the numbers-only modules (`symbolic.problem.settings`, `symbolic.problem.schema`,
`symbolic.problem.validation`, `symbolic.design.rules`) can be imported without SymPy;
`verification` relies on that.
"""
from ._lazy import lazy_exports

_MODULES = {
    "problem.plant": ("TIME", "GainProof", "StrictFeedbackPlant", "MultiChannelPlant"),
    "problem.definition": ("Problem",),
    "problem.settings": ("ControllerSettings", "ObserverSettings", "TriggerSettings", "SimulationSettings"),
    "errors": ("FtcontrolError", "InputError", "ExpressionError", "PlantStructureError", "NonSmoothTermError", "DerivationError"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _MODULES)
