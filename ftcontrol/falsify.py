"""`falsify(problem, radius=R, runs=N, seed=S)`: search the initial states for the slowest settling.

Monte Carlo samples initial states; falsification *searches* them. The search is
SciPy's differential evolution (Storn & Price 1997), chosen because it is
derivative-free and robust on the piecewise-constant, discontinuous objective a
sampled settling time is (it moves in multiples of the sample time, and a
divergence is a jump), because its population is evaluated in batches on the
compiled lock-step engine (``vectorized=True`` with deferred updating: one
batch per generation), because it is deterministic for a seed, and because SciPy
is already a dependency (CMA-ES would add the ``cma`` package for no measured gain
on 4-12 dimensional boxes).

Search space: the unit cube ``v in [-1, 1]^n`` mapped onto the ball of radius R
around ``x0`` by ``x = x0 + R v |v|_inf / |v|_2`` (the cube's surface onto the
sphere, continuous and onto). The initial population is the first P Monte Carlo
states of the same seed, so the search starts where random sampling starts.

Objective (maximised): the settling time of ``e_1`` into ``settle_band``; a run
that never settles scores ``duration``; a diverged or non-finite run scores
``2 duration + (duration - fault time)`` (worst, earlier faults worse).

Exactly ``runs`` simulations are spent: the last generation is cut to the budget
(its unsimulated members are not accepted), and no local polish is run.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from symbolic.errors import InputError

_ARG = "falsify() argument"


@dataclass(frozen=True)
class FalsifyResult:
    """Worst case found by `falsify` and how the search got there.

    Attributes
    ----------
    x0 : ndarray
        The worst initial state.
    settling_time : float or None
        Its settling time in seconds (None if it never settled or faulted).
    status : str
        ``"ok"``, ``"diverged"`` or ``"non-finite"``.
    score : float
        The objective value (see the module docstring).
    evaluations : int
        Simulations spent (equal to ``runs``).
    history : list of dict
        Per generation: ``evaluations`` so far, best ``score`` and its ``settling_time``.
    scores : ndarray
        Score of every simulation, in evaluation order (for plots).
    bound : dict
        ``name``, ``value`` (seconds) and ``verdict`` of the certified bound compared with.
    problem : Problem
        The problem with ``simulation.x0`` set to the worst state (the replay).
    """

    x0: np.ndarray
    settling_time: Optional[float]
    status: str
    score: float
    evaluations: int
    history: list
    scores: np.ndarray
    bound: dict
    problem: object = field(repr=False)

    @property
    def counterexample(self) -> bool:
        """True when the worst run faulted, never settled, or settled after the bound.

        As in `ftcontrol check` (row S3), under an input limit active at ``t = 0`` the
        bound counts from the limit's release (``bound["limit_active_until"]``): a run
        settling after ``T*`` but before ``release + T*`` does not meet the
        certificate's assumption and is no counterexample (see `label`).
        """
        if self.status != "ok" or self.settling_time is None:
            return True
        value = self.bound.get("value")
        return value is not None and self.settling_time > value + (self.bound.get("limit_active_until") or 0.0)

    @property
    def label(self) -> str:
        """The one-line finding printed by ``ftcontrol falsify``."""
        if self.counterexample:
            return "COUNTEREXAMPLE: beyond the bound" + (f" counted from the input limit's release at t = {self.bound['limit_active_until']:.6g} s"
                                                         if self.bound.get("limit_active_until") else "")
        value, release = self.bound.get("value"), self.bound.get("limit_active_until")
        if value is not None and release and self.settling_time > value:
            return (f"beyond the bound measured from t = 0; the input limit was active until t = {release:.6g} s, so the certificate's "
                    "assumption is not met (within the bound counted from the release: no counterexample)")
        return "no counterexample"

    def to_dict(self, replay: Optional[str] = None) -> dict:
        """The JSON shape of ``ftcontrol falsify --format json``.

        Parameters
        ----------
        replay : str, optional
            Path of the written problem file.

        Returns
        -------
        dict
            ``worst`` (``settling_time``, ``x0``, ``status``, ``replay``), ``bound``,
            ``evaluations``, ``counterexample``, ``history``.
        """
        return {"worst": {"settling_time": self.settling_time, "x0": [float(v) for v in self.x0], "status": self.status, "replay": replay},
                "bound": self.bound, "evaluations": self.evaluations, "counterexample": self.counterexample, "history": self.history}


def cube_to_ball(v: np.ndarray) -> np.ndarray:
    """Map points of ``[-1, 1]^n`` (rows) onto the unit ball: ``v |v|_inf / |v|_2``.

    Parameters
    ----------
    v : ndarray, shape (B, n)
        Points of the cube.

    Returns
    -------
    ndarray, shape (B, n)
        Points of the unit ball (the cube's surface goes to the sphere).
    """
    v = np.atleast_2d(v)
    n2 = np.linalg.norm(v, axis=1, keepdims=True)
    ninf = np.max(np.abs(v), axis=1, keepdims=True)
    return np.where(n2 > 0, v * ninf / np.where(n2 > 0, n2, 1.0), 0.0)


def ball_to_cube(y: np.ndarray) -> np.ndarray:
    """Inverse of `cube_to_ball`: ``y |y|_2 / |y|_inf``.

    Parameters
    ----------
    y : ndarray, shape (B, n)
        Points of the unit ball.

    Returns
    -------
    ndarray, shape (B, n)
        Points of the cube.
    """
    y = np.atleast_2d(y)
    n2 = np.linalg.norm(y, axis=1, keepdims=True)
    ninf = np.max(np.abs(y), axis=1, keepdims=True)
    return np.clip(np.where(ninf > 0, y * n2 / np.where(ninf > 0, ninf, 1.0), 0.0), -1.0, 1.0)


def scores_of(summary: dict, sample_time: float, duration: float) -> tuple:
    """Objective, settling time and status of each run of an engine summary.

    Parameters
    ----------
    summary : dict
        From `ftcontrol.simulation.runner.Engine.summaries`.
    sample_time, duration : float
        Of the problem's simulation.

    Returns
    -------
    score : ndarray
    settling : ndarray
        Seconds; NaN where the run never settled or faulted.
    status : list of str
    """
    from .batch.worker import STATUS_OF_FAULT

    code = np.asarray(summary["fault_code"])
    ok = code == 0
    idx = np.asarray(summary["settle_index"])
    settling = np.where(ok & (idx >= 0), idx * sample_time, np.nan)
    fault_t = (np.asarray(summary["fault_index"]) + 1) * sample_time
    score = np.where(ok, np.where(idx >= 0, settling, duration), 2 * duration + (duration - fault_t))
    status = [STATUS_OF_FAULT.get(int(c), "non-finite") for c in code]
    return score, settling, status


def _check_args(runs, radius, seed) -> tuple:
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 8:
        raise InputError("runs", f"must be a whole number >= 8 (the search needs a population), got {runs!r}", _ARG)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", f"must be a whole number >= 0, got {seed!r}", _ARG)
    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.floating)) or not math.isfinite(radius) or radius <= 0:
        raise InputError("radius", f"must be a finite number > 0 (state units), got {radius!r}", _ARG)
    return int(runs), float(radius), int(seed)


def falsify(problem, radius: float = 0.5, runs: int = 256, seed: int = 0, controller: str = "proposed", bound: str = "star",
            progress=False) -> FalsifyResult:
    """Search the ball of radius ``radius`` around ``x0`` for the slowest-settling initial state.

    Parameters
    ----------
    problem : Problem
        The problem; its nominal parameters and disturbance are used.
    radius : float
        Ball radius around ``simulation.x0`` (state units), ``> 0``.
    runs : int
        Exact number of simulations, ``>= 8``.
    seed : int
        Seed of the search; the same seed gives the same result. The initial
        population is the first Monte Carlo states of this seed.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.
    bound : {"star", "L1"}
        The certified bound compared with (``T*`` or ``T_L1`` of `verification.check`).
    progress : bool or callable
        Print one line per generation to stderr; a callable is called instead as
        ``progress(done, runs)`` after each generation.

    Returns
    -------
    FalsifyResult
        The worst case and the search history.

    Raises
    ------
    InputError
        For bad arguments or settings.
    """
    from scipy.optimize import differential_evolution

    from verification.report import check

    from .controllers import check_controller_name
    from .batch.plan import initial_states
    from .loop_evidence import loop_evidence
    from .simulation import engine_for, validate_simulation

    check_controller_name(controller)
    runs, radius, seed = _check_args(runs, radius, seed)
    if bound not in ("star", "L1"):
        raise InputError("bound", f"must be 'star' or 'L1', got {bound!r}", _ARG)
    validate_simulation(problem)
    sim = problem.simulation
    eng = engine_for(problem, controller)
    x0 = np.asarray(eng.model.x0, dtype=float)
    n = x0.size
    # A small population (2n, at least 8) with many generations: measured on the manipulator
    # (R = 0.5 and 2, seeds 0-4) it beat random sampling of equal cost every time; 32 did not.
    P = int(min(max(8, 2 * n), runs))
    init = ball_to_cube((initial_states(x0, radius, seed, 0, P) - x0) / radius)
    objective = _Budget(eng, x0, radius, runs, (float(sim.settle_band), float(sim.metrics_from), float(sim.duration)), progress)
    state = objective.state
    generations = -(-(runs - P) // P)
    differential_evolution(lambda V: objective(V), [(-1.0, 1.0)] * n, init=init, maxiter=max(generations, 1), popsize=P,
                           tol=0.0, atol=0.0, polish=False, updating="deferred", vectorized=True, seed=np.random.default_rng(seed),
                           callback=lambda *a, **k: state["used"] >= runs)
    if state["used"] < runs:  # DE stopped early (all members equal): spend the rest on fresh random states
        extra = initial_states(x0, radius, seed + 1, 0, runs - state["used"])
        objective((ball_to_cube((extra - x0) / radius)).T)
    best = int(np.argmax(state["scores"]))
    worst_x0 = np.asarray(state["x"][best])
    rep = check(problem, bound=bound, sampled=loop_evidence(problem, controller))
    key = "T_star" if bound == "star" else "T_L1"
    bnd = {"name": key, "value": rep.bounds.get(key), "verdict": rep.verdict,
           "note": "controller-phase bound of `ftcontrol check` (T_obs uncertified); a run settling later is a counterexample; under an input limit active at t = 0 the bound counts from its release, as in check's S3"}
    replay = problem.replace(simulation=dataclasses.replace(sim, x0=tuple(float(v) for v in worst_x0)))
    settle = _opt(state["settling"][best])
    bnd["limit_active_until"] = None
    if settle is not None and sim.saturation:  # reported whenever a settled worst run met an input limit
        bnd["limit_active_until"] = _release(eng, replay, controller, worst_x0)
    return FalsifyResult(worst_x0, _opt(state["settling"][best]), state["status"][best], float(state["scores"][best]), state["used"],
                         state["history"], np.asarray(state["scores"]), bnd, replay)


class _Budget:
    """The objective of the search: simulates a batch on the engine, never more than ``runs`` in total.

    Called with the population as columns (SciPy's ``vectorized=True``); members
    beyond the budget get ``inf`` (minimised: never accepted) and are not simulated.
    """

    def __init__(self, eng, x0: np.ndarray, radius: float, runs: int, settings: tuple, progress):
        self.eng, self.x0, self.radius, self.runs, self.progress = eng, x0, radius, runs, progress
        self.settings = settings  # (settle_band, metrics_from, duration)
        self.state = {"used": 0, "scores": [], "settling": [], "status": [], "x": [], "history": []}

    def __call__(self, V: np.ndarray) -> np.ndarray:
        from .batch.worker import DEFAULT_LANES

        state, sim = self.state, self.eng.model
        V = np.atleast_2d(V.T) if V.ndim == 2 else np.atleast_2d(V)
        out = np.full(V.shape[0], np.inf)
        k = min(self.runs - state["used"], V.shape[0])
        if k <= 0:
            return out
        xs = self.x0 + self.radius * cube_to_ball(V[:k])
        band, metrics_from, duration = self.settings
        summ = self.eng.summaries(xs, band=band, metrics_from=metrics_from, lanes=DEFAULT_LANES)
        score, settling, status = scores_of(summ, float(sim.sample_time), duration)
        state["used"] += k
        state["scores"] += list(score)
        state["settling"] += list(settling)
        state["status"] += status
        state["x"] += list(xs)
        best = int(np.argmax(state["scores"]))
        state["history"].append({"evaluations": state["used"], "best_score": float(state["scores"][best]),
                                 "settling_time": _opt(state["settling"][best])})
        if callable(self.progress):  # e.g. the explorer's progress bar
            self.progress(state["used"], self.runs)
        elif self.progress:
            import sys

            print(f"falsify: {state['used']}/{self.runs} runs, worst settling {state['history'][-1]['settling_time']} s", file=sys.stderr)
        out[:k] = -score
        return out


def _release(eng, replay, controller: str, x0: np.ndarray) -> Optional[float]:
    """When an input limit (box, norm or thrust-tilt) active at ``t = 0`` releases on the worst run (None otherwise).

    The same numbers as check's S3 row (`ftcontrol.loop_evidence.run_summary`), on the
    engine already compiled (one more run, not a new compilation).
    """
    from .loop_evidence import run_summary
    from .simulation import make_result

    summ = run_summary(replay, make_result(replay, controller, eng.model, eng.run(x0)))
    if summ["saturated_at_start"] and summ["saturation_release"]:
        return float(summ["saturation_release"])
    return None


def _opt(x) -> Optional[float]:
    x = float(x)
    return x if math.isfinite(x) else None


def random_scores(problem, radius: float, runs: int, seed: int, controller: str = "proposed") -> dict:
    """Monte Carlo at equal cost: the same ``runs``, ``radius`` and ``seed`` as `ftcontrol.monte_carlo`.

    Parameters
    ----------
    problem : Problem
    radius : float
    runs : int
    seed : int
    controller : str

    Returns
    -------
    dict
        ``scores`` (ndarray, run order), ``worst`` (its settling time, None if a run
        faulted or never settled), ``worst_status``, ``worst_run`` (1-based index of
        the first run reaching the maximum), ``x0``.
    """
    from .batch.plan import initial_states
    from .batch.worker import DEFAULT_LANES
    from .simulation import engine_for

    eng = engine_for(problem, controller)
    sim = problem.simulation
    xs = initial_states(np.asarray(eng.model.x0, dtype=float), radius, seed, 0, runs)
    summ = eng.summaries(xs, band=float(sim.settle_band), metrics_from=float(sim.metrics_from), lanes=DEFAULT_LANES)
    score, settling, status = scores_of(summ, float(eng.model.sample_time), float(sim.duration))
    best = int(np.argmax(score))
    return {"scores": score, "worst": _opt(settling[best]), "worst_status": status[best], "worst_run": best + 1, "x0": xs[best]}


def first_reaching(scores: np.ndarray, level: float) -> int:
    """1-based index of the first evaluation whose score reaches ``level``.

    Parameters
    ----------
    scores : ndarray
        Scores in evaluation order.
    level : float
        Target.

    Returns
    -------
    int
        The index, or 0 if never reached.
    """
    hit = np.flatnonzero(np.asarray(scores) >= level)
    return int(hit[0]) + 1 if hit.size else 0


__all__ = ["falsify", "FalsifyResult", "random_scores", "cube_to_ball", "ball_to_cube", "scores_of", "first_reaching"]
