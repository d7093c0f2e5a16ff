"""Sections 6.1-6.3: the two-link manipulator under five controllers and the paper's theta sign.

Writes under ``out/``: ``metrics.json`` (controller -> `SimulationResult.metrics`
keys), ``table5.{csv,md}``, ``trigger_sign.{csv,md}``, ``observer.{csv,md}``,
the figures (PNG + PDF), ``ours.json`` (the values of the report's "ours"
column) and ``report.md``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from symbolic.problem.file import load_problem

from . import ablations, figures, observer_search
from .artefacts import COMPARE_HEADER, Artefacts, comparison_rows, fmt, index_header, index_rows, markdown_table, progress, section
from .paper_values import PaperValue, values_for
from .runs import PAPER_CONTROLLERS, PAPER_SIGN, commanded_inputs, observer_error, run, steady_state_error

#: Names of the runs, in report order.
RUNS = (*PAPER_CONTROLLERS, PAPER_SIGN)
#: Figures this experiment writes (stems), with one-line captions.
FIGURES = {
    "tracking": "joint angles of every controller against the references",
    "errors": "tracking errors |e1| (log scale) with the settle band",
    "torques": "proposed: applied (held, saturated) vs commanded torques, first 2 s",
    "observer": "proposed: FTDO estimate vs the true lumped disturbance D = M(q)^-1 d",
    "triggering": "transmission rate (50 ms bins) and theta(t): Girard sign vs the paper's sign",
    "cumulative_events": "cumulative transmissions of every controller",
    "inter_event_histogram": "inter-event times, DETM (proposed) vs static (set-ft)",
    "observer_search": "FTDO gain search: error after 0.5 s over the gain grid, and the best gains' estimate in closed loop",
}


def ours_values(results: dict, duration: float) -> dict:
    """The numbers the report compares with the paper, keyed ``"controller|metric"``.

    Parameters
    ----------
    results : dict
        Run name -> `SimulationResult`.
    duration : float
        Simulated time in seconds (for ``energy_per_time``).

    Returns
    -------
    dict
        Derived only from each run's `SimulationResult.metrics` and trajectory:
        ``rms_error_q1/q2`` are ``rms_error_after`` per joint, ``steady_state_error``
        the largest ``|e1|`` after ``metrics_from``, ``energy_per_time`` the energy
        over the duration.
    """
    out = {}
    for name, r in results.items():
        m = r.metrics()
        vals = {k: m[k] for k in ("settling_time", "peak_input", "energy", "events", "update_reduction", "mean_inter_event",
                                   "min_inter_event", "observer_convergence_time")}
        vals["rms_error_q1"], vals["rms_error_q2"] = m["rms_error_after"][0], m["rms_error_after"][1]
        vals["steady_state_error"] = steady_state_error(r)
        vals["energy_per_time"] = m["energy"] / duration
        out.update({f"{name}|{k}": v for k, v in vals.items()})
    # The paper's relative claims, computed from the same runs (percent).
    def saving(a: str, b: str, key: str):
        x, y = out.get(f"{a}|{key}"), out.get(f"{b}|{key}")
        return None if x is None or not y else 100.0 * (1.0 - x / y)

    out["proposed|event_saving_vs_set_ft"] = saving("proposed", "set-ft", "events")
    out["proposed|event_saving_vs_set_ft_conclusion"] = out["proposed|event_saving_vs_set_ft"]
    out["proposed|energy_saving_vs_ft_cont"] = saving("proposed", "ft-cont", "energy")
    out["proposed|energy_saving_vs_smc_do"] = saving("proposed", "smc-do", "energy")
    return out


def _measured(abl: dict, pv: PaperValue) -> str:
    """The ablation run that names the measured cause of one gap, appended to `_reason` (empty without ablations)."""
    c, k = pv.controller, pv.metric
    if not abl:
        return ""
    a = lambda ctrl, key, unit, **ov: ablations.cause(abl, ctrl, key, unit, **ov)  # noqa: E731
    if k == "settling_time" and c in ("proposed", "ft-cont"):
        return (f"; ablation: with the FTDO fed the unsaturated command (observer.input = commanded) {c} settles at "
                f"{a(c, 'settling_time', ' s', **{'observer.input': 'commanded'})} instead of {a(c, 'settling_time', ' s')}: "
                "our choice of the applied input, which the theory requires, causes this gap")
    if k.startswith("rms_error") and c == "proposed":
        return (f"; ablation: worst-joint RMS {a(c, 'rms_after', ' rad')} with the 0.02 patch, "
                f"{a(c, 'rms_after', ' rad', **{'controller.patch_width': 0.005})} with 0.005, "
                f"{a(c, 'rms_after', ' rad', **{'controller.singularity': 'raw'})} raw: the patch width sets the residual error")
    if k in ("events", "update_reduction") and c == "proposed":
        return (f"; ablation: {a(c, 'events', '')} events in channel units, {a(c, 'events', '', **{'trigger.error_units': 'physical'})} "
                f"with the hold error in torque units, {a(c, 'events', '', **{'controller.singularity': 'raw'})} with the raw sig, "
                f"{a(c, 'events', '', **{'trigger.sign': 'paper'})} with the paper's theta sign")
    return ""


def _reason(pv: PaperValue) -> str:
    """Why our value of one manipulator number differs from the paper's."""
    c, k = pv.controller, pv.metric
    if k == "settling_time":
        return ("first time after which |e1| stays inside the settle band on both joints (the paper does not define its criterion); "
                "the transient is dominated by the torque limit, which the fixed-time bound does not cover (errata C8; `ftcontrol check` row S3)")
    if k.startswith("rms_error"):
        return "RMS of e1 after metrics_from (the paper's window is undeclared); the paper's Tables 5 and 6 disagree for the same setup (F2)"
    if k == "peak_input":
        return "largest applied torque; the law asks for far more than the limit at t = 0, so the applied peak sits at the limit (errata C8)"
    if k == "energy":
        return "integral of the squared applied torque norm over the run (N^2 m^2 s); the paper's units are undeclared (E2)"
    if k.startswith("event_saving"):
        return "percent fewer events than set-ft in the same run (100 (1 - N_proposed / N_set-ft))"
    if k.startswith("energy_saving"):
        return "percent less energy than the named baseline in the same run (100 (1 - E_proposed / E_baseline)); negative = more"
    if k == "energy_per_time_predicted":
        return "not computed: Lemma 2's bound omits the feedforward, the hold error and the Cauchy-Schwarz factor (E1)"
    if k == "energy_per_time":
        return "our energy divided by the duration; the paper's own Table 5 energy contradicts this text value (E2)"
    if k in ("events", "update_reduction"):
        if c in ("ft-cont", "finite-time"):
            return "periodic: every sample transmits"
        if c == "proposed":
            return ("the paper's own counts contradict each other (847 vs 1681, F1), and its trigger setup is not fully "
                    "stated; ours is Girard's theta sign (errata D1, D2) with Table 3's eta, sigma, mu (the paper's sign: see the trigger-sign table)")
        return "static trigger with the same eta; the paper's set-ft numbers sit in misplaced rows (F3)"
    if k == "mean_inter_event":
        return "mean gap between ticks with a transmission (whole multiples of the sample time)"
    if k == "observer_convergence_time":
        return ("first time after which |D - D-hat| stays within 5 % of sup|D|; n/a = never: with Table 3's gains and a "
                "time-varying D the FTDO error stays bounded away from zero (B7, B10, F8)")
    if k == "steady_state_error":
        return "largest |e1| over both joints after metrics_from"
    return ""


