"""Every tutorial notebook is stored without outputs and executes without error.

The issue requires that the test suite runs every notebook in ``docs/tutorials``
and fails on any error (nbclient, a ``python3`` kernel from ``ipykernel``), with a
120 s budget per notebook; each is written to finish in well under 60 s.
"""
from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="the test extra provides nbformat, nbclient and ipykernel")

TUTORIALS = Path(__file__).resolve().parent.parent / "docs" / "tutorials"
NOTEBOOKS = sorted(TUTORIALS.glob("*.ipynb"))
TIMEOUT = 120  # seconds per cell and, in practice, per notebook


def test_there_are_at_least_six_tutorials():
    assert len(NOTEBOOKS) >= 6, [p.name for p in NOTEBOOKS]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count is not None)]
    assert not dirty, f"{path.name}: cells {dirty} carry outputs; clear them before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_ends_with_an_exercise_whose_answer_the_next_cell_checks(path):
    """Question (markdown), the student's answer cell (worked answer folded), a check cell that asserts."""
    question, answer, check = nbformat.read(path, as_version=4).cells[-3:]
    assert question.cell_type == "markdown" and "exercise" in question.source.lower(), f"{path.name}: no exercise at the end"
    assert answer.cell_type == "code" and "answer =" in answer.source, f"{path.name}: the cell after the question must set `answer`"
    assert answer.metadata.get("jupyter", {}).get("source_hidden") is True, f"{path.name}: fold the worked answer (source_hidden)"
    assert check.cell_type == "code" and "assert" in check.source and "answer" in check.source, f"{path.name}: the last cell must check `answer`"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_executes(path, tmp_path):
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(path, as_version=4)
    # run in a scratch directory, so a notebook can never litter the source tree
    client = nbclient.NotebookClient(nb, timeout=TIMEOUT, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError, naming the cell, on any error
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.get("output_type") == "error"]
    assert not errors
