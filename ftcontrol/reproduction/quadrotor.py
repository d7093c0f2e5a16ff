"""Section 6.4: the quadrotor's translational dynamics under the five controllers.

Table 4 metrics over ``[metrics_from, T]`` (the problem sets ``metrics_from = 3`` s
via the settings; RMS after it), the figures of Section 6.4 (position tracking, tilt
commands from `symbolic.models.thrust_and_tilt`, FTDO output, triggering instants,
inter-event histogram), and `verification.check` in paper mode, whose failures show
that the Section 6.4 gains violate the paper's own conditions (errata F7).
"""
from __future__ import annotations

import numpy as np

from symbolic.models import thrust_and_tilt
from symbolic.problem.file import load_problem

from . import ablations, figures
from .artefacts import COMPARE_HEADER, Artefacts, comparison_rows, fmt, index_header, index_rows, progress, section
from .paper_values import PaperValue, values_for
from .runs import PAPER_CONTROLLERS, run

FIGURES = {
    "tracking": "helix tracking, x, y, z of every controller",
    "tilt": "proposed: thrust and roll/pitch commands from the applied force (limits dotted)",
    "observer": "proposed: FTDO estimate vs true lumped disturbance per axis",
    "triggering": "proposed: transmission rate (50 ms bins) and theta(t)",
    "inter_event_histogram": "inter-event times, DETM (proposed) vs static (set-ft)",
}


def _measured(abl: dict, pv: PaperValue) -> str:
    """The ablation run that names the measured cause of one gap, appended to `_reason` (empty without ablations)."""
    if not abl or pv.controller != "proposed" or pv.errata == "F3":
        return ""
    a = lambda key, unit, **ov: ablations.cause(abl, "proposed", key, unit, **ov)  # noqa: E731
    if pv.metric == "settling_time":
        return (f"; ablation: {a('settling_time', ' s')} with the +-0.4 rad tilt limit, "
                f"{a('settling_time', ' s', saturation_kind='norm')} with the thrust-norm limit only: our tilt limit "
                "causes most of this gap")
    if pv.metric in ("events", "update_reduction"):
        return (f"; ablation: {a('events', '')} events, {a('events', '', **{'trigger.error_units': 'physical'})} with the "
                f"hold error in force units, {a('events', '', **{'controller.singularity': 'raw'})} with the raw sig")
    return ""


def _reason(pv: PaperValue) -> str:
    """Why our value of one quadrotor number differs from the paper's."""
    k = pv.metric
    if pv.errata == "F3":
        return "one of Table 4's duplicated rows; they look like misplaced manipulator rows (F3)"
    if k == "settling_time":
        return "first time after which |e1| stays inside the settle band on all axes (criterion undeclared in the paper)"
    if k == "rms_error":
        return "RMS of the position error over [metrics_from, T], largest axis; the paper does not say how it aggregates the axes"
    if k == "peak_input":
        return "largest applied thrust ||u_pos|| (limited to 35 N together with the +-0.4 rad tilt)"
    if k == "energy":
        return "integral of the squared applied force norm, gravity compensation included (units undeclared in the paper)"
    if k in ("events", "update_reduction"):
        return "periodic: every sample transmits" if pv.controller in ("ft-cont", "finite-time", "smc-do") else \
            "event counts of the Section 6.4 trigger gains (which fail the paper's conditions, F7)"
    if k == "mean_inter_event":
        return "mean gap between ticks with a transmission"
    if k == "observer_convergence_time":
        return "|D - D-hat| within 5 % of sup|D| for good; n/a = never (B10)"
    return ""