def _observer_study(problem, quick: bool, show: bool) -> tuple[list, dict]:
    """FTDO accuracy with Table 3's gains, with `verification.tune` gains, and with faster FTDO gains."""
    from verification.report import check
    from verification.tune import tune

    budget = check(problem).bounds["T_star"]
    tuned = tune(problem, budget).problem
    cases = {"Table 3 gains": (problem, {}), f"tuned controller gains (same T*)": (tuned, {}),
             "Table 3 gains, FTDO gains x10": (problem, {f"observer.{g}": 10 * getattr(problem.observer, g) for g in ("l1", "l2", "l3", "l4")})}
    rows, data = [], {}
    for label, (prob, ov) in progress(cases.items(), len(cases), "observer study", show):
        r, _ = run(prob, "proposed", duration=4.0 if quick else problem.simulation.duration, **ov)
        err = observer_error(r)
        gains = dict(k1=prob.controller.k1[0], k2=prob.controller.k2[0], k3=prob.controller.k3[0])
        data[label] = {**err, **gains, "observer_convergence_time": r.metrics()["observer_convergence_time"], "status": r.status}
        for j in range(len(err["sup_D"])):
            rows.append((label, f"q{j + 1}", gains["k1"], gains["k2"], err["sup_D"][j], err["sup_error"][j], err["rms_D"][j], err["rms_error"][j]))
    return rows, data


