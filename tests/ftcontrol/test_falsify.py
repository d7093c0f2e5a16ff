"""`ftcontrol falsify`: exact budget, determinism, replay, and search beating random sampling at equal cost."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ftcontrol.falsify import ball_to_cube, cube_to_ball, falsify, random_scores
from symbolic.problem_file import load_problem

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def manipulator():
    return load_problem("manipulator")


def test_cube_ball_maps_are_inverse_and_onto_the_ball():
    rng = np.random.default_rng(0)
    v = rng.uniform(-1, 1, (500, 4))
    y = cube_to_ball(v)
    assert np.all(np.linalg.norm(y, axis=1) <= 1 + 1e-12)
    assert np.allclose(ball_to_cube(y), v)
    face = v.copy()
    face[:, 0] = 1.0  # a face of the cube goes to the sphere
    assert np.allclose(np.linalg.norm(cube_to_ball(face), axis=1), 1.0)


def test_exact_budget_deterministic_and_replayable(manipulator):
    from ftcontrol import simulate

    a = falsify(manipulator, radius=0.5, runs=21, seed=3)
    b = falsify(manipulator, radius=0.5, runs=21, seed=3)
    assert a.evaluations == 21 and a.scores.size == 21
    assert np.array_equal(a.scores, b.scores) and np.array_equal(a.x0, b.x0)
    assert np.linalg.norm(a.x0 - np.asarray(manipulator.simulation.x0)) <= 0.5 + 1e-12
    # the search starts from the Monte Carlo states of the same seed
    mc = random_scores(manipulator, 0.5, 8, 3)
    assert np.array_equal(a.scores[:8], mc["scores"])
    replay = simulate(a.problem)
    assert replay.metrics()["settling_time"] == pytest.approx(a.settling_time, abs=1e-12)


def test_search_beats_monte_carlo_at_equal_cost_on_the_manipulator(manipulator):
    res = falsify(manipulator, radius=0.5, runs=256, seed=0)
    mc = random_scores(manipulator, 0.5, 256, 0)
    assert res.evaluations == 256
    assert res.score >= mc["scores"].max()
    assert not res.counterexample and res.settling_time <= res.bound["value"]


def test_monte_carlo_scores_are_the_batch_results(manipulator):
    from ftcontrol import monte_carlo

    mc = random_scores(manipulator, 0.5, 16, 7)
    table = monte_carlo(manipulator, runs=16, radius=0.5, seed=7)
    assert np.nanmax(table["settling_time"]) == pytest.approx(mc["worst"])


def test_cli_counterexample_exit_1_json_shape_and_replay_file(tmp_path):
    out = tmp_path / "fz"
    r = subprocess.run([sys.executable, "-m", "ftcontrol", "falsify", "manipulator", "--radius", "2", "--runs", "16", "--seed", "1",
                        "--out", str(out), "--format", "json"], capture_output=True, text=True, cwd=ROOT, env=dict(os.environ), timeout=300)
    assert r.returncode == 1, r.stderr
    d = json.loads(r.stdout)
    assert set(d) >= {"worst", "bound", "evaluations", "history"} and d["evaluations"] == 16
    assert set(d["worst"]) >= {"settling_time", "x0", "status", "replay"}
    assert d["worst"]["settling_time"] > d["bound"]["value"] and d["history"][-1]["evaluations"] == 16
    replay = load_problem(d["worst"]["replay"])
    assert list(replay.simulation.x0) == d["worst"]["x0"]
    again = subprocess.run([sys.executable, "-m", "ftcontrol", "falsify", "manipulator", "--runs", "16", "--out", str(out)],
                           capture_output=True, text=True, cwd=ROOT, env=dict(os.environ), timeout=300)
    assert again.returncode == 2 and "--overwrite" in again.stderr
