"""Every number the paper reports about its simulations, with where it says it.

These are the *paper's* values, kept only for the "paper" column of ``report.md``;
ftcontrol never uses them as results. Each entry names its source (table, section)
and, where the number is inconsistent with the paper's own text or tables, the
errata item that explains the inconsistency (``docs/explanation/paper-errata.md``,
section F).

Units: seconds, radians, metres, N·m or N; energy is ``∫ ||u||^2 dt`` in the paper's
(undeclared) units; ``update_reduction`` in percent.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class PaperValue:
    """One reported number.

    Attributes
    ----------
    experiment : str
        ``"manipulator"``, ``"quadrotor"`` or ``"delay"``.
    controller : str
        Controller name in ftcontrol's registry (``proposed``, ``ft-cont``, ...).
    metric : str
        ftcontrol metric key the number corresponds to.
    value : float
        The paper's number.
    source : str
        Where the paper reports it.
    errata : str or None
        The errata item (docs/explanation/paper-errata.md) that concerns it, if any.
    note : str
        What the paper says, in its words, when that matters for the comparison.
    """

    experiment: str
    controller: str
    metric: str
    value: float
    source: str
    errata: Optional[str] = None
    note: str = ""


def _table(experiment, source, metrics, rows, errata=None):
    out = []
    for controller, values in rows.items():
        for metric, value in zip(metrics, values):
            if value is not None:
                out.append(PaperValue(experiment, controller, metric, value, source, errata))
    return out


_T5_METRICS = ("settling_time", "rms_error_q1", "rms_error_q2", "peak_input", "energy", "events", "update_reduction")
TABLE5 = _table(
    "manipulator",
    "Table 5",
    _T5_METRICS,
    {
        "proposed": (1.82, 0.0038, 0.0041, 27.3, 142.6, 847, 83.2),
        "ft-cont": (1.78, 0.0032, 0.0035, 28.1, 158.3, 10000, 0.0),
        "finite-time": (3.48, 0.0154, 0.0168, 24.6, 189.7, 10000, 0.0),
    },
)

MANIPULATOR_TEXT = [
    PaperValue("manipulator", "proposed", "events", 1681, "Section 6.5 text", "F1",
               "'produces 1681 triggering events' while Table 5 and the same paragraph say 847"),
    PaperValue("manipulator", "set-ft", "events", 3162, "Section 6.5 text", "F3"),
    PaperValue("manipulator", "proposed", "mean_inter_event", 5.9e-3, "Section 6.3 / Figure 5 text", "F1"),
    PaperValue("manipulator", "set-ft", "mean_inter_event", 5.2e-3, "Section 6.3 / Figure 5 text", "F4",
               "3162 events in 10 s give 3.16 ms, not 5.2 ms"),
    PaperValue("manipulator", "proposed", "energy_per_time", 315.5, "Section 6.3 'E_u/T = 3155/10'", "E2",
               "Table 5 gives energy 142.6 for the same controller"),
    PaperValue("manipulator", "proposed", "observer_convergence_time", 0.5, "Section 6.5, Figure 14 text", "B10"),
    PaperValue("manipulator", "proposed", "steady_state_error", 0.005, "Section 6.5 'within ±0.005 rad'", "F2"),
    PaperValue("manipulator", "ft-cont", "steady_state_error", 0.004, "Section 6.5 '±0.004 rad'"),
    PaperValue("manipulator", "proposed", "event_saving_vs_set_ft", 46.8, "Section 6.5 'cuts the update rate by an additional 46.8%'", "F1",
               "percent fewer events than SET-FT; 1 - 1681/3162 = 46.8 %, so it uses the 1681 count, not Table 5's 847"),
    PaperValue("manipulator", "proposed", "energy_saving_vs_ft_cont", 9.9, "Section 6.3 '9.9% lower than ... FT-Cont'", "F6"),
    PaperValue("manipulator", "proposed", "energy_saving_vs_smc_do", 6.0, "Section 6.3 '6% lower than that of SMC-DO'"),
    PaperValue("manipulator", "proposed", "energy_per_time_predicted", 315.0, "Section 6.3 'Lemma 2 ... predicted P_u ~ 315'", "E1",
               "Lemma 2's bound is wrong as stated (it omits the feedforward); ftcontrol does not evaluate it"),
    PaperValue("manipulator", "proposed", "event_saving_vs_set_ft_conclusion", 48.0, "Section 7 '48% fewer than the static event-trigger'"),
    PaperValue("manipulator", "finite-time", "steady_state_error", 0.02, "Section 6.5 '±0.02 rad'"),
]

_T4_METRICS = ("settling_time", "rms_error", "peak_input", "energy", "events", "update_reduction")
TABLE4 = _table(
    "quadrotor",
    "Table 4",
    _T4_METRICS,
    {
        "proposed": (0.254, 2.7e-4, 20.7, 3143.8, 1638, 83.6),
        "ft-cont": (0.232, 2.4e-4, 22.4, 3138.2, 10000, 0.0),
        "finite-time": (0.318, 2.5e-4, 20.5, 3136.3, 10000, 0.0),
        "set-ft": (0.255, 2.7e-4, 21.2, 3139.8, 3156, 68.4),
        "smc-do": (0.136, 9.4e-6, 29.5, 3153.0, 10000, 0.0),
    },
)
#: Table 4's two extra rows (SET-FT and SMC-DO repeated with other numbers): errata F3.
TABLE4_EXTRA_ROWS = _table(
    "quadrotor",
    "Table 4 (extra rows)",
    _T4_METRICS,
    {"set-ft": (0.41, 3.1e-3, 1.6e-2, 12.5, 3162, 68.4), "smc-do": (0.18, 5.2e-4, 8.4e-3, 14.8, 10000, 0.0)},
    errata="F3",
)

QUADROTOR_TEXT = [
    PaperValue("quadrotor", "proposed", "mean_inter_event", 6.1e-3, "Section 6.4.2 text"),
    PaperValue("quadrotor", "set-ft", "mean_inter_event", 3.2e-3, "Section 6.4.2 text"),
    PaperValue("quadrotor", "proposed", "observer_convergence_time", 0.3, "Section 6.4.2 'within 5% of its peak within 0.3 s'", "B10"),
]

DELAYS_MS = (0, 1, 2, 3, 4, 5)
TABLE6 = [
    PaperValue("delay", "proposed", metric, value, f"Table 6, tau_d = {d} ms", "F2" if metric.startswith("rms") and d == 0 else None)
    for d, row in zip(
        DELAYS_MS,
        [
            (2.2e-3, 1.07e-2, 1681, 83.2),
            (2.3e-3, 1.12e-2, 1700, 83.0),
            (1.9e-3, 1.08e-2, 1842, 81.6),
            (1.7e-3, 1.09e-2, 1833, 81.7),
            (2.0e-3, 1.14e-2, 1795, 82.1),
            (3.5e-3, 1.20e-2, 1805, 82.0),
        ],
    )
    for metric, value in zip((f"rms_error_q1@{d}ms", f"rms_error_q2@{d}ms", f"events@{d}ms", f"update_reduction@{d}ms"), row)
]
DELAY_TEXT = [
    PaperValue("delay", "proposed", "rms_q1_increase_0_to_5ms", 60.0, "Section 6.5.1 'increases by only ~60%'"),
    PaperValue("delay", "proposed", "rms_q2_increase_0_to_5ms", 12.0, "Section 6.5.1 'grows by less than 12%'", "F2",
               "an upper bound in the text; Table 6 gives 12.1 %"),
    PaperValue("delay", "proposed", "min_inter_event", 1.8e-3, "Section 6.5.1 text", "F5",
               "impossible on a 1 ms trigger grid: intervals are whole multiples of the sample time"),
]

#: Numbers the paper prints that the docs quote but no report compares (not in `ALL`).
QUOTED = [
    PaperValue("manipulator", "proposed", "energy", 3155.0, "Section 6.3 'E_u/T = 3155/10'", "E2",
               "the total energy behind the text's P_u; Table 5 gives 142.6"),
]

ALL = [*TABLE5, *MANIPULATOR_TEXT, *TABLE4, *TABLE4_EXTRA_ROWS, *QUADROTOR_TEXT, *TABLE6, *DELAY_TEXT]


def values_for(experiment: str) -> list[PaperValue]:
    """All reported numbers of one experiment, in the order the paper gives them.

    Parameters
    ----------
    experiment : str
        ``"manipulator"``, ``"quadrotor"`` or ``"delay"``.
    """
    return [v for v in ALL if v.experiment == experiment]


__all__ = ["PaperValue", "ALL", "QUOTED", "values_for", "TABLE4", "TABLE4_EXTRA_ROWS", "TABLE5", "TABLE6"]
