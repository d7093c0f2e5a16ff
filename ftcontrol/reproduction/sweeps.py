"""Table 6 (network delay) and Figure 2 (DETM parameters) on the manipulator.

Delay and trigger gains are compile-time constants of the engine step, so each grid
point is its own compiled loop (cached on disk by content hash; each run then costs
a few tens of milliseconds). One parameter is swept at a time, the others stay at
Table 3's values.
"""
from __future__ import annotations

import numpy as np

from symbolic.problem.file import load_problem

from . import ablations, figures
from .artefacts import COMPARE_HEADER, Artefacts, comparison_rows, fmt, index_header, index_rows, markdown_table, progress, section
from .paper_values import DELAYS_MS, PaperValue, values_for
from .runs import run

#: Figure 2's grids.
GRIDS = {"eta": (0.1, 0.2, 0.3, 0.4, 0.5), "sigma": (0.02, 0.05, 0.1, 0.2, 0.5), "mu": (0.5, 1.0, 2.0, 3.0, 5.0)}


def delay_reason(pv: PaperValue) -> str:
    """Why our delay-sweep number differs from the paper's.

    Parameters
    ----------
    pv : PaperValue
    """
    if pv.metric.endswith("_increase_0_to_5ms"):
        return "percent change of the joint's RMS error from 0 to 5 ms delay in this sweep (100 (RMS_5 / RMS_0 - 1))"
    if pv.metric.startswith("rms"):
        base = "RMS of e1 after metrics_from (the paper's window is undeclared)"
        return base + ("; at zero delay the paper's Table 6 and Table 5 disagree (F2)" if pv.metric.endswith("@0ms") else "")
    if pv.metric.startswith("events") or pv.metric.startswith("update"):
        return "Girard's theta sign (errata D1, D2); the paper's event counts are inconsistent (errata F1)"
    if pv.metric == "min_inter_event":
        return "intervals on a 1-sample grid are whole multiples of the sample time (F5)"
    return ""


def delay_sweep(out, quick: bool = False, progress_bar: bool = True) -> dict:
    """Table 6: ``proposed`` with a one-way delay of 0..5 samples.

    Parameters
    ----------
    out, quick, progress_bar
        As `ftcontrol.reproduction.run_experiment`; ``quick`` runs 4 s and the delays
        0, 2, 5 ms only.

    Returns
    -------
    dict
        ``{"metrics": ..., "ours": ..., "report": Path}``.
    """
    art = Artefacts(out)
    problem = load_problem("manipulator")
    dt = float(problem.simulation.sample_time)
    duration = 4.0 if quick else float(problem.simulation.duration)
    delays = (0, 2, 5) if quick else DELAYS_MS
    metrics = {}
    for d in progress(delays, len(delays), "delay sweep", progress_bar):
        r, _ = run(problem, "proposed", duration=duration, delay=round(d * 1e-3 / dt) * dt)
        metrics[f"proposed@{d}ms"] = r.metrics()
    ours = _delay_ours(metrics, delays)
    art.json("metrics.json", metrics)
    art.json("ours.json", ours)
    tabs = {"ablations": _delay_ablation(art, problem, duration, delays, quick)}
    header = ("delay [ms]", "RMS e1 q1 [rad]", "RMS e1 q2 [rad]", "events", "update reduction [%]", "min inter-event [s]", "status")
    rows = [(d, ours[f"proposed|rms_error_q1@{d}ms"], ours[f"proposed|rms_error_q2@{d}ms"], ours[f"proposed|events@{d}ms"],
             ours[f"proposed|update_reduction@{d}ms"], ours[f"proposed|min_inter_event@{d}ms"], metrics[f"proposed@{d}ms"]["status"]) for d in delays]
    tabs["table6"] = (header, rows)
    tabs["indices"] = (index_header("rad", "N m"), index_rows(metrics, ["q1", "q2"], ["tau1", "tau2"]))
    for stem in ("table6", "indices"):
        art.table(stem, *tabs[stem])
    art.figure(figures.sweep(list(delays), {"RMS e1 q1": [r[1] for r in rows], "RMS e1 q2": [r[2] for r in rows]}, "one-way delay tau_d [ms]",
                             f"RMS tracking error e1, t >= {fmt(problem.simulation.metrics_from)} s [rad]", "Manipulator: delay sweep (Table 6)", logy=True,
                             right=("events", [r[3] for r in rows], "events [-]")), "delay_sweep")
    paper = [pv for pv in values_for("delay") if "@" not in pv.metric or int(pv.metric.split("@")[1][:-2]) in delays]
    lines = _delay_report(duration, dt, quick, comparison_rows(paper, ours, delay_reason), tabs)
    return {"metrics": metrics, "ours": ours, "report": art.text("report.md", "\n".join(lines))}


