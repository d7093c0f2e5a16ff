"""The batch tables carry the metrics of `SimulationResult.metrics`: ISE, IAE, ITAE,
overshoot and control TV per run, from the lock-step lanes' window sums (no trajectory
kept), equal to those of an independent `simulate()` of the same x0 to 1e-9 relative.

Also: the batch-side definitions (`window_sums`, `from_window_sums`, `overshoot_lanes`)
against the single-run functions on random arrays, and the CSV's empty fields.
"""
from __future__ import annotations

import csv
import io

import numpy as np
import pytest

import ftcontrol
from ftcontrol.simulation import metrics as M
from ftcontrol.simulation import summaries as S
from ftcontrol.simulation.simd import cpu_flags
from symbolic.codegen.compiler import find_compiler

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}
METRICS = ("ise", "iae", "itae", "overshoot", "control_tv")
SIMD = find_compiler() is not None and "avx2" in cpu_flags()


@pytest.fixture(scope="module")
def problem():
    from ftcontrol.batch.plan import point_problem

    return point_problem(ftcontrol.load_problem("manipulator"), SHORT.items())


def _assert_rows_match_simulate(res, problem, rows, vector_math, **overrides):
    for i in rows:
        over = {k: res[k][i] for k in res.grid_keys}
        one = ftcontrol.simulate(problem, x0=tuple(res["x0"][i]), verify=False, vector_math=vector_math, **over, **overrides)
        m = one.metrics()
        assert res["status"][i] == one.status == "ok"
        for name in METRICS:
            want = np.asarray(m[name], dtype=float)
            assert res[name][i].shape == want.shape, name
            np.testing.assert_allclose(res[name][i], want, rtol=1e-9, atol=0, err_msg=f"run {i}: {name}")
            assert np.all(want > 0), (name, want)  # a real comparison, not 0 == 0


@pytest.mark.parametrize("vector_math", [pytest.param("libmvec", marks=pytest.mark.skipif(not SIMD, reason="needs gcc and AVX2")),
                                         "exact"])
def test_monte_carlo_metrics_equal_simulate_run_by_run(problem, vector_math):
    """libmvec: the SIMD kernel's in-kernel reduction; exact: the scalar lanes + `summarise`."""
    res = ftcontrol.monte_carlo(problem, runs=5, radius=0.8, seed=3, chunk_size=3, vector_math=vector_math)
    _assert_rows_match_simulate(res, problem, range(5), vector_math)
    assert res["control_tv"].shape == (5, len(problem.plant.inputs)) and res["ise"].shape == (5, len(problem.plant.channels))


def test_sweep_metrics_equal_simulate(problem):
    res = ftcontrol.sweep(problem, {"trigger.eta": [0.1, 0.3]})
    _assert_rows_match_simulate(res, problem, range(2), "libmvec" if SIMD else "exact")
    rows = res.summary()
    for r, p in zip(rows, (0, 1)):
        assert r["iae_max"] == pytest.approx(float(np.max(res["iae"][res["point"] == p])), rel=1e-15)


def test_faulty_rows_have_no_metrics_and_empty_csv_fields(problem):
    res = ftcontrol.monte_carlo(problem, runs=8, radius=0.6, seed=5, chunk_size=3, **{"simulation.divergence_bound": 6.0})
    bad, ok = res["status"] != "ok", res["status"] == "ok"
    assert bad.any() and ok.any()
    for name in METRICS:
        assert np.isnan(res[name][bad]).all() and np.isfinite(res[name][ok]).all(), name
    table = list(csv.DictReader(io.StringIO(res.to_csv())))
    assert len(table) == 8
    for row, faulty in zip(table, bad):
        assert (row["fault_time"] == "") == (not faulty), row["fault_time"]  # no fault: empty, not "nan"
        assert (row["ise[two-link-manipulator:q1]"] == "") == faulty
        assert "nan" not in row.values()
        if faulty:
            assert float(row["fault_time"]) > 0
    assert "control_tv[tau1]" in table[0]


def test_batch_definitions_equal_single_run_functions():
    """`window_sums` + `from_window_sums` and `overshoot_lanes` on random runs give what
    `ise`, `iae`, `itae`, `control_tv`, `overshoot` give for each run alone."""
    rng = np.random.default_rng(0)
    N, B, m, nu, dt, first = 400, 3, 2, 3, 1e-3, 150
    e1 = np.cumsum(rng.standard_normal((N, B, m)), axis=0) * 0.01 + rng.uniform(-1, 1, (B, m))
    u = rng.standard_normal((N, B, nu))
    time = np.arange(N) * dt
    window = time >= first * dt - 1e-12
    sums = {"sum_sq_after": np.einsum("nbm,nbm->bm", e1[first:], e1[first:]), **S.window_sums(e1, u, first)}
    got = S.from_window_sums(sums, first, N, dt)
    shoot = M.overshoot_lanes(e1)
    for b in range(B):
        run_e, run_u = e1[:, b].T, u[:, b].T
        np.testing.assert_allclose(got["ise"][b], M.ise(time, run_e, window), rtol=1e-12)
        np.testing.assert_allclose(got["iae"][b], M.iae(time, run_e, window), rtol=1e-12)
        np.testing.assert_allclose(got["itae"][b], M.itae(time, run_e, window), rtol=1e-12)
        np.testing.assert_allclose(got["control_tv"][b], M.control_tv(run_u, dt, window), rtol=1e-12)
        np.testing.assert_array_equal(shoot[b], M.overshoot(run_e))
    short = S.from_window_sums({k: v[:, :1] for k, v in sums.items()}, N - 1, N, dt)  # a one-tick window
    assert all(np.isnan(v).all() for v in short.values())


def test_overshoot_by_hand():
    # starts above (e > 0), crosses at tick 2, goes 0.3 past, comes back; channel 2 never crosses; 3 starts on it
    e = np.array([[0.5, 0.2, -0.1, -0.3, 0.1, -0.2], [0.5, 0.4, 0.3, 0.2, 0.1, 0.05], [0.0, -1.0, 1.0, -1.0, 0.0, 0.0]])
    assert M.overshoot(e) == [0.3, 0.0, 0.0]
    np.testing.assert_array_equal(M.overshoot_lanes(e.T), [0.3, 0.0, 0.0])


def test_a_late_pass_through_the_band_is_not_settled():
    """The run found by `ftcontrol montecarlo manipulator --radius 20` (seed 0, run 38):
    |e1| enters the band at 9.998 s of the 10 s horizon and leaves it again. It counted
    as settled at 9.998 s (rms after 3 s 7.7 rad); now it is not, in the batch and in
    simulate() alike, and a 20 s run shows it was a pass through the band."""
    problem = ftcontrol.load_problem("manipulator")
    from ftcontrol.batch.plan import initial_states

    x0 = tuple(initial_states(problem.simulation.x0, 20.0, 0, 38, 39)[0])
    one = ftcontrol.simulate(problem, x0=x0, verify=False)
    e = np.abs(one.e1).max(axis=0)
    inside = np.flatnonzero(e >= problem.simulation.settle_band)
    assert inside[-1] + 1 == 9998 and one.status == "ok"  # the last exit: 2 ticks before the end
    assert one.metrics()["settling_time"] is None
    res = ftcontrol.monte_carlo(problem, runs=1, radius=0.0, **{"simulation.x0": list(x0)})
    assert np.isnan(res["settling_time"][0]) and res.summary()[0]["settled"] == 0
    longer = ftcontrol.simulate(problem, x0=x0, verify=False, duration=12.0)
    assert np.abs(longer.e1[:, longer.time > 10.0]).max() > 0.1  # it left the band again
