"""Small modules with one job: every module of the three packages is shorter than 500
lines and every function shorter than 80, except the targets listed in `EXCEPTIONS`,
each with its reason. The list cannot go stale: an exception whose target is gone or
is now within the limit fails, so a split that lands must also shrink the list.

A function's length is the span of its ``def`` statement (``end_lineno - lineno + 1``,
docstring and nested functions included, decorators not); a module's is its line count.
"""
from __future__ import annotations

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("ftcontrol", "symbolic", "verification")
MODULE_LIMIT = 500     # a module has fewer lines than this
FUNCTION_LIMIT = 80    # a function has fewer lines than this

# "path" names a module, "path::qualified.name" a function (methods and nested
# functions are dotted: "Class.method", "outer.inner").
EXCEPTIONS: dict[str, str] = {
    # Empty since the issue-10 splits landed (17 entries at first: batch executors, SIMD,
    # metrics, segments, the reproduction scripts, symbolic's codegen/design/models/problem).
    # An entry names what stays long and why, e.g. "a table of data, one row per model".
}


def measure(path: pathlib.Path, rel: str) -> dict[str, int]:
    """Every module and function of `path` with its length in lines, keyed as in `EXCEPTIONS`."""
    source = path.read_text(encoding="utf-8")
    sizes = {rel: len(source.splitlines())}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = prefix + child.name
                sizes[f"{rel}::{name}"] = child.end_lineno - child.lineno + 1
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)   # functions defined under if/try/with

    visit(ast.parse(source, filename=str(path)), "")
    return sizes


def limit(key: str) -> int:
    return FUNCTION_LIMIT if "::" in key else MODULE_LIMIT


def over_limits(sizes: dict[str, int], exceptions: dict[str, str]) -> list[str]:
    """The targets at or over their limit that `exceptions` does not list."""
    return [f"{key}: {n} lines (limit: fewer than {limit(key)})"
            for key, n in sorted(sizes.items()) if n >= limit(key) and key not in exceptions]


def stale_exceptions(sizes: dict[str, int], exceptions: dict[str, str]) -> list[str]:
    """The exceptions that are gone, within their limit now, or without a reason."""
    stale = []
    for key, reason in sorted(exceptions.items()):
        if key not in sizes:
            stale.append(f"{key}: no longer exists")
        elif sizes[key] < limit(key):
            stale.append(f"{key}: {sizes[key]} lines, within the limit of {limit(key)} now")
        elif not reason.strip():
            stale.append(f"{key}: no reason given")
    return stale


def all_sizes() -> dict[str, int]:
    sizes: dict[str, int] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            sizes.update(measure(path, path.relative_to(ROOT).as_posix()))
    return sizes


def test_modules_and_functions_are_within_the_limits():
    over = over_limits(all_sizes(), EXCEPTIONS)
    assert not over, "over the size limits and not listed in EXCEPTIONS:\n" + "\n".join(over)


def test_no_exception_is_stale():
    stale = stale_exceptions(all_sizes(), EXCEPTIONS)
    assert not stale, "remove these from EXCEPTIONS:\n" + "\n".join(stale)


def test_the_measure_sees_long_functions_methods_and_nested_ones(tmp_path):
    """Guards against a vacuous test: a synthetic module with known spans."""
    def body(indent: int) -> str:
        return (" " * indent + "x = 1\n") * 78

    source = ("import os\n"
              "def long():\n" + body(4)                        # def + 78 lines: 79, within
              + "    return x\n"                               # 80: over
              + "if os.name:\n    def guarded():\n" + body(8)  # 79, under an if
              + "class C:\n    def method(self):\n        def inner():\n" + body(12))
    path = tmp_path / "m.py"
    path.write_text(source)
    sizes = measure(path, "m.py")
    assert sizes["m.py::long"] == 80
    assert sizes["m.py::guarded"] == 79
    assert sizes["m.py::C.method.inner"] == 79 and sizes["m.py::C.method"] == 80
    assert sizes["m.py"] == len(source.splitlines())
    assert [line.split(":")[2] for line in over_limits(sizes, {})] == ["C.method", "long"]
    assert over_limits(sizes, {"m.py::long": "r", "m.py::C.method": "r"}) == []
    stale = stale_exceptions(sizes, {"m.py::long": "r", "m.py::guarded": "r", "m.py::gone": "r", "m.py::C.method": " "})
    assert [line.split(":")[2] for line in stale] == ["C.method", "gone", "guarded"]
