"""Monte Carlo: per-run rows against independent `simulate()` runs, determinism,
divergence, output-directory safety, resume, bad input, the CLI.

Runs are short (1 s of the manipulator, 1000 ticks) to keep the suite fast; the
compiled loops are cached on disk by content hash, so each compiles once.
"""
from __future__ import annotations

import hashlib
import json
import os
import time

import numpy as np
import pytest

import ftcontrol
from ftcontrol.cli import main
from ftcontrol.batch.plan import initial_states
from symbolic.errors import InputError

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}


@pytest.fixture(scope="module")
def problem():
    from ftcontrol.batch.plan import point_problem

    return point_problem(ftcontrol.load_problem("manipulator"), SHORT.items())


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_rows_match_independent_simulate_runs(problem):
    """Each row's settling time, events, RMS and status equal those of `simulate()` from its x0
    (the full-record path: Engine.run + ftcontrol.simulation.metrics), run by run."""
    res = ftcontrol.monte_carlo(problem, runs=5, radius=0.8, seed=3, chunk_size=3)
    assert len(res) == 5 and list(res["run"]) == [0, 1, 2, 3, 4]
    for i in range(5):
        one = ftcontrol.simulate(problem, x0=tuple(res["x0"][i]), verify=False)
        m = one.metrics()
        assert res["status"][i] == one.status
        assert res["events"][i] == m["events"]
        if m["settling_time"] is None:
            assert np.isnan(res["settling_time"][i])
        else:
            assert res["settling_time"][i] == pytest.approx(m["settling_time"], abs=1e-12)
        np.testing.assert_allclose(res["rms_after"][i], m["rms_error_after"], rtol=1e-12)


def test_initial_states_are_in_the_ball_and_keyed_by_run():
    x = initial_states([1.0, 2.0, 3.0], 0.5, seed=7, start=0, stop=400)
    r = np.linalg.norm(x - [1.0, 2.0, 3.0], axis=1)
    assert r.max() <= 0.5 and r.max() > 0.45  # uniform in the ball: the shell near R is populated
    # run i does not depend on where its chunk starts
    np.testing.assert_array_equal(initial_states([1.0, 2.0, 3.0], 0.5, 7, 250, 260), x[250:260])
    assert np.mean(r**3 <= 0.5**3 / 2) == pytest.approx(0.5, abs=0.08)  # half the volume inside R / 2**(1/3)


def test_same_seed_one_or_two_workers_byte_identical(problem, tmp_path):
    a = ftcontrol.monte_carlo(problem, runs=6, radius=0.5, seed=11, workers=1, chunk_size=2, out=tmp_path / "a")
    b = ftcontrol.monte_carlo(problem, runs=6, radius=0.5, seed=11, workers=2, chunk_size=2, out=tmp_path / "b")
    assert sha(tmp_path / "a" / "results.npz") == sha(tmp_path / "b" / "results.npz")
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    # another chunking gives the same rows (only the chunk column differs)
    c = ftcontrol.monte_carlo(problem, runs=6, radius=0.5, seed=11, chunk_size=4)
    for name in ("run", "x0", "settling_time", "rms_after", "events", "status"):
        np.testing.assert_array_equal(c[name], a[name])
    assert a.complete and b.complete


def test_diverging_runs_are_recorded_and_the_batch_goes_on(problem):
    # Peak |x| over these 8 runs ranges over 5.3 .. 6.7 (transient velocities): a bound of 6 splits them.
    res = ftcontrol.monte_carlo(problem, runs=8, radius=0.6, seed=5, chunk_size=3, **{"simulation.divergence_bound": 6.0})
    st = list(res["status"])
    assert "diverged" in st and "ok" in st and len(st) == 8
    for i in np.flatnonzero(res["status"] == "diverged")[:2]:
        one = ftcontrol.simulate(problem, x0=tuple(res["x0"][i]), divergence_bound=6.0, verify=False)
        assert one.status == "diverged"
        assert res["fault_time"][i] == pytest.approx(one.status_time, abs=1e-12)
        assert np.isnan(res["settling_time"][i])


