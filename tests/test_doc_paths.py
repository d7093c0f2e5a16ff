"""The maps cannot go stale: every repository path and every dotted ftcontrol/symbolic/
verification name written as inline code in the Markdown pages exists.

Paths are inline-code spans that start with a top-level folder of the repository
(``ftcontrol/simulation/tick.py``, ``tests/test_layering.py``); placeholders
(``<rule>.py``), globs and calls are not paths. Dotted names (``ftcontrol.triggers.rule_for``,
``symbolic.problem.schema.setting(...)``: the part before the call) must import and
resolve attribute by attribute. Fenced code blocks are examples and are not read.
"""
from __future__ import annotations

import importlib
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
TOP_LEVEL = ("ftcontrol", "symbolic", "verification", "tests", "docs", "benchmarks", "examples")
GENERATED = ("docs/_build/",)   # written by `make docs`, named in README.md as where to look
PAGES = sorted({ROOT / "CONTRIBUTING.md", ROOT / "README.md",
                *(p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts)})

INLINE = re.compile(r"(?<!`)`([^`\n]+)`(?!`)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)
DOTTED = re.compile(r"^((?:ftcontrol|symbolic|verification)(?:\.[A-Za-z_]\w*)+)")


def inline_code(text: str) -> list[str]:
    """The inline-code spans of a Markdown text, fenced blocks left out."""
    return [m.group(1).strip() for m in INLINE.finditer(FENCE.sub("", text))]


def repository_path(span: str):
    """The repository path a span names, or None."""
    if any(c in span for c in "<>{}*()=, "):
        return None
    head = span.split("/")[0]
    return span.rstrip("/") if "/" in span and head in TOP_LEVEL else None


def resolves(name: str) -> bool:
    """Whether ``a.b.c`` imports as a module and resolves attribute by attribute."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError as err:
            if err.name and not ".".join(parts[:i]).startswith(err.name):
                raise   # a dependency is missing, not the module: say so
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_named_path_and_module_exists(page):
    missing = []
    for span in inline_code(page.read_text(encoding="utf-8")):
        path = repository_path(span)
        if path and not path.startswith(GENERATED) and not (ROOT / path).exists():
            missing.append(f"path {path}")
        dotted = DOTTED.match(span)
        if dotted and not resolves(dotted.group(1)):
            missing.append(f"name {dotted.group(1)}")
    assert not missing, f"{page.relative_to(ROOT)} names what does not exist:\n" + "\n".join(sorted(set(missing)))


def test_the_maps_are_read():
    """Guards against a vacuous test: the two maps are among the pages and name many paths."""
    assert ROOT / "docs" / "architecture.md" in PAGES and ROOT / "CONTRIBUTING.md" in PAGES
    spans = inline_code((ROOT / "docs" / "architecture.md").read_text(encoding="utf-8"))
    assert sum(repository_path(s) is not None for s in spans) >= 40


def test_the_detectors_see_stale_names():
    text = "See `ftcontrol/engine.py`, `ftcontrol.simulation.nothing_here` and `ftcontrol/triggers/<rule>.py`.\n```\n`ftcontrol/x.py`\n```\n"
    spans = inline_code(text)
    assert [repository_path(s) for s in spans] == ["ftcontrol/engine.py", None, None]
    assert not (ROOT / "ftcontrol" / "engine.py").exists()
    assert not resolves("ftcontrol.simulation.nothing_here") and resolves("ftcontrol.simulation.tick.build_step")
    assert not resolves("ftcontrol.no_such_module.x")
