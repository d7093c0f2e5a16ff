"""The problem a user states: plant, references and settings, and the file that holds them.

* `symbolic.problem.plant`: `StrictFeedbackPlant` (Eq. (1)) and `MultiChannelPlant`;
* `symbolic.problem.definition`: `Problem`, a plant with its references and settings;
* `symbolic.problem.settings` and `symbolic.problem.schema`: every settings field,
  declared once (type, unit, range, finding, equation); `symbolic.problem.validation`
  converts and checks raw values against that declaration (all three numbers-only);
* `symbolic.problem.expressions`: the expression language of the file (no eval);
* `symbolic.problem.smoothness`: where a term is not smooth enough for the derivation;
* `symbolic.problem.file`: reading and writing problem files (``builtin/`` holds the
  shipped ones); `symbolic.problem.wire`: the JSON form sent to batch workers.

The names below load on first use, so ``import symbolic.problem.settings`` stays free of
SymPy.
"""
from .._lazy import lazy_exports

_MODULES = {
    "plant": ("TIME", "GainProof", "StrictFeedbackPlant", "MultiChannelPlant"),
    "definition": ("Problem",),
    "settings": ("ControllerSettings", "ObserverSettings", "TriggerSettings", "SimulationSettings"),
    "expressions": ("parse_expression",),
    "file": ("load_problem", "loads_problem", "dump_problem", "write_problem", "builtin_problems"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _MODULES)
