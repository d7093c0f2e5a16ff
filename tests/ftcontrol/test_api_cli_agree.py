"""`ftcontrol.check(problem)` and ``ftcontrol check FILE`` judge the same loop and give the same verdict."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "example.toml"


def coarse(tmp_path) -> Path:
    """The example at sample_time = 0.2 s: its compiled nominal loop diverges."""
    text = EXAMPLE.read_text()
    assert "sample_time = 0.001" in text
    path = tmp_path / "dt02.toml"
    path.write_text(text.replace("sample_time = 0.001", "sample_time = 0.2"))
    return path


@pytest.mark.parametrize("which", ["example", "coarse"])
def test_api_and_cli_verdicts_agree(tmp_path, which):
    import ftcontrol

    path = EXAMPLE if which == "example" else coarse(tmp_path)
    r = subprocess.run([sys.executable, "-m", "ftcontrol", "check", str(path), "--format", "json"], capture_output=True, text=True,
                       cwd=ROOT, env=dict(os.environ), timeout=300)
    assert r.returncode in (0, 1), r.stderr
    cli = json.loads(r.stdout)
    rep = ftcontrol.check(ftcontrol.load_problem(str(path)))
    assert rep.verdict == cli["verdict"] and r.returncode == (0 if rep.ok else 1)
    assert {f.id: f.status for f in rep.findings} == {f["id"]: f["status"] for f in cli["findings"]}
    if which == "coarse":  # the loop that runs diverges: both say so
        assert rep.verdict == "failed" and rep["S2.run"].status == "fail"
    else:
        assert rep.verdict != "failed" and rep["S2.run"].status == "pass"


def test_run_false_says_so_and_never_certifies():
    import ftcontrol

    rep = ftcontrol.check(ftcontrol.load_problem(str(EXAMPLE)), run=False)
    row = rep["S2.run"]
    assert row.status == "conditional" and "not run" in row.message and rep.verdict != "certified"


def test_nominal_run_that_never_settles_fails():
    # the quadrotor from the start `falsify quadrotor --runs 16 --radius 0.5` finds (seed 0):
    # finite for its whole 10 s horizon, but pz climbs and the loop never reaches the band
    import dataclasses

    import ftcontrol

    base = ftcontrol.load_problem("quadrotor")
    x0 = (2.0834, -0.198082, -0.362239, 0.0967359, 1.13402, -0.0360463)
    problem = base.replace(simulation=dataclasses.replace(base.simulation, x0=x0))
    res = ftcontrol.simulate(problem, verify=False)
    assert res.status == "ok" and res.metrics()["settling_time"] is None  # independent of the check: never settles
    rep = ftcontrol.check(problem)
    row = rep["S2.run"]
    assert row.status == "fail" and rep.verdict == "failed" and not rep.ok
    assert "does not settle" in row.message and "10 s" in row.message and row.value > problem.simulation.settle_band
    assert ftcontrol.check(base).verdict != "failed"  # its own x0 settles


def test_simulate_reports_the_verdict_check_gives_for_that_loop(tmp_path, capsys):
    # Review finding: simulate() used the numbers-only check (no S2.run), so on this start,
    # whose loop never settles, it said 'conditional' while `ftcontrol check` said failed.
    import dataclasses

    import ftcontrol
    from ftcontrol.checking import verdict_line
    from ftcontrol.cli import main

    base = ftcontrol.load_problem("quadrotor")
    x0 = (2.0834, -0.198082, -0.362239, 0.0967359, 1.13402, -0.0360463)
    problem = base.replace(simulation=dataclasses.replace(base.simulation, x0=x0))
    rep = ftcontrol.check(problem)
    assert rep.verdict == "failed" and "S2.run" in {f.id for f in rep.failures}
    res = ftcontrol.simulate(problem)
    assert res.info["verification"] == verdict_line(rep) == "verification: FAILED " + ", ".join(f.id for f in rep.failures)
    # an override is the loop that runs, too: the shipped x0 through simulate(x0=...) is judged as check judges it
    moved = ftcontrol.simulate(base, x0=x0, record=10)  # a thinned record: check makes its own nominal run
    assert moved.info["verification"] == res.info["verification"]
    assert ftcontrol.simulate(base).info["verification"] == verdict_line(ftcontrol.check(base))
    # and `ftcontrol simulate` prints the same line
    from symbolic.problem.file import write_problem

    path = write_problem(tmp_path / "start.toml", problem)
    capsys.readouterr()
    assert main(["simulate", str(path), "--format", "json"]) == 0  # it runs; the verdict is reported, not enforced
    assert capsys.readouterr().err.splitlines()[0] == res.info["verification"]


def test_a_late_entry_into_the_band_is_said_as_late_not_as_outside():
    # Horizon cut so that the example enters the band in the last 2 % of it: inside the
    # band at the end, but too late for the settling rule, so S2.run fails; its message
    # must not claim the final error is outside the band.
    import dataclasses

    import ftcontrol

    base = ftcontrol.load_problem(str(EXAMPLE))
    ts = ftcontrol.simulate(base, verify=False).metrics()["settling_time"]
    assert ts is not None
    dt = base.simulation.sample_time
    cut = base.replace(simulation=dataclasses.replace(base.simulation, duration=round(ts / 0.98 / dt) * dt))
    res = ftcontrol.simulate(cut, verify=False)
    final = float(abs(res.e1[..., -1]).max())
    assert res.status == "ok" and res.metrics()["settling_time"] is None and final < cut.simulation.settle_band
    row = ftcontrol.check(cut)["S2.run"]
    assert row.status == "fail" and "inside the settle band" in row.message and "outside" not in row.message


def test_simulate_does_not_say_outside_for_a_late_entry(tmp_path):
    # the CLI's words for a missing settling time, on the cut horizon of the test above
    import dataclasses
    import subprocess
    import sys

    import ftcontrol

    base = ftcontrol.load_problem(str(EXAMPLE))
    ts = ftcontrol.simulate(base, verify=False).metrics()["settling_time"]
    dt = base.simulation.sample_time
    duration = round(ts / 0.98 / dt) * dt
    cut = base.replace(simulation=dataclasses.replace(base.simulation, duration=duration))
    res = ftcontrol.simulate(cut, verify=False)
    assert res.metrics()["settling_time"] is None and float(abs(res.e1[..., -1]).max()) < cut.simulation.settle_band
    src = EXAMPLE.read_text()
    path = tmp_path / "cut.toml"
    path.write_text(src.replace("[simulation]", f"[simulation]\nduration = {duration!r}", 1).replace("\nduration = 10.0", "\n# duration", 1))
    done = subprocess.run([sys.executable, "-m", "ftcontrol", "simulate", str(path)], capture_output=True, text=True)
    line = next(l for l in done.stdout.splitlines() if l.lstrip().startswith("settling_time"))
    assert "not reached" in line and "outside" not in line
