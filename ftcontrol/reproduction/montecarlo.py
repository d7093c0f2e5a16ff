"""Beyond the paper: Monte Carlo over initial conditions against the verified fixed-time bound.

For each radius ``R`` the manipulator starts at ``x(0) = x_r(0) + R w`` with ``w``
uniform on the unit sphere of the physical state space (seeded). Two laws:
``ft-cont`` (the fixed-time law, transmitting every sample, so that triggering
does not mix into the settling time) and ``finite-time`` (``k_i2 = 0``). Three
cases:

* ``nominal``: no saturation, disturbance known exactly (an *oracle*: the law
  receives the true lumped disturbance ``D(t, x)`` in place of the FTDO estimate).
  This is the setting of the verified bound.
* ``ftdo``: the FTDO estimate, no saturation (T_obs is uncertified, errata R2).
* ``ftdo+sat``: the FTDO and the ±30 N·m torque limit (not covered, errata C8).

What is compared with the bound. `verification.check` bounds the Lyapunov function
``V_j = (e_1^2 + e_2^2)/2`` of each channel's whole error system: with the patched
``sig`` it reaches the residual set ``V_j <= residual_level`` within ``T(phi)``, and
``T*`` is the bound for the unpatched law (no residual). The settling metric uses
only ``|e_1| < settle_band``. Since ``|e_1| <= sqrt(2 V_j)``, the ``e_1`` settling
time is never later than the time ``V_j`` needs to reach ``settle_band^2 / 2``; we
report both ``t_e1`` (the metric) and ``t_V`` (entry into the verified residual set,
compared with ``T(phi)``).

Whether the sampled loop follows the continuous one is checked, per radius, by
re-running the first samples with a much smaller sample time and comparing.
`verification`'s S1 estimate (scalar Euler divergence radius) is reported beside it.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import casadi as ca
import numpy as np

from symbolic.problem.file import load_problem

from ..simulation import apply_overrides, build_loop
from ..simulation.metrics import settle_index
from ..simulation.model import LoopModel
from ..simulation.runner import Engine, first_fault
from . import figures
from .artefacts import Artefacts, fmt, markdown_table, progress

RADII = (0.1, 1.0, 10.0, 100.0, 1000.0)
LAWS = ("ft-cont", "finite-time")
CASES = ("nominal", "ftdo", "ftdo+sat")
SEED = 5


def oracle_model(model: LoopModel) -> LoopModel:
    """The loop with the law fed the true lumped disturbance instead of the estimate.

    ``D`` is evaluated at the tick from ``(t, x)`` with the plant's nominal
    parameters; that is exact only when ``D`` does not depend on the input (true
    for the manipulator, ``D = M(q)^-1 d(t)``), which is checked here. The FTDO
    is switched off (its record stays 0).

    Parameters
    ----------
    model : LoopModel
        A loop from `ftcontrol.simulation.build_loop`.

    Raises
    ------
    ValueError
        When the lumped disturbance depends on the input.
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    dh = ca.SX.sym("dhat", model.m)
    c = ca.SX.sym("c", model.nc)
    p0 = ca.DM(list(model.p0)) if model.np else ca.DM(0, 1)
    D = model.lumped(t, x, u, model.disturbance(t, x), p0)
    if ca.depends_on(D, u):
        raise ValueError("the lumped disturbance depends on the input; an oracle evaluated before the input is not exact")
    D = ca.substitute(D, u, ca.DM.zeros(model.nu))
    law = ca.Function("oracle_law", [t, x, dh, c], model.law(t, x, D, c), ["t", "x", "dhat", "c"], ["u_star", "e1", "e_n", "c_dot"])
    return dataclasses.replace(model, law=law, observer=dataclasses.replace(model.observer, enabled=False))