def manipulator(out, quick: bool = False, progress_bar: bool = True) -> dict:
    """Reproduce Sections 6.1-6.3 and write every artefact under ``out``.

    Parameters
    ----------
    out, quick, progress_bar
        As `ftcontrol.reproduction.run_experiment`; ``quick`` runs 4 s instead of the
        problem's 10 s (for tests), and the report says so.

    Returns
    -------
    dict
        ``{"metrics": ..., "ours": ..., "report": Path, "observer": ...}``.
    """
    art = Artefacts(out)
    problem = load_problem("manipulator")
    duration = 4.0 if quick else float(problem.simulation.duration)
    results, ran = {}, {}
    for name in progress(RUNS, len(RUNS), "manipulator runs", progress_bar):
        results[name], ran[name] = run(problem, name, duration=duration)
    metrics = {n: r.metrics() for n, r in results.items()}
    art.json("metrics.json", metrics)
    ours = ours_values(results, duration)
    art.json("ours.json", ours)
    tabs = _run_tables(art, results, ran, metrics, ours)
    obs_rows, obs_data = _observer_study(problem, quick, progress_bar)
    tabs["observer"] = _table(art, "observer", OBSERVER_HEADER, obs_rows)
    abl = ablations.ablate(problem, ablations.MANIPULATOR, duration, compiled=False if quick else None, show=progress_bar)
    art.json("ablations.json", abl)
    tabs["ablations"] = _table(art, "ablations", ablations.header("rad", "N m"), ablations.rows(ablations.MANIPULATOR, abl))
    grid, found = _observer_search(art, problem, duration, quick, metrics, tabs)
    _figures(art, problem, results, ran)
    lines = _report(problem, duration, quick, results, metrics, ours, abl, tabs) + _search_section(problem, grid, found, tabs)
    report = art.text("report.md", "\n".join(lines))
    return {"metrics": metrics, "ours": ours, "report": report, "observer": obs_data}


#: Header of the observer-accuracy table (`_observer_study`).
OBSERVER_HEADER = ("case", "joint", "k1", "k2", "sup |D|", "sup |D - D-hat|", "RMS D", "RMS (D - D-hat)")


def _table(art: Artefacts, stem: str, header: tuple, rows: list) -> tuple:
    """Write a table and keep ``(header, rows)`` for the report."""
    art.table(stem, header, rows)
    return header, rows


def _run_tables(art: Artefacts, results: dict, ran: dict, metrics: dict, ours: dict) -> dict:
    """Table 5 for every run, the trigger-sign comparison and the performance indices."""
    t5_keys = ("settling_time", "rms_error_q1", "rms_error_q2", "peak_input", "energy", "events", "update_reduction", "mean_inter_event")
    t5_header = ("controller", "settling [s]", "RMS e1 q1 [rad]", "RMS e1 q2 [rad]", "peak |tau| [N m]", "energy [N^2 m^2 s]",
                 "events", "update reduction [%]", "mean inter-event [s]")
    tabs = {"table5": _table(art, "table5", t5_header, [(n, *[ours[f"{n}|{k}"] for k in t5_keys]) for n in RUNS])}
    ts_header = ("run", "theta sign", "events", "update reduction [%]", "min theta", "samples with theta < 0", "settling [s]")
    ts_rows = []
    for n in ("proposed", PAPER_SIGN, "set-ft"):
        r = results[n]
        sign = ran[n].trigger.sign if n != "set-ft" else "none (static)"
        ts_rows.append((n, sign, metrics[n]["events"], metrics[n]["update_reduction"], float(r.theta.min()),
                        int(np.sum(np.any(r.theta < 0, axis=0))), metrics[n]["settling_time"]))
    tabs["trigger_sign"] = _table(art, "trigger_sign", ts_header, ts_rows)
    tabs["indices"] = _table(art, "indices", index_header("rad", "N m"), index_rows(metrics, ["q1", "q2"], ["tau1", "tau2"]))
    return tabs


