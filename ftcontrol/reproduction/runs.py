"""Running controllers for the reproduction and deriving the numbers the report compares.

`run` simulates one controller (with overrides) and returns the result with the
problem it actually ran; `commanded_inputs` evaluates the physical command
``u = Phi(t, x, u*)`` the law asked for (before hold and saturation) along a
trajectory with a mapped CasADi Function, not a Python loop.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..controllers import CONTROLLERS
from ..simulation.result import SimulationResult
from ..simulation import apply_overrides, engine_for, simulate

#: The paper-sign variant of ``proposed`` is listed under this name.
PAPER_SIGN = "proposed-paper-sign"

#: The schemes the paper's Tables 4 and 5 compare, fixed here: a baseline registered
#: later in `ftcontrol.controllers` is simulated by `ftcontrol simulate --controller`,
#: but it is not a row of the paper's tables.
PAPER_CONTROLLERS = ("proposed", "ft-cont", "finite-time", "set-ft", "smc-do")


def run(problem, name: str, **overrides) -> tuple[SimulationResult, object]:
    """Simulate ``name`` (a registered controller or `PAPER_SIGN`) on ``problem``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    name : str
        A name of `ftcontrol.controllers.CONTROLLERS`, or `PAPER_SIGN` (``proposed``
        with the paper's Eq. (28) theta sign).
    **overrides
        Passed to `ftcontrol.simulate`.

    Returns
    -------
    (SimulationResult, Problem)
        The result and the problem after the overrides (what actually ran).
    """
    controller = name
    if name == PAPER_SIGN:
        controller = "proposed"
        overrides = {**overrides, "trigger.sign": "paper"}
    overrides.setdefault("verify", False)
    result = simulate(problem, controller, **overrides)
    engine_opts = {k: v for k, v in overrides.items() if k not in ("verify", "seed")}
    ran, _ = apply_overrides(problem, engine_opts)
    return result, ran


def commanded_inputs(problem, controller: str, result: SimulationResult) -> np.ndarray:
    """Physical inputs ``Phi(t, x, u*)`` the law commanded at each tick (unheld, unsaturated).

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem the run used (second value of `run`).
    controller : str
        Registered controller name.
    result : SimulationResult
    """
    controller = "proposed" if controller == PAPER_SIGN else controller
    model = engine_for(problem, controller).model
    N = result.time.size
    fn = model.input_map.map(N)
    return np.asarray(fn(result.time[None, :], result.states, result.u_star))


def steady_state_error(result: SimulationResult) -> Optional[float]:
    """``max_j max_{t >= metrics_from} |e_1j|``: the steady-state error band the run reaches.

    Parameters
    ----------
    result : SimulationResult
    """
    keep = result.time >= result.metrics_from - 1e-12
    if not keep.any():
        return None
    return float(np.max(np.abs(result.e1[:, keep])))


def observer_error(result: SimulationResult) -> dict:
    """Accuracy of the disturbance estimate after ``metrics_from``, per channel.

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    dict
        ``sup_D``, ``sup_error``, ``rms_D``, ``rms_error`` (lists, one per channel).
    """
    keep = result.time >= result.metrics_from - 1e-12
    D, e = result.disturbance[:, keep], (result.disturbance - result.dhat)[:, keep]
    return {
        "sup_D": np.max(np.abs(D), axis=1).tolist(),
        "sup_error": np.max(np.abs(e), axis=1).tolist(),
        "rms_D": np.sqrt(np.mean(D ** 2, axis=1)).tolist(),
        "rms_error": np.sqrt(np.mean(e ** 2, axis=1)).tolist(),
    }


__all__ = ["CONTROLLERS", "PAPER_CONTROLLERS", "PAPER_SIGN", "run", "commanded_inputs", "steady_state_error", "observer_error"]
