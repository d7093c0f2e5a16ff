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
from symbolic.problem.file import load_problem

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


def falsify_cli(*args):
    return subprocess.run([sys.executable, "-m", "ftcontrol", "falsify", *args], capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ), timeout=300)


def test_cli_counterexample_exit_1_json_shape_and_replay_file(tmp_path):
    # the quadrotor from a start 0.5 away: finite for 10 s but never settling (pz climbs)
    out = tmp_path / "fq"
    r = falsify_cli("quadrotor", "--radius", "0.5", "--runs", "16", "--out", str(out), "--format", "json")
    assert r.returncode == 1, r.stderr
    d = json.loads(r.stdout)
    assert set(d) >= {"worst", "bound", "evaluations", "history"} and d["evaluations"] == 16
    assert set(d["worst"]) >= {"settling_time", "x0", "status", "replay"}
    assert d["counterexample"] and d["worst"]["settling_time"] is None and d["history"][-1]["evaluations"] == 16
    replay = load_problem(d["worst"]["replay"])
    assert list(replay.simulation.x0) == d["worst"]["x0"]


def test_bound_counts_from_the_limit_release_as_in_check(tmp_path):
    # manipulator, radius 2, seed 1: settles at 2.235 s > T* = 1.087 s, but the input limit is active
    # until 1.86 s; check's S3 says the bound counts from the release, so this is no counterexample
    from ftcontrol import check, simulate

    out = tmp_path / "fz"
    r = falsify_cli("manipulator", "--radius", "2", "--runs", "16", "--seed", "1", "--out", str(out), "--format", "json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    t, b = d["worst"]["settling_time"], d["bound"]
    assert not d["counterexample"] and b["value"] < t <= b["value"] + b["limit_active_until"]
    replay = load_problem(d["worst"]["replay"])
    res = simulate(replay, verify=False)  # independent: the last tick at the box limit
    lim = np.asarray(replay.simulation.saturation, dtype=float).reshape(-1, 1)
    at = np.flatnonzero(np.any(np.abs(res.inputs) >= lim * (1 - 1e-9), axis=0))
    assert at[0] == 0 and b["limit_active_until"] == pytest.approx((at[-1] + 1) * res.sample_time)
    assert f"t = {b['limit_active_until']:.6g} s" in check(replay)["S3"].message
    text = falsify_cli("manipulator", "--radius", "2", "--runs", "16", "--seed", "1")
    assert text.returncode == 0 and "beyond the bound measured from t = 0; the input limit was active until" in text.stdout
    again = subprocess.run([sys.executable, "-m", "ftcontrol", "falsify", "manipulator", "--runs", "16", "--out", str(out)],
                           capture_output=True, text=True, cwd=ROOT, env=dict(os.environ), timeout=300)
    assert again.returncode == 2 and "--overwrite" in again.stderr


def test_thrust_tilt_limit_release_counts_as_for_a_box_limit():
    # Review finding: the release shift (bound counted from the release of an input limit active
    # at t = 0) was applied only to box limits; the quadrotor's thrust-tilt limit got none and
    # check's S3 said its activity was "not determined".
    import ftcontrol
    from ftcontrol.simulation import build_loop, simulate

    quad = load_problem("quadrotor")
    assert quad.simulation.saturation_kind == "thrust-tilt" and quad.simulation.delay == 0
    r = falsify(quad, radius=0.1, runs=16, seed=0)
    release = r.bound["limit_active_until"]
    assert r.status == "ok" and release is not None and not r.counterexample
    # Independent of the boundary rule: at a tick where every channel transmits (no delay) the
    # applied force is the saturated image of the unsaturated command input_map(x, u*); the limit
    # acts there exactly when the two differ. It acts at t = 0 and last just before the release.
    res = simulate(r.problem, verify=False)
    model = build_loop(r.problem)
    ev = np.flatnonzero(res.events.all(axis=0))
    cmd = np.column_stack([np.asarray(model.input_map(t, x, v), dtype=float).ravel()
                           for t, x, v in zip(res.time[ev], res.states[:, ev].T, res.u_star[:, ev].T)])
    differs = np.linalg.norm(res.inputs[:, ev] - cmd, axis=0) > 1e-9 * np.maximum(1.0, np.linalg.norm(cmd, axis=0))
    assert ev[0] == 0 and differs[0]
    last = ev[differs][-1] * res.sample_time
    assert last < release <= res.time[ev[np.flatnonzero(ev > ev[differs][-1])[0]]] + 1e-12  # released before the next event
    s3 = ftcontrol.check(r.problem)["S3"]
    assert s3.status == "conditional" and f"t = {release:.6g} s" in s3.message
