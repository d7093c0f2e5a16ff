"""``ftcontrol simulate`` end to end (in-process, through `ftcontrol.cli.main`)."""
from __future__ import annotations

import json

import pytest

from ftcontrol.cli import main

DI = """
[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[simulation]
duration = 1.0
x0 = [-1.5, 0.0]
disturbance = "0.5*sin(3*t)"
"""


@pytest.fixture
def problem_file(tmp_path):
    path = tmp_path / "di.toml"
    path.write_text(DI)
    return path


def test_json_output_has_the_metrics_keys(problem_file, capsys):
    assert main(["simulate", str(problem_file), "--format", "json", "--controller", "ft-cont"]) == 0
    out = capsys.readouterr()
    metrics = json.loads(out.out)["metrics"]
    assert metrics["events"] == metrics["samples"] == 1000 and metrics["status"] == "ok"
    for key in ("events_per_channel", "update_reduction", "settling_time", "rms_error", "rms_error_after", "peak_input",
                "energy", "mean_inter_event", "min_inter_event", "inter_event_histogram", "observer_convergence_time"):
        assert key in metrics
    assert out.err.startswith("verification: ")


def test_out_dir_and_plot(problem_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", str(problem_file), "--out", str(out), "--plot"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["result.json", "result.npz", "result.png"]
    assert "events" in capsys.readouterr().out


def test_unknown_controller_exit_2(problem_file, capsys):
    assert main(["simulate", str(problem_file), "--controller", "pid"]) == 2
    assert "allowed: proposed, ft-cont, finite-time, set-ft, smc-do" in capsys.readouterr().err


def test_strict_refuses_a_failing_problem(tmp_path, capsys):
    # k2 = -1 violates the necessary condition C2 (k_i2 > 0)
    path = tmp_path / "bad.toml"
    path.write_text(DI + "[controller]\nk2 = -1.0\n")
    assert main(["simulate", str(path), "--strict"]) == 1
    err = capsys.readouterr().err
    assert "verification: FAILED" in err and "--strict" in err


def test_diverged_run_exit_1(tmp_path, capsys):
    path = tmp_path / "boom.toml"
    path.write_text(DI.replace('"0.5*sin(3*t)"', '"1000*t"') + "saturation = 1.0\ndivergence_bound = 50.0\n")
    assert main(["simulate", str(path)]) == 1
    assert "diverged" in capsys.readouterr().err


def test_a_time_not_reached_names_the_horizon_not_never(problem_file, capsys):
    # Review finding: observer_convergence_time printed "never" beside status ok. With the
    # time-varying D = 0.5 sin(3t) the FTDO error is ultimately bounded, not convergent
    # (errata B7): within the 1 s horizon the 5 % band is not held to the end.
    from ftcontrol.simulation import simulate
    from symbolic.problem.file import load_problem

    res = simulate(load_problem(problem_file))
    assert res.status == "ok" and res.metrics()["observer_convergence_time"] is None
    err = abs(res.dhat - res.disturbance)[0]
    assert err[-1] > 0.05 * abs(res.disturbance).max()  # outside the band at the end: really not reached
    assert main(["simulate", str(problem_file)]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("observer_convergence_time"))
    assert "not reached within the horizon 1 s" in line and "errata B7" in line
    assert "never" not in out
