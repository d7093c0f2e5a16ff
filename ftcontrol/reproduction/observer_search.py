"""Beyond the paper: can any FTDO gains make the observer converge within 0.5 s on the manipulator?

The paper claims that ``D-hat`` converges to ``D`` within 0.5 s (Section 6.5,
Figure 14). With Table 3's gains it does not (errata B10). This study searches the
gains for the smallest estimation error after 0.5 s, in two stages:

1. **Batch screen.** The observer's Euler step (`ftcontrol.observers.ftdo.ftdo_euler_step`,
   the one the engine runs at 1 kHz) is replayed over the measured signals of the
   shipped ``proposed`` run (last state, applied channel input, drift and input gain
   of each channel), with the four gains as *inputs* of one CasADi Function mapped over
   every candidate (``mapaccum`` over the ticks, ``map`` over the candidates). The
   replay is open loop in the gains: the trajectory is the shipped one.
2. **Closed-loop check.** The best candidates run in the full closed loop
   (`ftcontrol.simulate` with the gains as overrides), where the estimate feeds back
   into the law.

Candidates scale Table 3's injection gains, ``(l1, l2) = a (8, 5)`` and
``(l3, l4) = b (10, 6)``, on a log grid. A candidate is admissible when it satisfies
Theorem 1's paper-literal conditions for ``D_bar = sup |D|`` of the run
(``l3 > l1 D_bar^(1 - alpha2)``, ``l4 > l2 D_bar^(1 - beta2)``, errata B6), and its
replayed recursion stays finite at the 1 kHz sample rate (the sampled-data limit:
an explicit Euler step with too large a gain chatters or diverges, which the replay
at the real sample time shows).

"Converges within 0.5 s" is taken as the project's observer-convergence band:
``|D - D-hat| <= 5 % sup |D|`` on every channel for all ``t >= 0.5 s``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import casadi as ca
import numpy as np

from ..observers.ftdo import ObserverGains, ftdo_euler_step

#: Scales of Table 3's gains searched (log grid).
A_GRID = tuple(float(v) for v in np.logspace(-0.5, 2.0, 11))
B_GRID = tuple(float(v) for v in np.logspace(-0.5, 3.0, 15))
#: Start of the accuracy window, s (the paper's claim).
CLAIM_TIME = 0.5
#: Convergence band as a share of ``sup |D|`` (as `ftcontrol.simulation.metrics.observer_convergence_time`).
BAND = 0.05


@dataclass(frozen=True)
class Replay:
    """The measured signals the observer sees along one run.

    Attributes
    ----------
    time : ndarray, shape (N,)
    x_n, v, f_n, g_n : ndarray, shape (m, N)
        Last state, applied channel input, drift and input gain per channel and tick.
    D : ndarray, shape (m, N)
        True lumped disturbance at each tick.
    dt : float
        Sample time.
    """

    time: np.ndarray
    x_n: np.ndarray
    v: np.ndarray
    f_n: np.ndarray
    g_n: np.ndarray
    D: np.ndarray
    dt: float


def replay_signals(problem, duration: float) -> tuple[Replay, object]:
    """Run ``proposed`` on ``problem`` and collect what its observer is fed, tick by tick.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    duration : float
        Seconds.

    Returns
    -------
    (Replay, SimulationResult)
    """
    from ..simulation import engine_for
    from .runs import run

    result, ran = run(problem, "proposed", duration=duration)
    model = engine_for(ran, "proposed").model
    N = result.time.size
    t = result.time[None, :]
    x_n, f_n, g_n = (np.asarray(a) for a in model.observer_terms.map(N)(t, result.states))
    v = np.asarray(model.inverse_input_map.map(N)(t, result.states, result.inputs))
    return Replay(result.time, x_n, v, f_n, g_n, result.disturbance, float(ran.simulation.sample_time)), result


def batch_estimates(replay: Replay, gains: np.ndarray, exponents: tuple) -> np.ndarray:
    """``D-hat`` of every candidate along the replay, with one mapped CasADi Function.

    Parameters
    ----------
    replay : Replay
    gains : ndarray, shape (K, 4)
        Candidate ``(l1, l2, l3, l4)``.
    exponents : tuple
        ``(alpha1, beta1, alpha2, beta2)``.

    Returns
    -------
    ndarray, shape (K, m, N)
        The estimate at each tick (before the tick's update, as the engine records it).
    """
    m, N = replay.D.shape
    a1, b1, a2, b2 = exponents
    l = ca.SX.sym("l", 4)
    xi, dhat = ca.SX.sym("xi", m), ca.SX.sym("dhat", m)
    x_n, v, f_n, g_n = (ca.SX.sym(n, m) for n in ("x_n", "v", "f_n", "g_n"))
    obs = ObserverGains(l[0], l[1], l[2], l[3], a1, b1, a2, b2)
    xi_next, dhat_next = ftdo_euler_step(obs, replay.dt, xi, dhat, x_n, v, f_n, g_n)
    step = ca.Function("ftdo_step", [ca.vertcat(xi, dhat), ca.vertcat(x_n, v, f_n, g_n), l],
                       [ca.vertcat(xi_next, dhat_next), dhat])
    acc = step.mapaccum("ftdo_replay", N)
    # One candidate: the gains are constant over the ticks (repeated for mapaccum's
    # per-tick inputs); xi(0) = x_n(0), D-hat(0) = 0, the engine's initialisation.
    drive_sym, l_one = ca.MX.sym("drive", 4 * m, N), ca.MX.sym("l", 4)
    s0 = ca.vertcat(drive_sym[0:m, 0], ca.MX.zeros(m))
    _, dh_one = acc(s0, drive_sym, ca.repmat(l_one, 1, N))
    one = ca.Function("ftdo_candidate", [drive_sym, l_one], [dh_one])
    K = len(gains)
    batch = one.map(K, "thread", 2)
    drive = ca.DM(np.vstack([replay.x_n, replay.v, replay.f_n, replay.g_n]))
    dh = batch(drive, ca.DM(np.asarray(gains, dtype=float).T))  # drive is broadcast to every candidate
    return np.asarray(dh).reshape(m, K, N).transpose(1, 0, 2)


def relative_error(D: np.ndarray, dhat: np.ndarray, time: np.ndarray, t0: float = CLAIM_TIME) -> np.ndarray:
    """``max_j sup_{t >= t0} |D_j - D-hat_j| / sup_t |D_j|`` per candidate.

    Parameters
    ----------
    D : ndarray, shape (m, N)
    dhat : ndarray, shape (K, m, N) or (m, N)
    time : ndarray, shape (N,)
    t0 : float
        Start of the window, s.
    """
    dh = np.asarray(dhat)[None] if np.ndim(dhat) == 2 else np.asarray(dhat)
    keep = time >= t0 - 1e-12
    err = np.abs(D[None, :, keep] - dh[:, :, keep]).max(axis=2)
    with np.errstate(invalid="ignore"):
        rel = err / np.max(np.abs(D), axis=1)[None, :]
    rel = np.where(np.isfinite(rel), rel, np.inf)
    return rel.max(axis=1)


def search(problem, duration: float, top: int = 3, grid: tuple = (A_GRID, B_GRID), compiled: Optional[bool] = None) -> dict:
    """Screen the gain grid in batch, then check the best admissible candidates in closed loop.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The shipped manipulator.
    duration : float
        Length of the replayed run, s.
    top : int
        Candidates checked in closed loop.
    grid : (sequence, sequence)
        The scales ``a`` of ``(l1, l2)`` and ``b`` of ``(l3, l4)``.
    compiled : bool, optional
        Passed to `ftcontrol.simulate` for the closed-loop checks (``False`` skips
        the C compile of each candidate, for short runs).

    Returns
    -------
    dict
        ``grid`` (a, b, l1..l4, admissible, relative error), ``table3`` (relative error of
        Table 3's gains, replay and closed loop), ``best`` (list of dicts with the closed
        loop's relative error), ``reachable`` (bool), ``D_bar``, ``replay`` and the
        closed-loop ``results`` of the best candidates.
    """
    from .runs import run

    o = problem.observer
    replay, base = replay_signals(problem, duration)
    D_bar = float(np.max(np.abs(replay.D)))
    cand = np.array([(a * o.l1, a * o.l2, b * o.l3, b * o.l4) for a in grid[0] for b in grid[1]])
    scales = np.array([(a, b) for a in grid[0] for b in grid[1]])
    admissible = (cand[:, 2] > cand[:, 0] * D_bar ** (1 - o.alpha2)) & (cand[:, 3] > cand[:, 1] * D_bar ** (1 - o.beta2))
    exps = (o.a1, o.b1, o.alpha2, o.beta2)
    dh = batch_estimates(replay, np.vstack([[o.l1, o.l2, o.l3, o.l4], cand]), exps)
    rel = relative_error(replay.D, dh, replay.time)
    table3_replay, rel = float(rel[0]), rel[1:]
    order = [int(k) for k in np.argsort(np.where(admissible, rel, np.inf)) if admissible[k] and np.isfinite(rel[k])][:top]
    best, results = [], []
    extra = {} if compiled is None else {"compiled": compiled}
    for k in order:
        ov = {f"observer.{n}": float(v) for n, v in zip(("l1", "l2", "l3", "l4"), cand[k])}
        r, _ = run(problem, "proposed", duration=duration, **extra, **ov)
        closed = float(relative_error(r.disturbance, r.dhat, r.time)[0]) if r.status == "ok" else float("inf")
        best.append({"a": float(scales[k, 0]), "b": float(scales[k, 1]), **{n: float(v) for n, v in zip(("l1", "l2", "l3", "l4"), cand[k])},
                     "replay_relative_error": float(rel[k]), "closed_loop_relative_error": closed, "status": r.status,
                     "settling_time": r.metrics()["settling_time"]})
        results.append(r)
    base_rel = float(relative_error(base.disturbance, base.dhat, base.time)[0])
    return {
        "grid": {"a": scales[:, 0].tolist(), "b": scales[:, 1].tolist(), "admissible": admissible.tolist(),
                 "relative_error": [float(v) if np.isfinite(v) else None for v in rel]},
        "table3": {"replay_relative_error": table3_replay, "closed_loop_relative_error": base_rel},
        "best": best, "D_bar": D_bar, "band": BAND, "claim_time": CLAIM_TIME,
        "reachable": bool(best) and min(b["closed_loop_relative_error"] for b in best) <= BAND,
        "replay": replay, "results": results, "base": base,
    }


def figure(found: dict):
    """Relative error after 0.5 s over the gain grid, and the best candidate's estimate.

    Parameters
    ----------
    found : dict
        `search`'s result.
    """
    from . import figures

    plt = figures._plt()
    fig, ax = plt.subplots(1, 2, figsize=(11.0, 4.2), constrained_layout=True)
    g = found["grid"]
    a, b = np.array(g["a"]), np.array(g["b"])
    rel = np.array([np.nan if v is None else v for v in g["relative_error"]], dtype=float)
    adm = np.array(g["admissible"])
    sc = ax[0].scatter(a[adm], b[adm], c=np.log10(np.clip(rel[adm], 1e-4, 1e3)), cmap="viridis", marker="s", s=60,
                       label="admissible (Theorem 1 window)")
    ax[0].scatter(a[~adm], b[~adm], c="0.85", marker="s", s=60, label="outside Theorem 1's window")
    ax[0].text(0.02, 0.98, "blank: the 1 kHz Euler step diverged", transform=ax[0].transAxes, va="top", fontsize="x-small")
    if found["best"]:
        ax[0].plot(found["best"][0]["a"], found["best"][0]["b"], "r*", ms=14, label="best (closed loop checked)")
    ax[0].plot(1.0, 1.0, "kx", ms=10, mew=2, label="Table 3")
    ax[0].set_xscale("log")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("scale a of (l1, l2) [-]")
    ax[0].set_ylabel("scale b of (l3, l4) [-]")
    fig.colorbar(sc, ax=ax[0], label="log10 max_j sup_{t>=0.5 s} |D - D-hat| / sup |D| [-]")
    ax[0].legend(loc="lower right", fontsize="x-small")
    base, r = found["base"], found["results"][0] if found["results"] else None
    for j in range(base.disturbance.shape[0]):
        ax[1].plot(base.time, base.disturbance[j] - base.dhat[j], color=f"C{j}", lw=0.7, ls=":", label=f"Table 3 gains, channel {j + 1}")
        if r is not None:
            ax[1].plot(r.time, r.disturbance[j] - r.dhat[j], color=f"C{j}", lw=0.9, label=f"best gains, channel {j + 1}")
    ax[1].axvline(found["claim_time"], color="k", lw=0.8, ls="--", label="t = 0.5 s (the paper's claim)")
    ax[1].set_xlabel("time t [s]")
    ax[1].set_ylabel("estimation error D - D-hat [rad/s^2]")
    ax[1].grid(True, alpha=0.3)
    ax[1].legend(loc="upper right", fontsize="x-small")
    fig.suptitle("Manipulator: FTDO gain search, error after 0.5 s (closed loop for the best gains)")
    return fig


__all__ = ["A_GRID", "B_GRID", "CLAIM_TIME", "BAND", "Replay", "replay_signals", "batch_estimates", "relative_error", "search", "figure"]