def test_output_directory_is_never_shared_by_accident(problem, tmp_path):
    out = tmp_path / "mc"
    ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out)
    with pytest.raises(InputError, match="already holds this batch; pass resume=True"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out)
    with pytest.raises(InputError, match="holds another batch"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=2, out=out, resume=True)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and has no manifest.json"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, out=foreign)
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]


def test_resume_reruns_only_missing_chunks(problem, tmp_path):
    out = tmp_path / "mc"
    ftcontrol.monte_carlo(problem, runs=6, radius=0.5, seed=2, chunk_size=2, out=out)
    before = sha(out / "results.npz")
    chunks = sorted((out / "chunks").iterdir())
    stamps = {p.name: p.stat().st_mtime_ns for p in chunks}
    chunks[1].unlink()
    (out / "results.npz").unlink()
    time.sleep(0.01)
    ftcontrol.monte_carlo(problem, runs=6, radius=0.5, seed=2, chunk_size=2, out=out, resume=True)
    after = {p.name: p.stat().st_mtime_ns for p in sorted((out / "chunks").iterdir())}
    assert after[chunks[0].name] == stamps[chunks[0].name] and after[chunks[2].name] == stamps[chunks[2].name]
    assert after[chunks[1].name] != stamps[chunks[1].name]
    assert sha(out / "results.npz") == before
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"] == {"done": 3, "failed": 0, "missing": 0}
    with np.load(out / "results.npz", allow_pickle=False) as data:  # no pickle needed to read it
        assert data["run"].tolist() == list(range(6))


@pytest.mark.parametrize("kwargs, field", [
    ({"runs": 0}, "runs"), ({"radius": -1.0}, "radius"), ({"radius": float("nan")}, "radius"),
    ({"seed": -3}, "seed"), ({"chunk_size": 0}, "chunk_size"), ({"controller": "nope"}, "controller"),
])
def test_bad_arguments_name_the_field(problem, kwargs, field):
    args = {"runs": 2, "radius": 0.1, **kwargs}
    with pytest.raises(InputError, match=field):
        ftcontrol.monte_carlo(problem, **args)


def test_unreachable_scheduler_is_a_clear_error_within_seconds(problem, tmp_path):
    pytest.importorskip("distributed")
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="cannot reach a Dask scheduler at 'tcp://127.0.0.1:9'"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, scheduler="tcp://127.0.0.1:9", out=tmp_path / "x")
    assert time.perf_counter() - t0 < 8.0
    assert not (tmp_path / "x").exists()  # nothing written before the connection


def test_cli_montecarlo_writes_table_summary_and_plots(tmp_path, capsys):
    toml = tmp_path / "p.toml"
    from symbolic.problem.file import write_problem
    from ftcontrol.batch.plan import point_problem

    write_problem(toml, point_problem(ftcontrol.load_problem("manipulator"), SHORT.items()))
    out = tmp_path / "mc"
    assert main(["montecarlo", str(toml), "--runs", "3", "--radius", "0.3", "--out", str(out), "--no-progress"]) == 0
    assert "| point | runs | ok |" in capsys.readouterr().out
    for name in ("results.npz", "results.csv", "summary.md", "summary.png", "summary.pdf", "manifest.json"):
        assert (out / name).stat().st_size > 0
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith("point,run,x0[q1]") and "settling_time" in header
    assert main(["montecarlo", str(toml), "--runs", "3", "--radius", "0.3", "--out", str(out), "--no-progress"]) == 2
    assert "--resume" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:  # argparse refuses it, naming the option, before any work
        main(["montecarlo", str(toml), "--runs", "3", "--radius", "-1", "--out", str(tmp_path / "z"), "--no-progress"])
    assert usage.value.code == 2 and "argument --radius: must be >= 0, got -1" in capsys.readouterr().err
