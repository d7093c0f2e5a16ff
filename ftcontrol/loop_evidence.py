"""Numbers about the loop that runs, for `verification.check` (its sampled-data rows S2, S3, O8).

`verification` is numbers-only (no CasADi, no SymPy, no simulation), so the facts
that need the compiled loop are computed here and passed in as a plain dict:

* **at x0** (analytic, no compilation): the tracking error ``e_1(0)``, the last
  error ``e_n(0)``, the channel command ``v*(0)`` and ``g_n(x0)`` of every channel,
  from the control law evaluated once (CasADi VM, a few milliseconds);
* **the nominal run** (compiled, cached): the problem's own closed loop at its
  ``sample_time`` over ``simulation.duration`` -- status, fault time, settling
  time, peak ``|v*|``, when the input limit is active, and ``sup|D|``,
  ``sup|dD/dt|`` of the lumped disturbance along the run.

The nominal run is the same compiled engine as `ftcontrol.simulate` (so its C is
shared with a later simulation), and its numbers are cached on disk by
`problem_hash` in the compiled-loop cache directory.

>>> from ftcontrol.loop_evidence import loop_evidence     # doctest: +SKIP
>>> check(problem, sampled=loop_evidence(problem))        # doctest: +SKIP
"""
from __future__ import annotations

import json
import math
import os
from typing import Optional

import numpy as np

#: Bumped when the content of the evidence changes (old cache entries are ignored).
VERSION = 3


def _finite(x) -> Optional[float]:
    x = float(x)
    return x if math.isfinite(x) else None


def at_initial_state(problem, controller: str = "proposed", model=None) -> dict:
    """Errors and command at ``t = 0``, ``x = x0`` from the control law (no compilation).

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem; ``simulation.x0`` is the state.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.
    model : LoopModel, optional
        The loop of ``problem`` and ``controller``, already built (`ftcontrol.simulate`
        has it); default: built here.

    Returns
    -------
    dict
        ``channels``: one dict per channel with ``name``, ``e1``, ``en``, ``v_star``
        (the channel command ``v*_j(0)``) and ``g_n`` (``g_n(x0)``); non-finite
        values become None.
    """
    import casadi as ca

    from .simulation import engine_for

    # default: the loop of the engine `nominal_run` (and `ftcontrol.simulate`) uses, derived
    # once per structure; nothing is compiled for it (the engine compiles its run lazily)
    model = model if model is not None else engine_for(problem, controller).model
    x0 = np.asarray(model.x0, dtype=float)
    c0 = model.c_init(x0) if model.c_init is not None else ca.DM.zeros(model.nc, 1)
    v, e1, en, _ = (np.asarray(o, dtype=float).ravel() for o in model.law(0.0, x0, np.zeros(model.m), c0))
    g_n = np.asarray(model.observer_terms(0.0, x0)[2], dtype=float).ravel()
    names = [ch.name for ch in problem.plant.channels]
    return {"channels": [{"name": names[j], "e1": _finite(e1[j]), "en": _finite(en[j]), "v_star": _finite(v[j]), "g_n": _finite(g_n[j])}
                         for j in range(model.m)]}


def nominal_run(problem, controller: str = "proposed") -> dict:
    """The compiled nominal closed loop at the problem's sample time, summarised.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        Run from ``simulation.x0`` with nominal parameters for ``simulation.duration``.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.

    Returns
    -------
    dict
        ``status`` (``"ok"``, ``"diverged"``, ``"non-finite"``), ``message``,
        ``fault_time``, ``settling_time`` (None if never settled), ``duration``,
        ``final_error`` (largest ``|e_1|`` over channels at the last sample),
        ``peak_v_star``, ``saturated_at_start``, ``saturation_release`` (first
        time after which the limit is never active again, None if it is active at
        the end), ``saturated_at_end``, and ``sup_D``, ``sup_dD`` (per channel,
        along the healthy part of the run; None without a disturbance).
    """
    from .simulation import engine_for, make_result, problem_hash

    digest = problem_hash(problem)
    eng = engine_for(problem, controller, digest=digest)
    rec = eng.run(problem.simulation.x0)
    return run_summary(problem, make_result(problem, controller, eng.model, rec, digest=digest))


