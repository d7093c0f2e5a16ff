"""`ftcontrol check` / `ftcontrol tune` as whole processes: exit codes, JSON shape, speed."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "example.toml"


def run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "ftcontrol", *args], capture_output=True, text=True, cwd=ROOT, env={**os.environ, **(env or {})}, timeout=120)


def test_check_example_ok_json_shape():
    r = run("check", str(EXAMPLE), "--format", "json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["ok"] is True and d["mode"] == "corrected" and d["verdict"] in ("certified", "conditional")
    assert all(set(f) == {"id", "status", "value", "requirement", "margin", "equation", "kind", "message"} for f in d["findings"])
    assert {"T_L1", "T_star", "T_phi", "phi", "T_obs", "T_obs_status"} <= set(d["bounds"])
    assert d["bounds"]["T_obs"] is None and d["bounds"]["T_obs_status"] == "uncertified"


def test_quadrotor_paper_mode_fails_with_exit_1_and_ignore():
    assert run("check", "quadrotor", "--mode", "paper").returncode == 1
    assert run("check", "quadrotor", "--mode", "paper", "--ignore", "D3").returncode == 0
    r = run("check", "quadrotor", "--compare", "--format", "markdown")
    assert r.returncode == 0 and "| D3.39 | warn | -0.5 | fail | -0.5 |" in r.stdout


def test_budget_exceeded_exit_1():
    assert run("check", str(EXAMPLE), "--settling-time", "0.1").returncode == 1


def test_bad_input_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(EXAMPLE.read_text().replace("k1 = 5.0", 'k1 = "five"'))
    r = run("check", str(bad))
    assert r.returncode == 2 and "controller.k1" in r.stderr and "Traceback" not in r.stderr
    assert run("check", str(EXAMPLE), "--mode", "nonsense").returncode == 2
    assert run("check", str(tmp_path / "missing.toml")).returncode == 2


def test_no_colour_when_piped():
    r = run("check", str(EXAMPLE))
    assert r.returncode == 0 and "\033[" not in r.stdout


def test_check_is_fast_and_imports_little():
    t0 = time.perf_counter()
    r = run("check", str(EXAMPLE), "--no-run")
    elapsed = time.perf_counter() - t0
    assert r.returncode == 0
    assert elapsed < 15.0  # a hang guard: 0.84 s CPU measured; a loaded shared machine took 5 s of wall time
    # The analytic checker itself is numbers-only. Loading the file already uses CasADi
    # (the set-up check evaluates the reference over the horizon with a compiled
    # expression), so CasADi is made unimportable after the load: a checker that
    # imported it would raise here. SciPy and Matplotlib are never loaded.
    code = ("import sys; from symbolic.problem.file import load_problem; p = load_problem(%r); "
            "sys.modules['casadi'] = None; from verification import check; check(p); "
            "print(sorted(m for m in ('scipy','matplotlib') if m in sys.modules))") % str(EXAMPLE)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
    code = "import sys; from ftcontrol.cli import main; main(['check', %r]); print(sorted(m for m in ('scipy','matplotlib') if m in sys.modules))" % str(EXAMPLE)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT).stdout
    assert out.strip().splitlines()[-1] == "[]"


def test_tune_writes_a_file_that_passes_check(tmp_path):
    out = tmp_path / "tuned.toml"
    r = run("tune", str(EXAMPLE), "--settling-time", "0.5", "--out", str(out))
    assert r.returncode == 0, r.stderr + r.stdout
    r2 = run("check", str(out), "--settling-time", "0.5", "--format", "json")
    assert r2.returncode == 0, r2.stdout
    assert json.loads(r2.stdout)["bounds"]["T_star"] <= 0.5