def _observer_search(art: Artefacts, problem, duration: float, quick: bool, metrics: dict, tabs: dict) -> tuple:
    """The FTDO gain search (`observer_search.search`): its JSON, table and figure; ``(grid, found)``."""
    grid = (observer_search.A_GRID[::3], observer_search.B_GRID[::3]) if quick else (observer_search.A_GRID, observer_search.B_GRID)
    found = observer_search.search(problem, duration, grid=grid, compiled=False if quick else None)
    art.json("observer_search.json", {k: v for k, v in found.items() if k not in ("replay", "results", "base")})
    search_header = ("gains", "l1", "l2", "l3", "l4", "replayed error after 0.5 s [% of sup|D|]",
                     "closed-loop error after 0.5 s [% of sup|D|]", "settling [s]")
    o = problem.observer
    search_rows = [("Table 3", o.l1, o.l2, o.l3, o.l4, 100 * found["table3"]["replay_relative_error"],
                    100 * found["table3"]["closed_loop_relative_error"], metrics["proposed"]["settling_time"])]
    search_rows += [(f"best #{i + 1} (a = {b['a']:.3g}, b = {b['b']:.3g})", b["l1"], b["l2"], b["l3"], b["l4"],
                     100 * b["replay_relative_error"], 100 * b["closed_loop_relative_error"], b["settling_time"])
                    for i, b in enumerate(found["best"])]
    tabs["observer_search"] = _table(art, "observer_search", search_header, search_rows)
    art.figure(observer_search.figure(found), "observer_search")
    return grid, found


def _figures(art: Artefacts, problem, results: dict, ran: dict) -> None:
    """Write the figures of `FIGURES` except the observer search's."""
    sim = problem.simulation
    p = results["proposed"]
    idx = [ix[0] for ix in problem.plant.channel_state_index]
    labels = ["q1", "q2"]
    art.figure(figures.tracking(results, idx, labels, "rad", "Manipulator: joint tracking (Section 6.3)"), "tracking")
    art.figure(figures.errors(results, labels, "rad", "Manipulator: tracking errors", sim.settle_band), "errors")
    cmd = commanded_inputs(ran["proposed"], "proposed", p)
    art.figure(figures.inputs(p.time, p.inputs, cmd, ["tau1", "tau2"], "N m", "Manipulator (proposed): torques", _limit(sim),
                              t_max=2.0), "torques")
    art.figure(figures.observer(p, labels, "rad/s^2", "Manipulator (proposed): FTDO estimate vs true D = M(q)^-1 d"), "observer")
    art.figure(figures.triggering({"proposed": p, PAPER_SIGN: results[PAPER_SIGN]}, labels,
                                  "Manipulator: transmission rate and theta (Girard vs paper sign)"), "triggering")
    art.figure(figures.cumulative_events(results, "Manipulator: cumulative events"), "cumulative_events")
    art.figure(figures.inter_event_histogram({"proposed": p, "set-ft": results["set-ft"]}, p.sample_time,
                                             "Manipulator: inter-event times, DETM vs static trigger"), "inter_event_histogram")


def _limit(sim) -> Optional[float]:
    return float(sim.saturation[0]) if sim.saturation else None


