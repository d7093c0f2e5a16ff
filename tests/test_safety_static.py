"""Static guards over the source: no call that can run code from data.

* every ``np.load`` passes ``allow_pickle=False``;
* no ``pickle.load``/``loads``, ``eval``, ``exec``, ``parse_expr``;
* ``sympify`` only with ``strict=True`` (which never parses text).

A new call of that kind fails here, naming the file and the line; strings from users go
through `symbolic.problem.expressions.parse_expression` or `as_sympy` instead.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("symbolic", "verification", "ftcontrol")


def _calls():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Call):
                    f = node.func
                    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
                    owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else ""
                    yield f"{path.relative_to(ROOT)}:{node.lineno}", owner, name, {k.arg: k.value for k in node.keywords}


def _true(node) -> bool:
    return isinstance(node, ast.Constant) and node.value is True


def _false(node) -> bool:
    return isinstance(node, ast.Constant) and node.value is False


def test_no_call_runs_code_from_data():
    bad = []
    for where, owner, name, kw in _calls():
        if name == "load" and owner in ("np", "numpy") and not _false(kw.get("allow_pickle")):
            bad.append(f"{where}: np.load without allow_pickle=False")
        if owner == "pickle" and name in ("load", "loads"):
            bad.append(f"{where}: pickle.{name}")
        if owner == "" and name in ("eval", "exec"):
            bad.append(f"{where}: {name}()")
        if name == "parse_expr":
            bad.append(f"{where}: parse_expr")
        if name == "sympify" and not _true(kw.get("strict")):
            bad.append(f"{where}: sympify without strict=True")
    assert not bad, "\n".join(bad)


def test_the_guard_sees_a_bad_call(tmp_path, monkeypatch):
    pkg = tmp_path / "ftcontrol"
    pkg.mkdir()
    (pkg / "bad.py").write_text("import sympy as sp\nx = sp.sympify(text)\n")
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    with pytest.raises(AssertionError, match="sympify without strict=True"):
        test_no_call_runs_code_from_data()