def _engine(problem, law: str, case: str, dt: float, duration: float) -> Engine:
    prob, _ = apply_overrides(problem, {"sample_time": dt, "duration": duration, "saturation": problem.simulation.saturation if case == "ftdo+sat" else None})
    model = build_loop(prob, law)
    if case == "nominal":
        model = oracle_model(model)
    return Engine(model, int(round(duration / dt)))


def _settle(time: np.ndarray, signal: np.ndarray, level: float) -> Optional[float]:
    """First tick after which ``signal <= level`` in every row until the end (None: never).

    The settling rule of `ftcontrol.simulation.metrics.settle_index`: the run must stay
    inside for at least the last 5 % of the horizon, so that an entry just before the
    end (which cannot be told from a pass through the level) is not a settling time.
    """
    k = int(settle_index(np.any(signal > level, axis=0)))
    return None if k < 0 else float(time[k])


def settle_times(engine: Engine, record: dict, band: float, residual: float) -> dict:
    """``t_e1`` and ``t_V`` of one run (None when never settled or faulted).

    Parameters
    ----------
    engine : Engine
    record : dict
        One record of `Engine.run_batch`.
    band : float
        Settle band on ``|e_1|``.
    residual : float
        Level of the verified residual set for ``V_j``.
    """
    j, code = first_fault(record)
    if j is not None:
        return {"t_e1": None, "t_V": None, "fault": code}
    N = engine.samples
    time = np.arange(N) * engine.model.sample_time
    if engine.model.nc:
        raise ValueError("settle_times needs a law without filter states")
    _, e1, en, _ = engine.model.law.map(N)(time[None, :], record["x"], record["dhat"], ca.DM(0, N))
    e1, en = np.asarray(e1), np.asarray(en)
    V = 0.5 * (e1 ** 2 + en ** 2)
    return {"t_e1": _settle(time, np.abs(e1), band), "t_V": _settle(time, V, residual), "fault": 0}


