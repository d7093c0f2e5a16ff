"""Dependencies point one way: symbolic <- verification <- ftcontrol.

Two independent checks: a static scan of every import statement, and a fresh
interpreter that imports each lower package and must not have loaded a higher one.
"""
from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "symbolic": {"ftcontrol", "verification"},
    "verification": {"ftcontrol"},
}


def _imported_top_levels(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                names.add(node.args[0].value.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_points_upwards_static(package):
    offenders = []
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = _imported_top_levels(path) & FORBIDDEN[package]
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, "imports that point the wrong way:\n" + "\n".join(offenders)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_import_points_upwards_runtime(package):
    modules = [
        ".".join(p.relative_to(ROOT).with_suffix("").parts)
        for p in sorted((ROOT / package).rglob("*.py"))
        if p.stem != "__init__"
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}:\n"
        "    importlib.import_module(m)\n"
        f"bad = sorted(k for k in sys.modules if k.split('.')[0] in {sorted(FORBIDDEN[package])!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "", f"importing {package} loaded {out.stdout.strip()}"


def test_detector_catches_a_wrong_import(tmp_path):
    """The static scan itself must see an upward import (guards against a vacuous test)."""
    bad = tmp_path / "bad.py"
    bad.write_text("from ftcontrol.simulation.runner import Engine\nimport verification.report\n")
    assert {"ftcontrol", "verification"} <= _imported_top_levels(bad)


# ---------------------------------------------------------------- inside the packages
# The same one-way rule between subpackages. `_imported_modules` resolves relative
# imports and also sees imports inside functions (a lazy import is still a dependency).
INNER_FORBIDDEN = {
    # The loop core never reaches up into the layers built on it.
    "ftcontrol.simulation": {"ftcontrol.batch", "ftcontrol.cli", "ftcontrol.explore", "ftcontrol.export", "ftcontrol.reproduction"},
    "ftcontrol.triggers": {"ftcontrol.batch", "ftcontrol.cli", "ftcontrol.explore", "ftcontrol.export", "ftcontrol.reproduction"},
    "ftcontrol.observers": {"ftcontrol.batch", "ftcontrol.cli", "ftcontrol.explore", "ftcontrol.export", "ftcontrol.reproduction"},
    "ftcontrol.controllers": {"ftcontrol.batch", "ftcontrol.cli", "ftcontrol.explore", "ftcontrol.export", "ftcontrol.reproduction"},
    # Batch runs and C export use the loop, not the front ends.
    "ftcontrol.batch": {"ftcontrol.cli", "ftcontrol.explore", "ftcontrol.export", "ftcontrol.reproduction"},
    "ftcontrol.export": {"ftcontrol.batch", "ftcontrol.cli", "ftcontrol.explore", "ftcontrol.reproduction"},
    # The derivation does not know the model catalogue nor the code generator.
    "symbolic.design": {"symbolic.codegen", "symbolic.models"},
    "symbolic.models": {"symbolic.design", "symbolic.codegen"},
}


def _module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported_modules(path: pathlib.Path) -> set[str]:
    """Dotted names of everything `path` imports, relative imports resolved."""
    package = _module_name(path).split(".")
    if path.stem != "__init__":
        package = package[:-1]
    return _resolve_imports(path.read_text(encoding="utf-8"), package)


def _resolve_imports(source: str, package: list[str]) -> set[str]:
    """Dotted names imported by `source`, a module of the package `package` (its parts)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module.split(".") if node.level == 0 and node.module else (
                package[:len(package) - node.level + 1] + (node.module.split(".") if node.module else []))
            names.add(".".join(base))
            names.update(".".join(base + [alias.name]) for alias in node.names)
    return names


def _within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


@pytest.mark.parametrize("package", sorted(INNER_FORBIDDEN))
def test_no_import_points_upwards_between_subpackages(package):
    offenders = []
    for path in sorted((ROOT / package.replace(".", "/")).rglob("*.py")):
        bad = {f for f in INNER_FORBIDDEN[package] for name in _imported_modules(path) if _within(name, f)}
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, "imports that point the wrong way:\n" + "\n".join(offenders)


def test_relative_and_lazy_imports_are_resolved():
    """Guards against a vacuous test: a lazy relative import upwards must be seen."""
    source = "def f():\n    from ..batch import plan\n    from . import tick\n    from ...symbolic.codegen import laws\n"
    names = _resolve_imports(source, ["ftcontrol", "simulation"])
    assert {"ftcontrol.batch", "ftcontrol.batch.plan", "ftcontrol.simulation.tick", "symbolic.codegen.laws"} <= names
    assert _within("ftcontrol.batch.plan", "ftcontrol.batch") and not _within("ftcontrol.batcher", "ftcontrol.batch")
    assert _module_name(ROOT / "ftcontrol" / "simulation" / "__init__.py") == "ftcontrol.simulation"


# Heavy dependencies stay where their job is: verification is numbers only (it runs in
# `ftcontrol check` without CasADi or SymPy), and within symbolic only codegen needs CasADi.
HEAVY_FORBIDDEN = {
    "verification": {"casadi", "sympy", "symbolic.codegen"},
    "symbolic.problem": {"casadi", "symbolic.codegen"},
    "symbolic.models": {"casadi", "symbolic.codegen"},
    "symbolic.design": {"casadi", "symbolic.codegen"},
}


@pytest.mark.parametrize("package", sorted(HEAVY_FORBIDDEN))
def test_importing_a_package_loads_no_heavy_dependency(package):
    modules = [_module_name(p) for p in sorted((ROOT / package.replace(".", "/")).rglob("*.py"))]
    forbidden = sorted(HEAVY_FORBIDDEN[package])
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}:\n"
        "    importlib.import_module(m)\n"
        f"bad = sorted(f for f in {forbidden!r} if any(k == f or k.startswith(f + '.') for k in sys.modules))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "", f"importing every module of {package} loaded {out.stdout.strip()}"
