"""The reproduction figures of the docs are what the current code draws (issue 15).

``docs/_static/reproduction/MANIFEST.json`` is written by the one command that rebuilds
them (`ftcontrol.reproduction.doc_numbers.figures`, ``make figures``). It records a hash
of the code and inputs that draw them and the SHA-256 of each PNG: a change to that code
without a rebuild, or a figure edited by hand, fails here. (The docs build checks the
data fingerprint against a fresh computation: `figures.stale_fingerprint`.)
"""
from __future__ import annotations

import json

from ftcontrol.reproduction.doc_numbers import figures


def _manifest() -> dict:
    return json.loads((figures.TARGET / figures.MANIFEST).read_text(encoding="utf-8"))


def test_figures_are_from_the_current_code():
    m = _manifest()
    assert m["sources"] == figures.sources(), "the figure code gained or lost a module since the figures were drawn"
    assert m["code_hash"] == figures.code_hash(), (
        f"docs/_static/reproduction is stale: {', '.join(figures.sources())} changed since the figures were drawn; "
        f"rerun `{figures.COMMAND}` (make figures)")


def test_figures_are_the_rebuilt_files():
    m = _manifest()
    assert set(m["files"]) == set(figures.FIGURES)
    for name, digest in m["files"].items():
        assert figures._sha256(figures.TARGET / name) == digest, f"docs/_static/reproduction/{name} is not the file {figures.COMMAND} wrote"


def test_staleness_is_detected(tmp_path):
    # The check can fail: a changed statement gives another hash, an edited PNG another digest;
    # a changed import (a module move) does not.
    for rel in figures.sources():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes((figures.ROOT / rel).read_bytes())
    assert figures.code_hash(tmp_path) == figures.code_hash()
    first = tmp_path / figures.sources()[0]
    original = first.read_text(encoding="utf-8")
    first.write_text(original + "\nimport os\nfrom pathlib import Path\n", encoding="utf-8")
    assert figures.code_hash(tmp_path) == figures.code_hash()
    first.write_text(original + "\nDPI = 72\n", encoding="utf-8")
    assert figures.code_hash(tmp_path) != figures.code_hash()
    png = tmp_path / "x.png"
    png.write_bytes((figures.TARGET / "observer.png").read_bytes() + b"\0")
    assert figures._sha256(png) != _manifest()["files"]["observer.png"]