def quadrotor(out, quick: bool = False, progress_bar: bool = True) -> dict:
    """Reproduce Section 6.4 and write its artefacts under ``out``.

    Parameters
    ----------
    out, quick, progress_bar
        As `ftcontrol.reproduction.run_experiment`; ``quick`` runs 5 s instead of 10 s.

    Returns
    -------
    dict
        ``{"metrics": ..., "ours": ..., "report": Path, "paper_check_ok": bool}``.
    """
    from verification.report import check

    art = Artefacts(out)
    problem = load_problem("quadrotor")
    duration = 5.0 if quick else float(problem.simulation.duration)
    results = {}
    for name in progress(PAPER_CONTROLLERS, len(PAPER_CONTROLLERS), "quadrotor runs", progress_bar):
        results[name], _ = run(problem, name, duration=duration, metrics_from=3.0)
    metrics = {n: r.metrics() for n, r in results.items()}
    art.json("metrics.json", metrics)
    ours = _ours(results, metrics)
    art.json("ours.json", ours)
    keys = ("settling_time", "rms_error", "peak_input", "energy", "events", "update_reduction", "mean_inter_event")
    header = ("controller", "settling [s]", "RMS e1 after 3 s, worst axis [m]", "peak thrust ||u_pos|| [N]", "energy [N^2 s]", "events",
              "update reduction [%]", "mean inter-event [s]")
    tabs = {"table4": (header, [(n, *[ours[f"{n}|{k}"] for k in keys]) for n in PAPER_CONTROLLERS]),
            "indices": (index_header("m", "N"), index_rows(metrics, ["x", "y", "z"], ["F_x", "F_y", "F_z"]))}
    paper_rep, corr_rep = check(problem, mode="paper"), check(problem)
    tabs["paper_conditions"] = (("id", "status", "requirement", "message"),
                                [(f.id, f.status, f.requirement, f.message) for f in paper_rep.failures])
    abl = ablations.ablate(problem, ablations.QUADROTOR, duration, compiled=False if quick else None, show=progress_bar,
                           metrics_from=3.0)
    art.json("ablations.json", abl)
    tabs["ablations"] = (ablations.header("m", "N"), ablations.rows(ablations.QUADROTOR, abl))
    for stem in ("table4", "indices", "paper_conditions", "ablations"):
        art.table(stem, *tabs[stem])
    ours["proposed|max_tilt"] = _figures(art, problem, results)
    art.json("ours.json", ours)
    lines = _report(problem, duration, quick, ours, abl, tabs, paper_rep, corr_rep)
    report = art.text("report.md", "\n".join(lines))
    return {"metrics": metrics, "ours": ours, "report": report, "paper_check_ok": paper_rep.ok}


def _ours(results: dict, metrics: dict) -> dict:
    """The numbers the report compares with the paper, keyed ``"controller|metric"``."""
    ours = {}
    for n, m in metrics.items():
        vals = {k: m[k] for k in ("settling_time", "energy", "events", "update_reduction", "mean_inter_event", "observer_convergence_time")}
        vals["rms_error"] = max(m["rms_error_after"])
        # The paper's "peak thrust ||F||" is the norm of the force vector, not the
        # largest component that the generic `peak_input` metric reports.
        vals["peak_input"] = float(np.linalg.norm(results[n].inputs, axis=0).max())
        ours.update({f"{n}|{k}": v for k, v in vals.items()})
    return ours


def _figures(art: Artefacts, problem, results: dict) -> float:
    """Write the figures of `FIGURES`; return the largest roll/pitch command of ``proposed`` [rad]."""
    sim = problem.simulation
    p = results["proposed"]
    idx = [ix[0] for ix in problem.plant.channel_state_index]
    labels = ["x", "y", "z"]
    art.figure(figures.tracking(results, idx, labels, "m", "Quadrotor: helix tracking (Section 6.4)"), "tracking")
    thrust, phi, theta = thrust_and_tilt(p.inputs.T)
    fig = _tilt_figure(p.time, thrust, phi, theta, float(sim.saturation[0]) if sim.saturation else None)
    art.figure(fig, "tilt")
    art.figure(figures.observer(p, labels, "m/s^2", "Quadrotor (proposed): FTDO estimate vs true D"), "observer")
    art.figure(figures.triggering({"proposed": p}, labels, "Quadrotor (proposed): transmission rate and theta"), "triggering")
    art.figure(figures.inter_event_histogram({"proposed": p, "set-ft": results["set-ft"]}, p.sample_time,
                                             "Quadrotor: inter-event times, DETM vs static trigger"), "inter_event_histogram")
    return float(np.max(np.abs(np.concatenate([phi, theta]))))


