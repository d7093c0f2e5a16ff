"""Names of a package loaded on first use (PEP 562), so importing a package stays cheap.

The numbers-only modules (`symbolic.problem.settings`, `symbolic.problem.schema`,
`symbolic.problem.validation`, `symbolic.design.rules`) must import without SymPy or
CasADi: `verification` reads them at check time. Their packages' ``__init__`` therefore
name the public objects of their heavier siblings without importing them.
"""
from __future__ import annotations

import importlib
import sys
from typing import Callable, List, Mapping, Sequence, Tuple


def lazy_exports(
    package: str, modules: Mapping[str, Sequence[str]]
) -> Tuple[Callable[[str], object], Callable[[], List[str]], List[str]]:
    """Module-level ``__getattr__``, ``__dir__`` and ``__all__`` for ``package``.

    Parameters
    ----------
    package : str
        Dotted name of the package (its ``__name__``).
    modules : mapping of str to sequence of str
        Submodule (relative to ``package``) -> the public names it defines.

    Returns
    -------
    (callable, callable, list of str)
        ``__getattr__(name)`` imports the defining submodule on first use and caches
        the value in the package; ``__dir__()`` lists the loaded and the lazy names;
        the names, for ``__all__``.
    """
    exports = {name: module for module, names in modules.items() for name in names}

    def __getattr__(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> List[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__, list(exports)
