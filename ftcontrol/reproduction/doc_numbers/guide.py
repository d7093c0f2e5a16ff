"""Numbers of the user-guide pages (verification, tuning, models, simulation), computed.

The explanation and reproduction pages read `.registry`; the guide pages' numbers are
registered here and merged into `NUMBERS`: the falsification table and the tuning example
of ``docs/verification.md``, the bounds of the shipped examples, and the model constants
the models page derives. Everything runs the shipped problem files with the project's
own functions (`ftcontrol.falsify`, `ftcontrol.tuning`, `verification.check`).
"""
from __future__ import annotations

from functools import lru_cache

from . import quantities as q

#: The rows of the falsification table of docs/verification.md: problem, radius, runs (seed 0).
FALSIFY_ROWS = {
    "manip05": ("manipulator", 0.5, 256),
    "manip2": ("manipulator", 2.0, 64),
    "example": ("examples/example.toml", 0.5, 256),
    "pendulum": ("examples/pendulum.toml", 0.5, 256),
    "chain4": ("examples/chain4.toml", 0.5, 256),
}


@lru_cache(maxsize=None)
def falsify_row(row: str) -> dict:
    """`ftcontrol falsify PROBLEM --radius R --runs N --seed 0 --compare-random` of one table row.

    Parameters
    ----------
    row : str
        A key of `FALSIFY_ROWS`.

    Returns
    -------
    dict
        ``worst``, ``worst_run`` (first run reaching it), ``random``, ``random_run``
        (Monte Carlo of the same runs and seed), ``bound`` (T*) and ``release`` (when the
        input limit releases on the worst run, NaN if it is not active at t = 0).
    """
    from ...falsify import falsify, first_reaching, random_scores

    name, radius, runs = FALSIFY_ROWS[row]
    problem = q.shipped(name)
    res = falsify(problem, radius=radius, runs=runs, seed=0)
    mc = random_scores(problem, radius, runs, 0)
    release = res.bound.get("limit_active_until")
    return {"worst": res.settling_time, "worst_run": first_reaching(res.scores, res.score), "random": mc["worst"],
            "random_run": mc["worst_run"], "bound": res.bound["value"], "release": float("nan") if release is None else release}


@lru_cache(maxsize=None)
def smallest_budget(name: str, refused: float) -> float:
    """The smallest settling-time budget `ftcontrol tune` accepts after refusing ``refused``."""
    from ...tuning import smallest_budget as search

    return search(q.shipped(name), refused)


#: The controllers of the comparison table of docs/simulation.md.
COMPARED = ("proposed", "set-ft", "ft-cont", "finite-time", "smc-do")


@lru_cache(maxsize=None)
def controller_metrics(controller: str) -> dict:
    """`SimulationResult.metrics` of one controller on the shipped manipulator (compiled, as `simulate` runs)."""
    from ..runs import run

    return run(q.shipped("manipulator"), controller)[0].metrics()