def _report(problem, duration: float, quick: bool, results: dict, metrics: dict, ours: dict, abl: dict, tabs: dict) -> list:
    """``report.md`` up to the observer-search section, as lines."""
    sim = problem.simulation
    cmp_rows = comparison_rows(values_for("manipulator"), ours, lambda pv: _reason(pv) + _measured(abl, pv))
    p = results["proposed"]
    return [
        "# Manipulator (Sections 6.1-6.3): paper vs ftcontrol",
        "",
        f"Problem `manipulator` (Table 3 gains), {fmt(duration)} s at {fmt(sim.sample_time * 1e3)} ms, torque limit "
        f"{fmt(_limit(sim))} N m, q(0) = [{fmt(sim.x0[0])}, {fmt(sim.x0[2])}] rad." + (" **Quick run: shortened horizon; not the paper's setup.**" if quick else ""),
        "Every number in the *ours* column is computed by this run (`ours.json`, derived from `metrics.json`); the *paper* column "
        "is the paper's own (ftcontrol/reproduction/paper_values.py).",
        "",
        *section("Every number the paper reports, beside ours", (COMPARE_HEADER, cmp_rows)),
        *section("Table 5 for all runs (ours)", tabs["table5"]),
        *section("Ablations: the measured cause of each difference", tabs["ablations"],
                 "Each row changes one modelling choice of the shipped problem, everything else equal (same duration, gains, "
                 "disturbance). The reason column above quotes these runs."),
        *section("Performance indices (ours)", tabs["indices"],
                 "ISE, IAE and ITAE of e1 and the control total variation (the chattering index) over [metrics_from, T]; overshoot "
                 "past the reference after the first crossing, over the whole run (definitions: `ftcontrol.simulation.metrics`). "
                 "The paper reports none of them."),
        *section("Trigger sign: Girard vs the paper's Eq. (28)", tabs["trigger_sign"]),
        f"With the paper's sign theta goes negative (minimum {fmt(float(results[PAPER_SIGN].theta.min()))}), the threshold "
        f"sigma*theta + eta*e_n^2 drops below zero "
        f"and the loop transmits on more ticks than the static trigger ({metrics[PAPER_SIGN]['events']} vs {metrics['set-ft']['events']}); "
        f"with Girard's sign theta stays >= {fmt(float(p.theta.min()))} and the dynamic trigger transmits least "
        f"({metrics['proposed']['events']}). Errata D1, D2.",
        "",
        *section("Observer accuracy (after metrics_from)", tabs["observer"]),
        "`verification.tune` tunes the *controller* gains (here: the smallest gains with the same verified T*); the FTDO gains are "
        "unchanged, so its accuracy changes only through the trajectory. With a time-varying D and continuous injection the FTDO "
        "error is ultimately bounded, not zero (errata B7, B10): it cannot track D = M(q)^-1 d exactly with any finite gains, and "
        "faster gains shrink the residual (last rows).",
        "",
    ]


def _search_section(problem, grid: tuple, found: dict, tabs: dict) -> list:
    """``report.md`` from the observer-search section to the end, as lines."""
    from verification.report import check

    b = check(problem).bounds
    return [
        "## Beyond the paper: can the FTDO converge within 0.5 s?",
        "",
        f"The gains (l1, l2) = a (8, 5), (l3, l4) = b (10, 6) were searched on a {len(grid[0])} x {len(grid[1])} log grid: every "
        "candidate's Euler observer step, at the 1 kHz sample rate, replayed in one mapped CasADi Function over the signals "
        "of the shipped run; candidates inside Theorem 1's window for D_bar = sup|D| = "
        f"{fmt(found['D_bar'])} (errata B6); the best {len(found['best'])} then run in closed loop. "
        f"**{'Reachable' if found['reachable'] else 'Not reached'}**: the smallest closed-loop error after 0.5 s is "
        f"{fmt(100 * min([c['closed_loop_relative_error'] for c in found['best']] or [float('nan')]))} % of sup|D| "
        f"(band {fmt(100 * found['band'])} %); Table 3's gains leave {fmt(100 * found['table3']['closed_loop_relative_error'])} % "
        "and lie outside Theorem 1's window for this disturbance.",
        "",
        markdown_table(*tabs["observer_search"]),
        "",
        "## Verified bound and what it covers",
        "",
        f"`verification.check` (corrected): T* = {fmt(b['T_star'])} s, T_L1 = {fmt(b['T_L1'])} s, T(phi = {fmt(b['phi'])}) = "
        f"{fmt(b['T_phi'])} s for the error system after the observer has converged (T_obs uncertified). The bound assumes no "
        "saturation; here the torque limit is active from t = 0, so measured settling times are not covered by it (errata C8; `ftcontrol check` says so in row S3).",
        "",
        "## Figures",
        "",
        *[f"- `{stem}.png` / `{stem}.pdf`: {cap}" for stem, cap in FIGURES.items()],
        "",
    ]


__all__ = ["RUNS", "FIGURES", "manipulator", "ours_values"]