def run_summary(problem, res) -> dict:
    """The `nominal_run` numbers of a run already made (e.g. by `ftcontrol.simulate`).

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem the run simulates.
    res : ftcontrol.simulation.result.SimulationResult
        Its nominal run from ``simulation.x0``.

    Returns
    -------
    dict
        As `nominal_run`.
    """
    keep = res.time.size
    dt = float(res.sample_time)
    clipped = _limited(problem, np.asarray(res.inputs[:, :keep], dtype=float))
    s = problem.simulation
    kind = None if not s.saturation else getattr(s, "saturation_kind", "box")
    out: dict = {"limit_kind": kind, "status": res.status, "message": res.message, "fault_time": res.status_time, "duration": float(problem.simulation.duration),
                 "settling_time": None, "peak_v_star": None, "saturated_at_start": bool(clipped[:1].any()),
                 "saturated_at_end": bool(clipped[-1:].any()), "saturation_release": None, "sup_D": None, "sup_dD": None,
                 "final_error": None}
    if keep:
        e_end = np.asarray(res.e1, dtype=float)[:, keep - 1]
        out["final_error"] = _finite(np.max(np.abs(e_end))) if e_end.size and np.all(np.isfinite(e_end)) else None
        out["peak_v_star"] = _finite(np.max(np.abs(res.u_star))) if np.all(np.isfinite(res.u_star)) else None
    if res.status == "ok":
        st = res.metrics().get("settling_time")
        out["settling_time"] = None if st is None else _finite(max(np.atleast_1d(st)))
    if clipped.any() and not out["saturated_at_end"]:
        out["saturation_release"] = (int(np.flatnonzero(clipped)[-1]) + 1) * dt
    elif not clipped.any():
        out["saturation_release"] = 0.0
    if problem.disturbance_exprs and keep > 1:
        D = np.asarray(res.disturbance, dtype=float)
        if np.all(np.isfinite(D)):
            out["sup_D"] = [float(v) for v in np.max(np.abs(D), axis=1)]
            out["sup_dD"] = [float(v) for v in np.max(np.abs(np.diff(D, axis=1)), axis=1) / dt]
    return out


#: Relative tolerance of "at the limit": the saturation puts the applied input on the
#: boundary of the admissible set exactly when it acts (it is a projection onto that set).
LIMIT_TOL = 1e-9


def _limited(problem, u: np.ndarray) -> np.ndarray:
    """Per tick: is the input limit active, i.e. did the saturation change the command?

    Every limit here maps a command outside the admissible set onto its boundary
    and leaves one inside unchanged, so the limit acted at a tick exactly when the
    applied input lies on the boundary (within `LIMIT_TOL`): for ``"box"`` some
    ``|u_i| = s_i``; for ``"norm"`` ``||u|| = s_1``; for ``"thrust-tilt"`` the thrust
    ``T = ||u|| = s_1`` or a roll/pitch command ``|phi|``, ``|theta|`` (recovered from the
    force as the actuator does, `ftcontrol.simulation.actuator.saturate_thrust_tilt`)
    at ``tilt_limit``. Comparing the applied input with ``u*`` instead would count the
    trigger's held command (and a delay) as saturation.
    """
    s = problem.simulation
    u = np.asarray(u, dtype=float)
    if not s.saturation or u.size == 0:
        return np.zeros(u.shape[1] if u.ndim == 2 else 0, dtype=bool)
    lim = np.asarray(s.saturation, dtype=float).reshape(-1, 1)
    at = 1 - LIMIT_TOL
    kind = getattr(s, "saturation_kind", "box")
    if kind == "box":
        return np.any(np.abs(u) >= lim * at, axis=0)
    thrust = np.linalg.norm(u, axis=0)
    active = thrust >= float(lim[0, 0]) * at
    if kind == "thrust-tilt" and s.tilt_limit is not None:
        safe = np.where(thrust > 0, thrust, 1.0)
        phi = np.arcsin(np.clip(-u[1] / safe, -1.0, 1.0))
        theta = np.arctan2(u[0], u[2])
        tilt = float(s.tilt_limit) * at
        active |= (thrust > 0) & ((np.abs(phi) >= tilt) | (np.abs(theta) >= tilt))
    return active


def _cache_file(problem, controller: str):
    from .simulation.cache import cache_directory
    from .simulation import problem_hash

    root = cache_directory()
    if root is None:
        return None
    return root / f"evidence-v{VERSION}-{controller}-{problem_hash(problem)[:32]}.json"


def loop_evidence(problem, controller: str = "proposed", run: bool = True, result=None, model=None) -> dict:
    """The numbers `verification.check` takes as ``sampled=``: `at_initial_state` and `nominal_run`.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem as it will be simulated.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS`.
    run : bool
        Also run the compiled nominal loop (cached on disk by problem hash).
        Without it the report's sampled-data verdict rests on the analytic rows only.
    result : ftcontrol.simulation.result.SimulationResult, optional
        The nominal run, already made (`ftcontrol.explore` simulates anyway): its
        `run_summary` is used instead of running (or reading the cache) again.
    model : LoopModel, optional
        The loop, already built (see `at_initial_state`).

    Returns
    -------
    dict
        ``sample_time``, ``channels`` (see `at_initial_state`) and ``run`` (see
        `nominal_run`, or None).
    """
    ev = {"version": VERSION, "sample_time": float(problem.simulation.sample_time), **at_initial_state(problem, controller, model), "run": None}
    if not run:
        return ev
    if result is not None:
        ev["run"] = run_summary(problem, result)
        return ev
    path = _cache_file(problem, controller)
    if path is not None and path.is_file():
        try:
            ev["run"] = json.loads(path.read_text())
            return ev
        except (OSError, ValueError):
            pass
    ev["run"] = nominal_run(problem, controller)
    if path is not None:
        from symbolic.files import atomic_write

        try:
            data = json.dumps(ev["run"], allow_nan=False).encode()
            atomic_write(path, lambda fh: fh.write(data))
        except (OSError, ValueError):
            pass  # a cache that cannot be written costs a rerun, nothing else
    return ev


__all__ = ["loop_evidence", "at_initial_state", "nominal_run", "run_summary", "VERSION"]