def _delay_ours(metrics: dict, delays) -> dict:
    """The numbers the delay report compares with the paper, keyed ``"proposed|metric@<d>ms"``."""
    ours = {}
    for d in delays:
        m = metrics[f"proposed@{d}ms"]
        ours.update({f"proposed|rms_error_q1@{d}ms": m["rms_error_after"][0], f"proposed|rms_error_q2@{d}ms": m["rms_error_after"][1],
                     f"proposed|events@{d}ms": m["events"], f"proposed|update_reduction@{d}ms": m["update_reduction"],
                     f"proposed|min_inter_event@{d}ms": m["min_inter_event"]})
    ours["proposed|min_inter_event"] = min(v for k, v in ours.items() if k.startswith("proposed|min_inter_event@") and v is not None)
    # The text's relative claims about the largest delay, from the same runs (percent).
    for q in ("q1", "q2"):
        first, last = ours.get(f"proposed|rms_error_{q}@0ms"), ours.get(f"proposed|rms_error_{q}@{delays[-1]}ms")
        ours[f"proposed|rms_{q}_increase_0_to_5ms"] = 100.0 * (last / first - 1.0) if first and last is not None and delays[-1] == 5 else None
    return ours


def _delay_ablation(art: Artefacts, problem, duration: float, delays, quick: bool) -> tuple:
    """Is the event budget stable under delay because of our patch of sig? Writes its JSON and table."""
    dt = float(problem.simulation.sample_time)
    abl = {d: ablations.ablate(problem, ablations.DELAY_LAWS, duration, compiled=False if quick else None,
                               delay=round(d * 1e-3 / dt) * dt) for d in (delays[0], delays[-1])}
    art.json("ablations.json", {f"{d}ms": v for d, v in abl.items()})
    header = ("law", "settings", f"events at {delays[0]} ms", f"events at {delays[-1]} ms", "change [%]",
              f"worst RMS e1 at {delays[0]} ms [rad]", f"worst RMS e1 at {delays[-1]} ms [rad]")
    rows = []
    for v in ablations.DELAY_LAWS:
        a, b = abl[delays[0]][v.key], abl[delays[-1]][v.key]
        rows.append((v.label, ", ".join(f"{k} = {x}" for k, x in v.overrides.items()) or "-", a["events"], b["events"],
                     100.0 * (b["events"] / a["events"] - 1.0), a["rms_after"], b["rms_after"]))
    art.table("ablations", header, rows)
    return header, rows


def _delay_report(duration: float, dt: float, quick: bool, cmp_rows: list, tabs: dict) -> list:
    """The delay sweep's ``report.md`` as lines."""
    return [
        "# Delay sweep (Table 6): paper vs ftcontrol",
        "",
        f"`proposed` on the manipulator, {fmt(duration)} s, delay a whole number of {fmt(dt * 1e3)} ms samples." + (" **Quick run.**" if quick else ""),
        "",
        markdown_table(COMPARE_HEADER, cmp_rows),
        "",
        *section("Ours", tabs["table6"]),
        *section("Ablation: the event budget under delay, patched vs raw sig", tabs["ablations"],
                 "The paper's claim of a stable event budget under delay, tested with and without our patch of sig (errata R5)."),
        *section("Performance indices (ours)", tabs["indices"]),
        "Figure: `delay_sweep.png` / `.pdf` (RMS per joint and events against the delay).",
        "",
    ]


