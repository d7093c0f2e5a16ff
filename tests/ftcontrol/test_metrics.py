"""Metrics against hand computations on small arrays."""
from __future__ import annotations

import numpy as np
import pytest

from ftcontrol.simulation import metrics as M
from ftcontrol.simulation.summaries import rms_from_sums


def test_event_counts_union_and_per_channel():
    ev = np.array([[1, 0, 1, 0, 0], [1, 1, 0, 0, 1]])
    assert M.event_counts(ev) == (4, [2, 3])
    assert M.update_reduction(4, 5) == pytest.approx(20.0)


def test_settling_time_is_the_last_exit_from_the_band():
    t = np.arange(6) * 0.1
    e1 = np.array([[1.0, 0.001, 0.5, 0.001, 0.001, 0.001], [0.0, 0.0, 0.0, 0.02, 0.0, 0.0]])
    assert M.settling_time(t, e1, 0.01) == pytest.approx(0.4)  # channel 2 leaves at t=0.3
    assert M.settling_time(t, e1[:, :4], 0.01) is None  # still outside at the end
    assert M.settling_time(t, np.zeros((1, 6)), 0.01) == 0.0


def test_rms_whole_and_after():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    e = np.array([[3.0, 4.0, 0.0, 1.0, 1.0]])
    assert M.rms(e) == [pytest.approx(np.sqrt(27 / 5))]
    assert M.rms(e, t >= 3.0) == [pytest.approx(1.0)]
    assert M.rms(e, t >= 9.0) == [None]


def test_energy_of_a_held_input_is_exact():
    # u = (3, 4) held for 10 samples of 0.1 s: ||u||^2 = 25, E = 25 * 1 s
    u = np.tile([[3.0], [4.0]], (1, 10))
    assert M.energy(u, 0.1) == pytest.approx(25.0)


def test_inter_event_times_are_sample_multiples_and_histogram_counts_them():
    ev = np.zeros((2, 20))
    ev[0, [0, 3, 10]] = 1
    ev[1, [3, 12]] = 1
    iv = M.inter_event_times(ev, 1e-3)
    np.testing.assert_allclose(iv, [3e-3, 7e-3, 2e-3])
    h = M.inter_event_histogram(iv, 1e-3)
    assert sum(h["counts"]) == 3 and h["bin_edges"][0] == pytest.approx(1.5e-3)


def test_observer_convergence_time():
    t = np.arange(5) * 1.0
    D = np.ones((1, 5))
    dhat = np.array([[0.0, 0.5, 0.99, 1.2, 1.01]])
    # 5 % band: |err| <= 0.05 from t = 4 only (t = 3 has 0.2)
    assert M.observer_convergence_time(t, dhat, D) == pytest.approx(4.0)
    assert M.observer_convergence_time(t, dhat, D, band=0.25) == pytest.approx(2.0)


# ---------------------------------------------------------------- ISE, IAE, ITAE, overshoot, control TV
def test_integral_errors_of_an_exponential_match_closed_forms():
    # e1 = e^{-t} on [0, T]: ISE = (1 - e^{-2T})/2, IAE = 1 - e^{-T}, ITAE = 1 - (1 + T) e^{-T};
    # the trapezoidal rule is O(dt^2), so 1e-3 s ticks agree to ~1e-7.
    T, dt = 5.0, 1e-3
    t = np.arange(int(round(T / dt)) + 1) * dt
    e = np.vstack([np.exp(-t), -2.0 * np.exp(-t)])
    assert M.ise(t, e) == pytest.approx([(1 - np.exp(-2 * T)) / 2, 4 * (1 - np.exp(-2 * T)) / 2], rel=1e-6)
    assert M.iae(t, e) == pytest.approx([1 - np.exp(-T), 2 * (1 - np.exp(-T))], rel=1e-6)
    assert M.itae(t, e)[0] == pytest.approx(1 - (1 + T) * np.exp(-T), rel=1e-6)
    # Over a window [a, T] the integrals start at a, with t still measured from the run's start.
    a = 3.0
    w = t >= a - 1e-12
    assert M.ise(t, e, w)[0] == pytest.approx((np.exp(-2 * a) - np.exp(-2 * T)) / 2, rel=1e-6)
    assert M.itae(t, e, w)[0] == pytest.approx((1 + a) * np.exp(-a) - (1 + T) * np.exp(-T), rel=1e-6)
    assert M.ise(t, e, t > 99.0) == [None, None]