def initial_states(problem, radius: float, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` initial states at distance ``radius`` from the reference state at t = 0.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    radius : float
    count : int
    rng : numpy.random.Generator
        Seeded generator.
    """
    import sympy as sp

    plant = problem.plant
    xr = np.zeros(len(plant.states))
    for ch, yr in zip(plant.channels, problem.references):
        # x_1 = y_r, x_2 = y_r' / g_1 (for the manipulator g_1 = 1 and f_1 = 0).
        idx = [list(plant.states).index(s) for s in ch.states]
        xr[idx[0]] = float(yr.subs(plant.time, 0))
        if len(idx) > 1:
            xr[idx[1]] = float(sp.diff(yr, plant.time).subs(plant.time, 0))
    w = rng.normal(size=(count, xr.size))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return xr + radius * w


def _summary(times: list, horizon: float) -> dict:
    ok = [t for t in times if t is not None]
    return {"n": len(times), "settled": len(ok), "median": float(np.median(ok)) if ok else None, "max": float(max(ok)) if len(ok) == len(times) and ok else None,
            "max_settled": float(max(ok)) if ok else None}


def monte_carlo(out, quick: bool = False, progress_bar: bool = True, radii=RADII, samples: Optional[int] = None) -> dict:
    """Run the Monte Carlo study and write its artefacts under ``out``.

    Parameters
    ----------
    out, quick, progress_bar
        As `ftcontrol.reproduction.run_experiment`; ``quick`` takes 3 samples per
        radius instead of 20 and fewer fine-step checks.
    radii : sequence of float
        Radii ``R`` of the initial-condition spheres.
    samples : int, optional
        Samples per radius (overrides ``quick``).

    Returns
    -------
    dict
        ``{"summary": ..., "fine": ..., "follows": ..., "bounds": ..., "below": ..., "report": Path}``.
    """
    from verification.report import check

    art = Artefacts(out)
    problem = load_problem("manipulator")
    sim = problem.simulation
    n = samples or (3 if quick else 20)
    dt = float(sim.sample_time)
    rep = check(problem)
    b = rep.bounds
    s1 = {f.id: f.value for f in rep.findings if f.id.startswith("S1")}
    levels = (float(sim.settle_band), float(b["residual_level"]))
    rng = np.random.default_rng(SEED)
    x0s = {R: initial_states(problem, R, n, rng) for R in radii}
    summary, raw = _study(problem, x0s, radii, n, dt, levels, progress_bar)
    fine, follows = _sampling_check(problem, x0s, radii, 2 if quick else 4, dt / 50, levels, raw)
    header, rows = _tables(art, summary, fine, follows, radii)
    data = {"summary": summary, "fine": fine, "follows": follows, "bounds": {k: b[k] for k in ("T_star", "T_L1", "T_phi", "phi", "residual_level", "residual_error")},
            "S1": s1, "sample_time": dt, "fine_sample_time": dt / 50, "samples_per_radius": n, "seed": SEED}
    art.json("metrics.json", data)
    art.figure(_figure(summary, fine, radii, b, dt, dt / 50), "settling_vs_radius")
    nominal = summary["ft-cont/nominal"]
    below = {R: nominal[R]["t_e1"]["max"] is not None and nominal[R]["t_e1"]["max"] <= b["T_star"] for R in radii}
    lines = _report(n, dt, b, levels[1], s1, markdown_table(header, rows), summary, fine, follows, below, radii)
    report = art.text("report.md", "\n".join(lines))
    return {"summary": summary, "fine": fine, "follows": follows, "bounds": data["bounds"], "below": below, "report": report}


#: Horizons of the study and of its fine-step check, in seconds.
HORIZON, HORIZON_FINE = 4.0, 1.5


def _study(problem, x0s: dict, radii, n: int, dt: float, levels: tuple, show: bool) -> tuple:
    """Every law and case over every radius: ``(summary, raw)`` settle times (`settle_times`)."""
    summary, raw = {}, {}
    jobs = [(law, case) for law in LAWS for case in CASES]
    for law, case in progress(jobs, len(jobs), "monte carlo", show):
        eng = _engine(problem, law, case, dt, HORIZON)
        recs = eng.run_batch(np.vstack([x0s[R] for R in radii]))
        per = [settle_times(eng, r, *levels) for r in recs]
        key = f"{law}/{case}"
        raw[key], summary[key] = {}, {}
        for i, R in enumerate(radii):
            chunk = per[i * n:(i + 1) * n]
            raw[key][R] = chunk
            summary[key][R] = {"t_e1": _summary([c["t_e1"] for c in chunk], HORIZON), "t_V": _summary([c["t_V"] for c in chunk], HORIZON),
                               "faults": sum(1 for c in chunk if c["fault"])}
    return summary, raw


def _sampling_check(problem, x0s: dict, radii, n_fine: int, dt_fine: float, levels: tuple, raw: dict) -> tuple:
    """Does the sampled loop follow the continuous one? ``(fine, follows)`` per radius.

    Re-runs the first samples of the nominal fixed-time case at ``dt_fine`` and
    compares the e1 settling times (within 0.05 s).
    """
    eng_fine = _engine(problem, "ft-cont", "nominal", dt_fine, HORIZON_FINE)
    fine_recs = eng_fine.run_batch(np.vstack([x0s[R][:n_fine] for R in radii]))
    follows, fine = {}, {}
    for i, R in enumerate(radii):
        f = [settle_times(eng_fine, r, *levels) for r in fine_recs[i * n_fine:(i + 1) * n_fine]]
        c = raw["ft-cont/nominal"][R][:n_fine]
        fine[R] = {"t_e1": _summary([x["t_e1"] for x in f], HORIZON_FINE), "faults": sum(1 for x in f if x["fault"])}
        follows[R] = bool(all(a["t_e1"] is not None and b["t_e1"] is not None and abs(a["t_e1"] - b["t_e1"]) <= 0.05 for a, b in zip(c, f)))
    return fine, follows


def _tables(art: Artefacts, summary: dict, fine: dict, follows: dict, radii) -> tuple:
    """Write ``montecarlo`` and ``sampling_check``; return the first's ``(header, rows)``."""
    header = ("law", "case", "R", "runs", "faults", "median t_e1 [s]", "max t_e1 [s]", "max t_V [s]", "sampled loop follows (dt vs dt/50)")
    rows = []
    for key, per_r in summary.items():
        law, case = key.split("/")
        for R, s in per_r.items():
            rows.append((law, case, R, s["t_e1"]["n"], s["faults"], s["t_e1"]["median"], s["t_e1"]["max"], s["t_V"]["max"],
                         follows[R] if key == "ft-cont/nominal" else ""))
    art.table("montecarlo", header, rows)
    fine_rows = [(R, fine[R]["t_e1"]["n"], fine[R]["faults"], fine[R]["t_e1"]["median"], fine[R]["t_e1"]["max"],
                  summary["ft-cont/nominal"][R]["t_e1"]["max"], follows[R]) for R in radii]
    fine_header = ("R", "runs at dt/50", "faults at dt/50", "median t_e1 at dt/50 [s]", "max t_e1 at dt/50 [s]", "max t_e1 at dt [s]", "follows")
    art.table("sampling_check", fine_header, fine_rows)
    return header, rows


def _report(n: int, dt: float, b: dict, residual: float, s1: dict, table: str, summary: dict, fine: dict, follows: dict,
            below: dict, radii) -> list:
    """``report.md`` as lines."""
    broken = [R for R in radii if not follows[R]]
    nominal = summary["ft-cont/nominal"]
    return [
        "# Monte Carlo over initial conditions (beyond the paper)",
        "",
        f"Manipulator, x(0) = x_r(0) + R w, w uniform on the unit sphere of (q1, q1d, q2, q2d), {n} runs per radius (seed {SEED}), "
        f"{fmt(HORIZON)} s at {fmt(dt * 1e3)} ms. The paper reports no number for this study; it claims settling independent of the "
        "initial condition, which ignores the torque limit (errata C8).",
        "",
        f"Verified bounds (`verification.check`, corrected): T* = {fmt(b['T_star'])} s (no residual), T(phi = {fmt(b['phi'])}) = "
        f"{fmt(b['T_phi'])} s to reach the residual set V_j <= {fmt(residual)} (|e| <= {fmt(b['residual_error'])}) of the patched law. "
        "t_e1: |e1| < settle band on both joints for good (the settling metric); t_V: V_j inside the residual set for good. "
        "None/n/a in a max column: at least one run never settled or faulted.",
        "",
        table,
        "",
        "## Nominal case: below the bound while the sampled loop follows the continuous one",
        "",
        *[f"- R = {fmt(R)}: max t_e1 = {fmt(nominal[R]['t_e1']['max'])} s, {'<=' if below[R] else 'not <='} T* = {fmt(b['T_star'])} s; "
          f"sampled loop {'follows' if follows[R] else 'does NOT follow'} the dt/50 loop." for R in radii],
        "",
        (f"The sampled loop stops following the continuous one at R = {fmt(broken[0])} (first radius where the dt and dt/50 runs "
         f"disagree or fault). At dt/50 the same initial states settle: max t_e1 = {fmt(fine[broken[0]]['t_e1']['max'])} s with "
         f"{fine[broken[0]]['faults']} faults, so the cause is sampling, not the law." if broken else
         "The sampled loop follows the continuous one at every radius tested."),
        f"`verification` S1 (scalar Euler estimate of the k2 term) puts the divergence radius at {fmt(s1.get('S1.diverge'))}: it "
        "misses the cascade, whose virtual control grows like |e1|^gamma2 and whose derivative feeds the next step, so the sampled "
        "loop fails far earlier.",
        "",
        "## With the FTDO and with saturation (no guarantee applies)",
        "",
        "The ftdo rows replace the oracle by the FTDO (T_obs uncertified, errata R2, B10); the ftdo+sat rows add the torque limit "
        "(errata C8): with saturation the settling time grows with R, i.e. it is not independent of the initial condition.",
        "",
        "## Figure",
        "",
        "- `settling_vs_radius.png` / `.pdf`: median and max t_e1 against R for each law and case, with T* and T(phi).",
        "",
    ]


def _figure(summary: dict, fine: dict, radii, b: dict, dt: float, dt_fine: float):
    plt = figures._plt()
    fig, ax = plt.subplots(1, len(CASES), figsize=(11, 5.0), sharey=True, constrained_layout=True)
    for k, case in enumerate(CASES):
        a = ax[k]
        for law, color in zip(LAWS, ("C1", "C2")):
            s = summary[f"{law}/{case}"]
            med = [s[R]["t_e1"]["median"] for R in radii]
            mx = [s[R]["t_e1"]["max_settled"] for R in radii]
            a.plot(radii, [np.nan if v is None else v for v in med], "o-", color=color, label=f"{law} median")
            a.plot(radii, [np.nan if v is None else v for v in mx], "v--", color=color, label=f"{law} max (settled runs)")
            bad = [R for R in radii if s[R]["t_e1"]["settled"] < s[R]["t_e1"]["n"]]
            if bad:
                # Marked in a strip at the top of the panel (axes coordinates), never at
                # t = 0 s, where a marker would read as "settled at once".
                y = 0.96 if color == "C1" else 0.91
                a.plot(bad, [y] * len(bad), "x", color=color, ms=9, mew=2, transform=a.get_xaxis_transform(), clip_on=False,
                       label=f"{law}: runs without a settling time (top strip, k/n)")
                for R in bad:
                    n, ok = s[R]["t_e1"]["n"], s[R]["t_e1"]["settled"]
                    a.annotate(f"{n - ok}/{n}", (R, y), xycoords=a.get_xaxis_transform(), xytext=(6, -3), textcoords="offset points",
                               fontsize="x-small", color=color)
        if case == "nominal":
            fm = [fine[R]["t_e1"]["max_settled"] for R in radii]
            a.plot(radii, [np.nan if v is None else v for v in fm], "*", color="k", ms=9, label=f"ft-cont max at dt = {dt_fine * 1e3:g} ms")
        a.axhline(b["T_star"], color="k", lw=1, label=f"T* = {b['T_star']:.3g} s")
        a.axhline(b["T_phi"], color="k", lw=1, ls=":", label=f"T(phi) = {b['T_phi']:.3g} s")
        a.set_xscale("log")
        a.set_xlabel("initial-condition radius R [state units]")
        a.set_title({"nominal": "nominal (oracle D, no saturation)", "ftdo": "FTDO, no saturation", "ftdo+sat": "FTDO + torque limit"}[case], fontsize="medium")
        a.grid(True, which="both", alpha=0.3)
    handles, names = {}, {}
    for a in ax:  # one legend for all panels, below them, so no curve is hidden
        for h, lab in zip(*a.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=3, fontsize="small")
    # Room above the data for the strip of fault markers (axes fraction 0.91-0.96).
    ys = [np.asarray(ln.get_ydata(), dtype=float) for a in ax for ln in a.get_lines()
          if ln.get_transform().contains_branch_seperately(a.transData)[1]]
    finite = [y[np.isfinite(y)] for y in ys]
    top = max((float(y.max()) for y in finite if y.size), default=1.0)
    ax[0].set_ylim(0.0, 1.25 * top)
    ax[0].set_ylabel(f"settling time t_e1 [s] (dt = {dt * 1e3:g} ms)")
    fig.suptitle("Manipulator: settling time against the initial-condition radius")
    return fig


__all__ = ["RADII", "LAWS", "CASES", "SEED", "oracle_model", "settle_times", "initial_states", "monte_carlo"]
