"""A warning raised while a command runs is one line ``ftcontrol CMD: warning ...``, not Python's form.

Before: ``ftcontrol demo`` (and ``check``/``simulate`` of a ``singularity = "raw"`` problem)
printed ``.../symbolic/design/backstepping.py:619: SingularityWarning: ...`` followed by
the source line ``laws.append(derive(...))``. ``--debug`` keeps Python's form.
"""
from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from ftcontrol.cli.reporting import warnings_as_lines

ROOT = Path(__file__).resolve().parents[2]
RAW = """[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[controller]
singularity = "raw"
[simulation]
duration = 0.5
x0 = [-1.0, 0.0]
"""


def test_a_warning_becomes_one_line_naming_the_command(capsys):
    with warnings_as_lines("ftcontrol demo"):
        warnings.warn("first part\n   second part", RuntimeWarning)
        warnings.warn("plain", UserWarning)
    err = capsys.readouterr().err
    assert err.splitlines() == ["ftcontrol demo: warning (RuntimeWarning): first part second part", "ftcontrol demo: warning: plain"]


def test_a_warning_under_a_progress_bar_starts_its_own_line(capsys):
    tqdm = pytest.importorskip("tqdm")
    with tqdm.tqdm(total=3, desc="runs", file=sys.stderr) as bar, warnings_as_lines("ftcontrol demo"):
        bar.update(1)
        warnings.warn("plain", UserWarning)
        bar.update(2)
    err = capsys.readouterr().err
    before, after = err.split("ftcontrol demo: warning: plain", 1)
    assert "runs" in before and before.endswith("\r")  # the bar was cleared first (as in `ftcontrol demo`)
    assert after.startswith("\n")


def test_the_python_form_is_restored_after_the_block(capsys):
    before = warnings.showwarning
    with pytest.raises(KeyError):
        with warnings_as_lines("ftcontrol x"):
            raise KeyError("boom")
    assert warnings.showwarning is before


def _derivation_warning(path) -> str:
    """The text of the warning the derivation itself raises for this problem (in process)."""
    import ftcontrol
    from symbolic.design.backstepping import SingularityWarning, derive_channels

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        derive_channels(ftcontrol.load_problem(path))
    (text,) = {str(w.message) for w in caught if issubclass(w.category, SingularityWarning)}
    return text


@pytest.mark.parametrize("debug", [False, True])
def test_a_raw_law_warns_in_one_line_unless_debug(debug, tmp_path):
    problem = tmp_path / "raw.toml"
    problem.write_text(RAW)
    argv = [sys.executable, "-m", "ftcontrol", "check", str(problem), "--no-run"] + (["--debug"] if debug else [])
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    lines = [l for l in proc.stderr.splitlines() if "SingularityWarning" in l]
    assert lines, proc.stderr
    if debug:
        assert "backstepping.py" in proc.stderr  # Python's own form: file and line
    else:
        assert lines == [f"ftcontrol check: warning (SingularityWarning): {_derivation_warning(problem)}"]
        assert ".py:" not in proc.stderr and "laws.append" not in proc.stderr
