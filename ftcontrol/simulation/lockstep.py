"""Lock-step lanes: several runs advanced by one Function per tick, keeping summaries only.

Used by `Engine.summaries` (Monte Carlo and sweeps): ``lanes`` runs share the tick
index, so every time-only signal is computed once for the group, and each run
keeps per tick only what its summary needs (`SUMMARY_SIGNALS`), reduced to
per-run numbers by `summarise`.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .layout import any_of, record_slices
from .metrics import overshoot_lanes
from .metrics import settle_index as settle_index_of
from .summaries import window_sums

#: Per-tick, per-run signals of the summary path (`build_summary_run`), in order.
SUMMARY_SIGNALS = ("outside", "e1", "event", "fault", "u")


def summary_rows(model) -> int:
    """Rows of `SUMMARY_SIGNALS` per run and tick: ``1 + m + 1 + 1 + nu``.

    Parameters
    ----------
    model : LoopModel
    """
    return model.m + 3 + model.nu


def build_lockstep(step: ca.Function, model, lanes: int, band: float) -> ca.Function:
    """``wide(Z, j) -> (Z_next, S)``: ``lanes`` runs advanced in lock-step by one tick.

    Parameters
    ----------
    step : casadi.Function
        The sample step of `ftcontrol.simulation.tick.build_step`.
    model : LoopModel
    lanes : int
        Runs per lock-step group (columns of ``Z``).
    band : float
        Settling band: ``outside = any_i |e1_i| >= band`` (as `ftcontrol.simulation.metrics.settling_time`).

    Notes
    -----
    All lanes share the tick index ``j``, so after common-subexpression elimination
    every signal that depends on time only (references and their derivatives,
    time-only disturbances) is evaluated once per tick for the whole group. ``S``
    keeps only what a run summary needs, per lane: ``outside, e1 (m), event (any
    channel), fault, u (nu, the applied input)`` (`SUMMARY_SIGNALS`), instead of
    the full record.
    """
    nz = step.size1_in(0)
    offs = record_slices(model)
    Z = ca.SX.sym("Z", nz, lanes)
    j = ca.SX.sym("j")
    z_next, s_cols = [], []
    for b in range(lanes):
        zn, y = step(Z[:, b], j)
        e1 = y[offs["e1"]]
        z_next.append(zn)
        s_cols.append(ca.vertcat(any_of(ca.fabs(e1) >= band), e1, any_of(y[offs["event"]] > 0.5), y[offs["fault"]], y[offs["u"]]))
    return ca.Function("lockstep", [Z, j], [ca.horzcat(*z_next), ca.horzcat(*s_cols)], ["Z", "j"], ["Z_next", "S"], {"cse": True})


def build_summary_run(wide: ca.Function, samples: int) -> ca.Function:
    """``run(Z0) -> S``: ``samples`` lock-step ticks by ``mapaccum``.

    Parameters
    ----------
    wide : casadi.Function
        From `build_lockstep`.
    samples : int
        Ticks ``N``.

    ``S`` is ``(k, lanes * N)``: column-major, so a NumPy result buffer of shape
    ``(N, lanes, k)`` (row-major) receives it without any copy.
    """
    acc = wide.mapaccum("all_samples", samples)
    Z0 = ca.MX.sym("Z0", wide.size1_in(0), wide.size2_in(0))
    _, S = acc(Z0, ca.DM(np.arange(samples, dtype=float)).T)
    return ca.Function("summary_run", [Z0], [S], ["Z0"], ["S"])


def summarise(S: np.ndarray, sample_time: float, metrics_from: float, m: int) -> dict:
    """Per-run summary of lock-step output, vectorised over runs.

    Parameters
    ----------
    S : ndarray, shape (N, B, m + 3 + nu)
        Per tick and run: ``outside, e1 (m), event, fault, u (nu)`` (`SUMMARY_SIGNALS`).
    sample_time : float
    metrics_from : float
        Start of the RMS window (ticks with ``t >= metrics_from``).
    m : int
        Channels.

    Returns
    -------
    dict
        Arrays over runs ``B``: ``fault_index`` (first faulty tick, -1 if none),
        ``fault_code``, ``settle_index`` (first tick after the last one outside
        the band, -1 if the last tick is outside: never settled), ``events`` (ticks
        with a transmission, up to the fault), ``sum_sq_after`` (``(B, m)``, sum
        of ``e1**2`` over the RMS window), the window sums of
        `ftcontrol.simulation.summaries.window_sums` (`WINDOW_SUMS`), ``overshoot``
        (``(B, m)``, over the whole run, `overshoot_lanes`), ``ticks_after``.
    """
    N, B, _ = S.shape
    fault = S[:, :, m + 2]
    faulty = fault != 0
    any_fault = faulty.any(axis=0)
    fault_index = np.where(any_fault, faulty.argmax(axis=0), -1)
    fault_code = np.where(any_fault, fault[np.maximum(fault_index, 0), np.arange(B)], 0).astype(np.int64)
    settle_index = settle_index_of(S[:, :, 0] > 0.5)  # the one definition, as simulate()'s metric
    ticks = np.arange(N)
    live = ticks[:, None] < np.where(any_fault, fault_index, N)[None, :]
    events = np.count_nonzero((S[:, :, m + 1] > 0.5) & live, axis=0)
    first = int(np.searchsorted(ticks * sample_time, metrics_from - 1e-12))
    e1 = S[first:, :, 1 : m + 1]
    return {"fault_index": fault_index.astype(np.int64), "fault_code": fault_code, "settle_index": settle_index.astype(np.int64),
            "events": events.astype(np.int64), "sum_sq_after": np.einsum("nbm,nbm->bm", e1, e1),
            **window_sums(S[:, :, 1 : m + 1], S[:, :, m + 3 :], first), "overshoot": overshoot_lanes(S[:, :, 1 : m + 1]),
            "ticks_after": N - first}


__all__ = ["SUMMARY_SIGNALS", "summary_rows", "build_lockstep", "build_summary_run", "summarise"]
