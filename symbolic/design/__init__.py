"""The fixed-time backstepping design.

* `symbolic.design.rules`: the numbers-only rules (``p = (1 + gamma1)/2``, the patch
  plan), read by `verification` at check time; imported here eagerly because they need
  neither SymPy nor CasADi;
* `symbolic.design.sig`: ``sig(x, a)``, ``|x|^b`` and the patched ``sig`` near zero;
* `symbolic.design.backstepping`: the derivation, paper Eqs. (18)-(25);
* `symbolic.design.latex`: the derived quantities in LaTeX.

The derivation's names load on first use.
"""
from .._lazy import lazy_exports
from .rules import default_patch_smoothness, lyapunov_exponents, patch_plan

_MODULES = {
    "law": ("DerivedLaw", "SingularityWarning"),
    "graph": ("Intermediate",),
    "backstepping": ("derive", "derive_channels"),
    "latex": ("render_latex",),
}

__getattr__, __dir__, _LAZY = lazy_exports(__name__, _MODULES)

__all__ = ["lyapunov_exponents", "patch_plan", "default_patch_smoothness", *_LAZY]
