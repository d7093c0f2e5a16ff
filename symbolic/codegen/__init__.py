"""Code generation: SymPy -> CasADi, the AD route, the compiler and its cache, C emission.

* `symbolic.codegen.convert`: SymPy expressions to CasADi ``SX``;
* `symbolic.codegen.laws`: the derived law (and any SymPy expressions) as named CasADi
  Functions;
* `symbolic.codegen.ad`: the CasADi-AD derivation route, independent of the SymPy one;
* `symbolic.codegen.emit`: standalone C of the law;
* `symbolic.codegen.compiler`: compiling a CasADi Function to a shared library, cached by
  content hash.

The names below load on first use (CasADi is imported then).
"""
from .._lazy import lazy_exports

_MODULES = {
    "laws": ("LawFunctions", "law_functions", "expr_function", "stacked_u_star"),
    "ad": ("derive_ad",),
    "emit": ("emit_c",),
    "compiler": ("find_compiler", "generate_c", "build_shared_library", "compile_function"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _MODULES)
