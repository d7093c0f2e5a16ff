"""Code generation: SymPy -> CasADi, the AD route, the compiler and its cache, C emission.

* `symbolic.codegen.convert`: SymPy expressions to CasADi ``SX``;
* `symbolic.codegen.laws`: the derived law as CasADi Functions (both routes), C emission;
* `symbolic.codegen.compiler`: compiling a CasADi Function to a shared library, cached by
  content hash.

The names below load on first use (CasADi is imported then).
"""
from .._lazy import lazy_exports

_EXPORTS = {
    "LawFunctions": "laws",
    "law_functions": "laws",
    "expr_function": "laws",
    "derive_ad": "laws",
    "stacked_u_star": "laws",
    "emit_c": "laws",
    "find_compiler": "compiler",
    "generate_c": "compiler",
    "build_shared_library": "compiler",
    "compile_function": "compiler",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = list(_EXPORTS)
