"""Docstring completeness, in the style of python-control's ``docstrings_test.py``.

Every public function and class of every public module of ``symbolic``,
``verification`` and ``ftcontrol`` (the modules the API pages list, see
``docs/_ext/api_pages.py``) must have a numpydoc docstring with a summary line, and
every parameter of its signature must be documented (``Parameters``, ``Other
Parameters``, or for a dataclass also ``Attributes``). Public methods, classmethods and
staticmethods defined on a public class are held to the same rule; properties need a
docstring.

Modules that are still being written are listed in :data:`INCOMPLETE` with a reason.
They are reported as expected failures; once such a module becomes complete the test
*fails* until its entry is deleted, so the list can only shrink.
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

docscrape = pytest.importorskip(
    "numpydoc.docscrape", reason="numpydoc not installed (pip install -e '.[docs]'); docstrings not checked"
)

from api_pages import public_modules  # noqa: E402  (docs/_ext, put on sys.path above)

#: module -> why it is not complete yet. Delete an entry as soon as its module passes
#: (the test fails otherwise). Never add a module only to make the suite green: say why.
INCOMPLETE: dict[str, str] = {
}

_SECTIONS = ("Parameters", "Other Parameters")


def _documented(doc: "docscrape.NumpyDocString", with_attributes: bool) -> set[str]:
    sections = _SECTIONS + (("Attributes",) if with_attributes else ())
    names: set[str] = set()
    for section in sections:
        for param in doc[section]:
            for name in param.name.split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _signature_params(obj) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):  # builtins without a signature
        return []
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


def _check_callable(where: str, obj, doc_source, with_attributes: bool = False) -> list[str]:
    text = inspect.getdoc(doc_source)
    if not text or not text.strip():
        return [f"{where}: no docstring"]
    try:
        doc = docscrape.NumpyDocString(text)
    except Exception as exc:  # numpydoc raises ValueError and friends on malformed sections
        return [f"{where}: docstring does not parse as numpydoc ({exc})"]
    problems = []
    if not doc["Summary"]:
        problems.append(f"{where}: no summary line")
    documented = _documented(doc, with_attributes)
    for name in _signature_params(obj):
        if name not in documented:
            problems.append(f"{where}: parameter {name!r} not documented")
    return problems


def _own_public_members(module: types.ModuleType, problems: list[str]) -> list[tuple[str, object]]:
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    out = []
    for name in names:
        try:
            obj = getattr(module, name)
        except (AttributeError, ImportError) as exc:  # e.g. a lazy name whose module is missing
            problems.append(f"{module.__name__}.{name}: listed in __all__ but cannot be loaded ({exc})")
            continue
        # Names re-exported from elsewhere are checked in the module that defines them.
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and getattr(obj, "__module__", None) == module.__name__:
            out.append((name, obj))
    return out


def _check_class(where: str, cls: type) -> list[str]:
    init_owner = cls if "__init__" in vars(cls) or dataclasses.is_dataclass(cls) else None
    # The class docstring documents the constructor (numpydoc convention); a class
    # that inherits its constructor unchanged only needs a summary.
    problems = _check_callable(where, cls if init_owner else (lambda: None), cls,
                               with_attributes=dataclasses.is_dataclass(cls))
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        target = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
        if isinstance(member, property):
            if not (member.__doc__ or "").strip():
                problems.append(f"{where}.{name}: property without docstring")
        elif inspect.isfunction(target):
            problems.extend(_check_callable(f"{where}.{name}", target, target))
    return problems


def docstring_problems(module: types.ModuleType) -> list[str]:
    """Every docstring problem of the public functions and classes of ``module``."""
    problems: list[str] = []
    for name, obj in _own_public_members(module, problems):
        where = f"{module.__name__}.{name}"
        if inspect.isclass(obj):
            problems.extend(_check_class(where, obj))
        else:
            problems.extend(_check_callable(where, obj, obj))
    return problems


MODULES = public_modules()


def test_allow_list_names_only_existing_modules():
    stale = sorted(set(INCOMPLETE) - set(MODULES))
    assert not stale, f"INCOMPLETE lists modules that do not exist: {stale}"


@pytest.mark.parametrize("modname", MODULES)
def test_public_docstrings_are_complete(modname):
    module = importlib.import_module(modname)
    problems = docstring_problems(module)
    if modname in INCOMPLETE:
        if not problems:
            pytest.fail(f"{modname} is complete now: delete it from INCOMPLETE in {__file__}")
        pytest.xfail(f"{INCOMPLETE[modname]} ({len(problems)} problems, first: {problems[0]})")
    assert not problems, "\n".join(problems)


# -- the checker itself must be able to fail ---------------------------------------


def _fake_module() -> types.ModuleType:
    mod = types.ModuleType("fake_mod")

    def good(x, y=1, *args, **kwargs):
        """Add things.

        Parameters
        ----------
        x, y : float
            The things.
        *args, **kwargs
            Passed on.
        """

    def missing_param(a, b):
        """Do something.

        Parameters
        ----------
        a : int
            Documented.
        """

    def no_doc(z):
        pass

    @dataclasses.dataclass(frozen=True)
    class Settings:
        """Frozen settings.

        Attributes
        ----------
        k : float
            A gain.
        """

        k: float
        mu: float = 2.0

        def scaled(self, factor):
            """Scale the gain."""
            return self.k * factor

    for obj in (good, missing_param, no_doc, Settings):
        obj.__module__ = "fake_mod"
        setattr(mod, obj.__name__, obj)
    return mod


def test_checker_reports_each_kind_of_gap():
    problems = docstring_problems(_fake_module())
    assert sorted(problems) == sorted([
        "fake_mod.missing_param: parameter 'b' not documented",
        "fake_mod.no_doc: no docstring",
        "fake_mod.Settings: parameter 'mu' not documented",
        "fake_mod.Settings.scaled: parameter 'factor' not documented",
    ])


def test_checker_ignores_reexported_names():
    mod = types.ModuleType("other_mod")
    mod.missing_param = _fake_module().missing_param  # defined in fake_mod
    assert docstring_problems(mod) == []
