"""The cases of issue 12 as whole commands: verdict, exit code, --strict writes nothing."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "example.toml"


def run(*args):
    return subprocess.run([sys.executable, "-m", "ftcontrol", *args], capture_output=True, text=True, cwd=ROOT, env=dict(os.environ), timeout=300)


def verdict(*args):
    r = run("check", *args, "--format", "json")
    assert r.returncode in (0, 1), r.stderr
    d = json.loads(r.stdout)
    assert d["ok"] == (d["verdict"] != "failed") and r.returncode == (0 if d["ok"] else 1)
    return d


def tuned(tmp_path, budget: str) -> Path:
    text = EXAMPLE.read_text()
    k = {"0.001": 4383.009838063251, "0.5": 8.766019676126502}[budget]  # the closed-form gains of `tune --settling-time`
    text = re.sub(r"^k1 = .*$", f"k1 = {k}", text, flags=re.M)
    text = re.sub(r"^k2 = .*$", f"k2 = {k}", text, flags=re.M)
    path = tmp_path / f"tuned-{budget}.toml"
    path.write_text(text)
    return path


def test_shipped_examples_and_paper_problems_are_not_refused():
    # in-process (the same calls as `ftcontrol check`), to spare five interpreter start-ups
    from ftcontrol.loop_evidence import loop_evidence
    from symbolic.problem.file import load_problem
    from verification import check

    for name in ["manipulator", "quadrotor", *map(str, sorted((ROOT / "examples").glob("*.toml")))]:
        problem = load_problem(name)
        rep = check(problem, sampled=loop_evidence(problem))
        assert rep.verdict in ("certified", "conditional"), (name, [f.id for f in rep.failures])
        assert not any(f.status == "fail" for f in rep.findings)
        assert {f.id for f in rep.findings} >= {"S2.run", "G1" if all(g.is_number for ch in problem.plant.channels for g in ch.g) else "G0"}


def test_1ms_tuned_gains_fail_and_strict_writes_nothing(tmp_path):
    path = tuned(tmp_path, "0.001")
    d = verdict(str(path))
    failed = {f["id"] for f in d["findings"] if f["status"] == "fail"}
    assert d["verdict"] == "failed" and {"S2.step[example].e1", "S2.run"} <= failed
    out = tmp_path / "never"
    r = run("simulate", str(path), "--strict", "--out", str(out))
    assert r.returncode == 1 and "--strict" in r.stderr and not out.exists()
    assert verdict(str(tuned(tmp_path, "0.5")))["verdict"] == "conditional"  # only the estimated disturbance is assumed


def test_cos_gain_fails_naming_the_field_and_point(tmp_path):
    path = tmp_path / "cos.toml"
    path.write_text(EXAMPLE.read_text().replace('g = ["1", "1", "2 + sin(x2)"]', 'g = ["1", "cos(x1)", "2 + sin(x2)"]'))
    r = run("check", str(path), "--failures-only")
    assert r.returncode == 1 and "plant.g[1] = cos(x1) vanishes at x1 = 1.5708" in " ".join(r.stdout.split())
    assert max(map(len, r.stdout.splitlines())) <= 100
