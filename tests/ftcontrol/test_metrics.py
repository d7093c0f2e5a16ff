"""Metrics against hand computations on small arrays."""
from __future__ import annotations

import numpy as np
import pytest

from ftcontrol import metrics as M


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