def _report(problem, duration: float, quick: bool, ours: dict, abl: dict, tabs: dict, paper_rep, corr_rep) -> list:
    """``report.md`` as lines."""
    sim = problem.simulation
    cmp_rows = comparison_rows(values_for("quadrotor"), ours, lambda pv: _reason(pv) + _measured(abl, pv))
    return [
        "# Quadrotor (Section 6.4): paper vs ftcontrol",
        "",
        f"Problem `quadrotor` (Section 6.4 gains), {fmt(duration)} s at {fmt(sim.sample_time * 1e3)} ms, thrust limit "
        f"{fmt(sim.saturation[0] if sim.saturation else None)} N, tilt limit {fmt(sim.tilt_limit)} rad, metrics over [3, T]." + (" **Quick run: shortened horizon.**" if quick else ""),
        "The *ours* column comes from `ours.json` (derived from `metrics.json`); the *paper* column from paper_values.py.",
        "",
        *section("The Section 6.4 gains fail the paper's own conditions", tabs["paper_conditions"],
                 f"`verification.check(problem, mode='paper')`: **{'OK' if paper_rep.ok else 'FAILED'}**, {len(paper_rep.failures)} "
                 f"failures (corrected mode: {'OK' if corr_rep.ok else 'FAILED'}). errata F7."),
        *section("Every number the paper reports, beside ours", (COMPARE_HEADER, cmp_rows)),
        *section("Table 4 for all controllers (ours)", tabs["table4"]),
        *section("Ablations: the measured cause of each difference", tabs["ablations"],
                 "Each row changes one modelling choice of the shipped problem, everything else equal."),
        *section("Performance indices (ours)", tabs["indices"],
                 "Over [3 s, T] except the overshoot (whole run); definitions in `ftcontrol.simulation.metrics`."),
        f"Largest roll/pitch command of `proposed` (from `thrust_and_tilt` of the applied force): {fmt(ours['proposed|max_tilt'])} rad.",
        "",
        "## Figures",
        "",
        *[f"- `{stem}.png` / `{stem}.pdf`: {cap}" for stem, cap in FIGURES.items()],
        "",
    ]


def _tilt_figure(time, thrust, phi, theta, limit):
    plt = figures._plt()
    fig, ax = plt.subplots(2, 1, figsize=(7.5, 4.6), sharex=True, constrained_layout=True)
    ax[0].plot(time, thrust, color="C0", lw=0.9, label="thrust |u_pos|")
    if limit is not None:
        ax[0].axhline(limit, color="k", ls=":", lw=1, label=f"limit {limit:g} N")
    ax[0].set_ylabel("thrust [N]")
    ax[0].legend(loc="upper right", fontsize="small")
    ax[0].grid(True, alpha=0.3)
    ax[1].plot(time, phi, lw=0.9, label="roll command phi_d")
    ax[1].plot(time, theta, lw=0.9, label="pitch command theta_d")
    for s in (-0.4, 0.4):  # the paper's tilt range (Section 6.4 setting), for reference
        ax[1].axhline(s, color="k", ls=":", lw=1)
    ax[1].set_ylabel("tilt command [rad]")
    ax[1].legend(loc="upper right", fontsize="small")
    ax[1].grid(True, alpha=0.3)
    ax[1].set_xlabel("time t [s]")
    fig.suptitle("Quadrotor (proposed): thrust and tilt commands")
    return fig


__all__ = ["FIGURES", "quadrotor"]
