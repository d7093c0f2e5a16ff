"""`ftcontrol tune` for the loop that runs: refuse what the sampled loop cannot do, keep the user's file."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "example.toml"


def run(*args):
    return subprocess.run([sys.executable, "-m", "ftcontrol", "tune", *args], capture_output=True, text=True, cwd=ROOT, env=dict(os.environ), timeout=600)


def test_1ms_budget_refused_nothing_written_and_the_named_budget_is_accepted(tmp_path):
    from ftcontrol.tuning import evaluate
    from symbolic.problem.file import load_problem

    out = tmp_path / "fast.toml"
    r = run(str(EXAMPLE), "--settling-time", "0.001", "--out", str(out))
    assert r.returncode == 1 and not out.exists(), r.stdout + r.stderr
    assert "# refused: S2.step[example].e1" in r.stdout and "nothing written" in r.stdout
    T = float(re.search(r"smallest budget accepted at sample_time 0.001 s is ([0-9.e+-]+) s", r.stdout).group(1))
    assert 0.001 < T < 1.0
    lt = evaluate(load_problem(str(EXAMPLE)), T)
    assert lt.accepted and lt.nominal_settling <= T and lt.falsify_worst <= T


def test_out_keeps_comments_and_never_overwrites(tmp_path):
    out = tmp_path / "tuned.toml"
    r = run(str(EXAMPLE), "--settling-time", "0.5", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text()
    assert "# scalar or a list of n" in text and "# chain order" in text and "8.766019676126" in text
    again = run(str(EXAMPLE), "--settling-time", "0.5", "--out", str(out))
    assert again.returncode == 2 and "--overwrite" in again.stderr and out.read_text() == text
    assert run(str(EXAMPLE), "--settling-time", "0.6", "--out", str(out), "--overwrite").returncode == 0
