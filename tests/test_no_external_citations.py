"""The product cites only itself: no reference to documents that do not ship with it.

The paper's errors are explained in ``docs/explanation/paper-errata.md``; code, docs
and notebooks cite its items ("errata C3"). A citation of a document outside the
repository (a "math audit", a path into the developers' notes folder) would send users to nothing.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# The folder name is spelled in two pieces so that this guard does not cite it itself.
FORBIDDEN = re.compile(r"math[- ]audit|" + "shared" + "/", re.IGNORECASE)


def _tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        files = [ROOT / f for f in out.splitlines()]
    except (OSError, subprocess.CalledProcessError):  # an sdist without git: every text file under the root
        files = [p for p in ROOT.rglob("*") if p.is_file() and ".git" not in p.parts]
    return [p for p in files if p.is_file() and p.resolve() != Path(__file__).resolve()]


def offending_lines(text: str) -> list[str]:
    """Lines of ``text`` that cite a document outside the repository."""
    return [line.strip() for line in text.splitlines() if FORBIDDEN.search(line)]


def test_no_file_cites_a_document_that_does_not_ship():
    bad = {}
    for path in _tracked_files():
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue  # binary files (figures)
        lines = offending_lines(text)
        if lines:
            bad[str(path.relative_to(ROOT))] = lines[:3]
    assert not bad, f"citations of documents outside the repository: {bad}"


@pytest.mark.parametrize("line", ["see the math audit", "Math-Audit C3", "(../" + "shared" + "/notes/x.md)"])
def test_the_check_can_fail(line):
    assert offending_lines(line) == [line]


def test_errata_citations_are_allowed():
    assert offending_lines("errata C3 and errata R5 (docs/explanation/paper-errata.md)") == []