def detm_sweep(out, quick: bool = False, progress_bar: bool = True) -> dict:
    """Figure 2: events and RMS of ``proposed`` over the eta, sigma and mu grids.

    Parameters
    ----------
    out, quick, progress_bar
        As `ftcontrol.reproduction.run_experiment`; ``quick`` runs 4 s and the grid
        ends only.

    Returns
    -------
    dict
        ``{"metrics": ..., "rows": ..., "report": Path}``.
    """
    art = Artefacts(out)
    problem = load_problem("manipulator")
    duration = 4.0 if quick else float(problem.simulation.duration)
    grids = {k: (v[0], v[-1]) for k, v in GRIDS.items()} if quick else GRIDS
    jobs = [(k, v) for k, vals in grids.items() for v in vals]
    metrics, rows = {}, []
    for k, v in progress(jobs, len(jobs), "DETM sweep", progress_bar):
        r, _ = run(problem, "proposed", duration=duration, **{f"trigger.{k}": float(v)})
        m = r.metrics()
        metrics[f"proposed[{k}={v:g}]"] = m
        rows.append((k, v, m["events"], m["update_reduction"], m["rms_error_after"][0], m["rms_error_after"][1], m["settling_time"]))
    art.json("metrics.json", metrics)
    header = ("parameter", "value", "events", "update reduction [%]", "RMS e1 q1 [rad]", "RMS e1 q2 [rad]", "settling [s]")
    art.table("detm_sweep", header, rows)
    art.figure(_sweep_figure(rows, grids, float(problem.simulation.metrics_from)), "detm_sweep")
    lines = [
        "# DETM parameter sweep (Figure 2)",
        "",
        f"`proposed` on the manipulator, {fmt(duration)} s, one parameter swept at a time. The paper gives this study as a figure "
        "only; it reports no number to compare." + (" **Quick run: grid ends only.**" if quick else ""),
        "",
        markdown_table(header, rows),
        "",
        "Figure: `detm_sweep.png` / `.pdf` (events against worst-joint RMS, points labelled by the swept value).",
        "",
    ]
    return {"metrics": metrics, "rows": rows, "report": art.text("report.md", "\n".join(lines))}


def _sweep_figure(rows: list, grids: dict, metrics_from: float):
    """Events against worst-joint RMS, one panel per swept parameter, both axes from zero.

    From zero, because the RMS changes by well under 1 % across the grids: a zoomed
    axis would draw that as a large effect. Point labels alternate above and below
    the curve so that neighbours do not overprint.
    """
    plt = figures._plt()
    fig, ax = plt.subplots(1, len(grids), figsize=(11.0, 3.8), sharey=True, constrained_layout=True)
    ax = np.atleast_1d(ax)
    for i, k in enumerate(grids):
        pts = [r for r in rows if r[0] == k]
        x, y = [r[2] for r in pts], [max(r[4], r[5]) for r in pts]
        ax[i].plot(x, y, "o-", color=f"C{i}", label=f"{k} swept (others Table 3)")
        for n, r in enumerate(pts):
            ax[i].annotate(f"{k} = {r[1]:g}", (x[n], y[n]), fontsize="x-small", xytext=(4, 8 if n % 2 == 0 else -14),
                           textcoords="offset points")
        ax[i].set_xlim(0.0, 1.15 * max(x))
        ax[i].set_ylim(0.0, 1.3 * max(max(r[4], r[5]) for r in rows))
        ax[i].set_xlabel("events [-]")
        ax[i].set_title(f"{k} swept", fontsize="medium")
        ax[i].grid(True, alpha=0.3)
    ax[0].set_ylabel(f"worst-joint RMS e1, t >= {metrics_from:g} s [rad]")
    fig.suptitle("Manipulator: DETM parameters, events vs RMS (Figure 2)")
    return fig


__all__ = ["GRIDS", "delay_sweep", "detm_sweep", "delay_reason"]