@lru_cache(maxsize=None)
def manipulator_disturbance_sups() -> dict:
    """``sup |D_j|`` of ``D = M(q)^-1 d`` with Eq. 48's ``d(t)`` on the shipped manipulator, ``t`` in ``[0, 10]`` s.

    Returns
    -------
    dict
        ``reference``: along ``q = (sin t, cos t)`` (the reference trajectory);
        ``worst``: over every configuration (``D`` depends on ``q2`` only, gridded on
        ``[-pi, pi]`` in 0.5 degree steps); ``raw``: ``sup |d_j|`` of the torques themselves.
        Each a pair (joint 1, joint 2).
    """
    import numpy as np

    from symbolic.codegen.laws import expr_function

    problem = q.shipped("manipulator")
    plant = problem.plant
    d_symbols = list(plant.disturbances)
    t = np.arange(0.0, float(problem.simulation.duration) + 1e-12, float(problem.simulation.sample_time))
    torque = expr_function("d", list(problem.disturbance_exprs), {"t": [plant.time], "x": list(plant.states)}, plant.parameters)
    lumped = expr_function("D", list(plant.lumped_disturbance), {"x": list(plant.states), "d": d_symbols}, plant.parameters)
    d = np.array(torque.map(t.size)(t[None, :], np.zeros((len(plant.states), t.size))))
    x_ref = np.vstack([np.sin(t), np.cos(t), np.cos(t), -np.sin(t)])
    reference = np.max(np.abs(np.array(lumped.map(t.size)(x_ref, d))), axis=1)
    # D is linear in d: D_j(q2, t) = A_j1(q2) d_1(t) + A_j2(q2) d_2(t); A from unit torques.
    q2 = np.linspace(-np.pi, np.pi, 721)
    x = np.zeros((len(plant.states), q2.size))
    x[2] = q2
    columns = [np.array(lumped.map(q2.size)(x, np.tile(unit[:, None], (1, q2.size)))) for unit in np.eye(2)]
    worst = [np.max(np.abs(np.outer(columns[0][j], d[0]) + np.outer(columns[1][j], d[1]))) for j in (0, 1)]
    return {"reference": tuple(reference), "worst": tuple(worst), "raw": tuple(np.max(np.abs(d), axis=1))}


def _n(compute, fmt, what, slow=False):
    from .registry import Number

    return Number(compute, fmt, what, slow)


def numbers() -> dict:
    """The guide pages' keys -> `Number`."""
    out = {"tune.example_smallest": _n(lambda: smallest_budget("examples/example.toml", 0.001), ".3g",
                                       "smallest budget tune accepts for examples/example.toml at 1 ms [s]", True)}
    out["export.float_time_min"] = _n(lambda: 2**22 * q.shipped("manipulator").simulation.sample_time / 60, ".2g",
                                      "2^22 ticks of 1 ms in minutes (where a float time base starts to skip ticks)")
    for kind, what in (("reference", "along the reference"), ("worst", "over all configurations"), ("raw", "of the torque d itself")):
        for j in (0, 1):
            out[f"models.supD.{kind}{j + 1}"] = _n(lambda k=kind, j=j: manipulator_disturbance_sups()[k][j], ".3g" if kind == "raw" else ".4g",
                                                   f"sup |D_{j + 1}| {what}, manipulator, Eq. 48")
    for c in COMPARED:
        m = lambda c=c: controller_metrics(c)  # noqa: E731
        out[f"sim.{c}.events"] = _n(lambda m=m: m()["events"], "d", f"{c}: events, manipulator", True)
        out[f"sim.{c}.settling"] = _n(lambda m=m: m()["settling_time"], ".4g", f"{c}: settling time [s]", True)
        out[f"sim.{c}.energy"] = _n(lambda m=m: m()["energy"], ".4g", f"{c}: energy", True)
        for j in (0, 1):
            out[f"sim.{c}.rms{j + 1}"] = _n(lambda m=m, j=j: m()["rms_error_after"][j], "sci2", f"{c}: RMS e1 of joint {j + 1} after 3 s [rad]", True)
    for row, (name, radius, runs) in FALSIFY_ROWS.items():
        label = f"{name}, R = {radius:g}, N = {runs}"
        for key, fmt, what in (("worst", ".4g", "falsify: worst settling time [s]"), ("worst_run", "d", "falsify: run first reaching it"),
                               ("random", ".4g", "Monte Carlo: worst settling time [s]"), ("random_run", "d", "Monte Carlo: run first reaching it"),
                               ("bound", ".4g", "T* [s]"), ("release", ".4g", "input limit active until [s]")):
            out[f"fz.{row}.{key}"] = _n(lambda r=row, k=key: falsify_row(r)[k], fmt, f"{what} ({label})", True)
    return out


__all__ = ["FALSIFY_ROWS", "falsify_row", "smallest_budget", "numbers"]