def test_overshoot_of_a_damped_oscillation():
    # e1 = e^{-t} cos(2 pi t) starts above the reference; after the first crossing its
    # largest excursion below is at tan(2 pi t) = -1/(2 pi): e^{-t*} 2 pi / sqrt(1 + 4 pi^2).
    t = np.arange(0, 5.0, 1e-4)
    e = np.exp(-t) * np.cos(2 * np.pi * t)
    t_star = (np.pi - np.arctan(1 / (2 * np.pi))) / (2 * np.pi)
    expected = np.exp(-t_star) * 2 * np.pi / np.sqrt(1 + 4 * np.pi ** 2)
    got = M.overshoot(np.vstack([e, -e, np.exp(-t), np.zeros_like(t)]))
    assert got[0] == pytest.approx(expected, rel=1e-6)
    assert got[1] == pytest.approx(expected, rel=1e-6)  # starting below: the excursion above counts
    assert got[2:] == [0.0, 0.0]  # never crosses; starts on the reference


def test_control_tv_counts_the_jumps_per_second():
    # A sine of amplitude A and frequency f over whole periods varies by 4 A f per second.
    dt, f, A = 1e-4, 2.0, 3.0
    t = np.arange(0, 1.0 + dt / 2, dt)
    u = np.vstack([A * np.sin(2 * np.pi * f * t), np.full_like(t, 7.0)])
    assert M.control_tv(u, dt) == pytest.approx([4 * A * f, 0.0], rel=1e-6)
    # A held input: jumps +2 and -5 within 10 ticks (9 intervals of 0.1 s).
    held = np.array([[0, 0, 2, 2, 2, -3, -3, -3, -3, -3]], dtype=float)
    assert M.control_tv(held, 0.1) == pytest.approx([7.0 / 0.9])


def test_new_metrics_of_a_run_against_an_independent_numpy_computation():
    from ftcontrol import simulate
    from symbolic.problem.file import load_problem

    r = simulate(load_problem("manipulator"), "proposed", duration=4.0, verify=False)
    m = r.metrics()
    w = r.time >= r.metrics_from - 1e-12
    trap = getattr(np, "trapezoid", None) or np.trapz
    for j in range(r.e1.shape[0]):
        assert m["ise"][j] == pytest.approx(trap(r.e1[j, w] ** 2, r.time[w]), rel=1e-9)
        assert m["iae"][j] == pytest.approx(trap(np.abs(r.e1[j, w]), r.time[w]), rel=1e-9)
        assert m["itae"][j] == pytest.approx(trap(r.time[w] * np.abs(r.e1[j, w]), r.time[w]), rel=1e-9)
        assert 0.0 <= m["overshoot"][j] <= np.max(np.abs(r.e1[j]))
    tv = np.abs(np.diff(r.inputs[:, w], axis=1)).sum(axis=1) / ((w.sum() - 1) * r.sample_time)
    np.testing.assert_allclose(m["control_tv"], tv, rtol=1e-12)
    assert {"ise", "iae", "itae", "overshoot", "control_tv"} <= set(r.metadata()["metrics"])


def test_settle_index_is_the_one_definition_for_batches_and_single_runs():
    # Columns are runs: settled at 2, never outside, never settled.
    outside = np.array([[1, 0, 0], [1, 0, 1], [0, 0, 0], [0, 0, 1]], dtype=bool)
    np.testing.assert_array_equal(M.settle_index(outside), [2, 0, -1])
    t = np.arange(4) * 0.5
    for b, expected in enumerate([1.0, 0.0, None]):
        e1 = np.where(outside[:, b], 1.0, 0.0)[None, :]
        assert M.settling_time(t, e1, 0.5) == expected
    np.testing.assert_allclose(M.update_reduction(np.array([1, 5]), np.array([10, 0])), [90.0, 0.0])
    np.testing.assert_allclose(rms_from_sums(np.array([[4.0, 9.0]]), 4), [[1.0, 1.5]])


def test_an_entry_into_the_band_in_the_last_5_percent_is_not_settling():
    """Settling needs evidence: inside the band for the last ceil(5 % N) ticks at least.

    Before, a run inside the band only at its last two ticks "settled" there: on the
    10 s manipulator (R = 20, seed 0) a run settled at 9.998 s and left the band again
    at 10.1 s (see test_batch_metrics for that run)."""
    N = 200  # hold = 10 ticks
    assert M.settle_hold(N) == 10 and M.settle_hold(6) == 1 and M.settle_hold(20) == 1 and M.settle_hold(21) == 2
    t = np.arange(N) * 0.01
    for last_out, expected in ((N - 12, t[N - 11]), (N - 11, t[N - 10]), (N - 10, None), (N - 2, None), (N - 1, None)):
        e1 = np.zeros((1, N))
        e1[0, : last_out + 1] = 1.0
        assert M.settling_time(t, e1, 0.5) == expected, last_out
    outside = np.zeros((N, 3), dtype=bool)
    outside[: N - 11, 0] = True  # settles at N - 11: 11 ticks in the band
    outside[: N - 9, 1] = True  # 9 ticks in the band: not settled
    np.testing.assert_array_equal(M.settle_index(outside), [N - 11, -1, 0])
    np.testing.assert_array_equal(M.settle_index_after(np.array([N - 12, N - 10, -1]), N), [N - 11, -1, 0])
