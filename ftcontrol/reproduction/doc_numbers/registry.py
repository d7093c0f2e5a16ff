"""The registry: every number the documentation prints about a computation, by key.

Each key maps to a `Number`: a function of no arguments (reading the shared, cached
computations of `.quantities`) and a format. ``{num}`key``` on a docs page is
replaced by `text` of that key when the docs are built (``docs/_ext/computed_numbers.py``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import quantities as q


@dataclass(frozen=True)
class Number:
    """One documented number.

    Attributes
    ----------
    compute : callable
        ``() -> float``: the value.
    fmt : str
        Format spec for `format` (e.g. ``".6g"``, ``"d"``), ``"s"`` for a word, or
        ``"sciN"`` for N significant digits in compact scientific notation (``7.1e-4``).
    what : str
        What it is, in a few words (shown by ``python -m ftcontrol.reproduction.doc_numbers``).
    slow : bool
        Needs a study of tens of seconds (the gain search, 10 s ablation runs): computed
        by the docs build, not by the fast unit test.
    """

    compute: Callable[[], float]
    fmt: str
    what: str
    slow: bool = False


# ---------------------------------------------------------------- the registry
def _n(compute, fmt=".6g", what="", slow=False):
    return Number(compute, fmt, what, slow)


NUMBERS: dict[str, Number] = {
    # Settling-time bounds of the manipulator (Table 3 gains), errata A1-A3, C5.
    "manip.a1": _n(lambda: q.manip_constants()[0], ".6g", "a1 = 2^p min k_i1"),
    "manip.a2": _n(lambda: q.manip_constants()[1], ".6f", "a2 = 2^q N^(1-q) min k_i2, N = 2"),
    "manip.a2_N4": _n(lambda: q.bound_of("manipulator", "stacked")["a2"], ".6g", "a2 with N = 4 (one stacked V)"),
    "manip.a2_paper": _n(lambda: q.bound_of("manipulator", "a2", "paper"), ".6g", "paper's a2 (no N factor)"),
    "manip.T_L1": _n(lambda: q.bound_of("manipulator", "T_L1"), ".7g", "Lemma 1 bound (2), corrected constants"),
    "manip.T_star": _n(lambda: q.bound_of("manipulator", "T_star"), ".6g", "tight bound T*"),
    "manip.T_L1.short": _n(lambda: q.bound_of("manipulator", "T_L1"), ".3g", "T_L1 to 3 digits"),
    "manip.T_star.short": _n(lambda: q.bound_of("manipulator", "T_star"), ".3g", "T* to 3 digits"),
    "manip.T_paper.short": _n(lambda: q.bound_of("manipulator", "T_L1", "paper"), ".3g", "paper's Eq. (30) T_max to 3 digits"),
    "manip.T_L1_N4": _n(lambda: q.bound_of("manipulator", "stacked")["T_L1"], ".6g", "T_L1 with N = 4"),
    "manip.T_star_N4": _n(lambda: q.bound_of("manipulator", "stacked")["T_star"], ".6g", "T* with N = 4"),
    "manip.T_paper": _n(lambda: q.bound_of("manipulator", "T_L1", "paper"), ".6g", "paper's Eq. (30) T_max"),
    "manip.T_phi09": _n(lambda: q.lemma("t_phi", *q.manip_constants(), 0.9), ".6g", "T(phi = 0.9)"),
    "manip.T_phi05": _n(lambda: q.lemma("t_phi", *q.manip_constants(), 0.5), ".7g", "T(phi = 0.5)"),
    "manip.omega_1e-3": _n(lambda: q.omega(1e-3)[0], ".4g", "Omega_0.9 level of V_e for delta = 1e-3"),
    "manip.omega_1e-3_e": _n(lambda: q.omega(1e-3)[1], ".3g", "|e_i| bound of Omega_0.9 for delta = 1e-3"),
    # Observer (Theorem 1), errata B1-B10.
    "obs.p1_paper": _n(lambda: q.observer_gains()[1] + 0.5, ".2g", "paper's p1 = alpha1 + 1/2"),
    "obs.q1_paper": _n(lambda: q.observer_gains()[3] + 0.5, ".2g", "paper's q1 = beta1 + 1/2"),
    "obs.p1": _n(lambda: (1 + q.observer_gains()[1]) / 2, ".2g", "corrected p1"),
    "obs.q1": _n(lambda: (1 + q.observer_gains()[3]) / 2, ".2g", "corrected q1"),
    "obs.T_literal_1": _n(lambda: q.paper_formula_time(1.0, literal=True), ".3g", "Eq. (12) as printed at D_bar = 1"),
    "obs.window_lo": _n(lambda: q.bound_of("manipulator", "observer_window")[0], ".6g", "Theorem 1 window, lower end"),
    "obs.window_hi": _n(lambda: q.bound_of("manipulator", "observer_window")[1], ".6g", "Theorem 1 window, upper end"),
    "obs.pos_lo": _n(lambda: q.pos_window()[0], ".6g", "c1, c2 > 0 window, lower end"),
    "obs.pos_hi": _n(lambda: q.pos_window()[1], ".6g", "c1, c2 > 0 window, upper end"),
    "obs.T_pap_1": _n(lambda: q.paper_formula_time(1.0), ".4g", "paper-intended formula at D_bar = 1"),
    "obs.T_pap_min": _n(lambda: q.paper_observer_min()[1], ".5g", "min over D_bar of the paper-intended formula"),
    "obs.T_pap_argmin": _n(lambda: q.paper_observer_min()[0], ".5g", "D_bar of that minimum"),
    "obs.young_lhs": _n(lambda: q.young_step(0.1, 0.1, 1.0)[0], ".3g", "Step 3 left side at e_z = e_D = 0.1"),
    "obs.young_rhs": _n(lambda: q.young_step(0.1, 0.1, 1.0)[1], ".3g", "Step 3 right side at e_z = e_D = 0.1"),
    "obs.vdot": _n(lambda: q.vobs_dot(-0.01, 1.0), ".3g", "dV_obs/dt at (e_z, e_D) = (-0.01, 1)"),
    "obs.T_emp_0.1": _n(lambda: q.empirical_time(0.1), ".3g", "empirical sup time to ||e|| <= 0.1, R <= 1e4 (estimate)"),
    "manip.obs_sup_err1": _n(lambda: q.ftdo_error("sup_error", 0), ".3g", "sup |D - D-hat| after metrics_from, joint 1"),
    "manip.obs_sup_D1": _n(lambda: q.ftdo_error("sup_D", 0), ".3g", "sup |D| after metrics_from, joint 1"),
    "manip.settling.proposed": _n(lambda: q.settling("proposed"), ".2g", "settling time of proposed [s]"),
    "manip.settling.finite-time": _n(lambda: q.settling("finite-time"), ".2g", "settling time of finite-time [s]"),
    "manip.u_cmd0": _n(q.command_at_zero, ".3g", "largest commanded |tau| at t = 0"),
    # Arithmetic on the paper's own numbers (errata F1-F6).
    "paper.reduction_847": _n(lambda: 100 * (1 - q.paper_value("manipulator", "proposed", "events") / 10000), ".3g", "100 (1 - 847/10^4)"),
    "paper.reduction_1681": _n(lambda: 100 * (1 - q.paper_value("manipulator", "proposed", "events", "Section 6.5") / 10000), ".3g", "100 (1 - 1681/10^4)"),
    "paper.q2_increase": _n(lambda: 100 * (q.paper_value("delay", "proposed", "rms_error_q2@5ms") / q.paper_value("delay", "proposed", "rms_error_q2@0ms") - 1), ".3g",
                            "Table 6: RMS q2 increase 0 -> 5 ms [%]"),
    "paper.setft_interval_ms": _n(lambda: 10.0 / q.paper_value("manipulator", "set-ft", "events", "Section 6.5") * 1e3, ".3g", "10 s / 3162 events [ms]"),
    "paper.quad_settling_excess": _n(lambda: 100 * (q.paper_value("quadrotor", "proposed", "settling_time") / q.paper_value("quadrotor", "ft-cont", "settling_time") - 1),
                                     ".2g", "Table 4: proposed vs ft-cont settling [%]"),
    "paper.quad_energy_saving": _n(lambda: 100 * (1 - q.paper_value("quadrotor", "proposed", "energy") / q.paper_value("quadrotor", "smc-do", "energy")), ".1g",
                                   "Table 4: energy saving vs smc-do [%]"),
    "manip.supD1": _n(lambda: q.disturbance_sup()[0], ".3g", "sup |D_1|, D = M(q)^-1 d"),
    "manip.supD2": _n(lambda: q.disturbance_sup()[1], ".3g", "sup |D_2|, D = M(q)^-1 d"),
    # Patch residual g(varpi) for gamma = 0.6 (errata R5).
    "patch.g_0.01": _n(lambda: q.lemma("patch_residual", 0.01, 0.6), ".3g", "g(0.01)"),
    "patch.g_0.02": _n(lambda: q.lemma("patch_residual", 0.02, 0.6), ".3g", "g(0.02)"),
    "patch.g_0.05": _n(lambda: q.lemma("patch_residual", 0.05, 0.6), ".3g", "g(0.05)"),
    # Paper-literal trigger conditions (errata D5, D6, F7).
    "manip.c38_threshold": _n(lambda: q.c38_threshold("manipulator"), ".3g", "paper's (38) threshold"),
    "manip.c38_margin": _n(lambda: q.finding("manipulator", "D3[two-link-manipulator:q1].38").margin, ".3g", "(38) margin"),
    "manip.c39_margin": _n(lambda: q.finding("manipulator", "D3.39").margin, ".2g", "(39) margin"),
    "manip.C3_cost": _n(lambda: 4.0 - q.finding("manipulator", "C3[two-link-manipulator:q1].2").margin, ".6g", "corrected c_n (standard coupling)"),
    "quad.c38_margin": _n(lambda: q.finding("quadrotor", "D3[quadrotor:x].38").margin, ".2g", "(38) margin, quadrotor"),
    "quad.eta_margin": _n(lambda: q.finding("quadrotor", "D3[quadrotor:x].eta").margin, ".2g", "eta < k_n3 margin, quadrotor"),
    "quad.c39_margin": _n(lambda: q.finding("quadrotor", "D3.39").margin, ".2g", "(39) margin, quadrotor"),
    "quad.C3_margin": _n(lambda: q.finding("quadrotor", "C3[quadrotor:x].2").margin, ".3g", "C3 margin, shipped (standard) coupling"),
    "quad.c_n": _n(lambda: (lambda f: f.value - f.margin)(q.finding("quadrotor", "C3[quadrotor:x].2")), ".4g", "C3 cost c_n of the quadrotor's x channel (standard coupling)"),
    "quad.C3_margin_paper": _n(lambda: q.c3_paper_margin(), ".3g", "C3 margin with the paper's coupling (before absorption)"),
    "quad.T_L1_paper_coupling": _n(lambda: q.report("quadrotor", "corrected", "paper").bounds["T_L1"], ".5g", "quadrotor T_L1, paper coupling, absorbed"),
    "quad.T_L1": _n(lambda: q.bound_of("quadrotor", "T_L1"), ".5g", "quadrotor T_L1, shipped coupling"),
    "quad.T_star": _n(lambda: q.bound_of("quadrotor", "T_star"), ".5g", "quadrotor T*"),
    "quad.T_paper": _n(lambda: q.bound_of("quadrotor", "T_L1", "paper"), ".4g", "quadrotor paper-literal T"),
    # Sampled-data limits (errata R7, checker D5 and S1).
    "theta.euler": _n(lambda: q.theta_bounds("manipulator")[0], ".4g", "Euler positivity step bound, Table 3"),
    "theta.exact": _n(lambda: q.theta_bounds("manipulator")[1], ".5g", "exact-discretisation step bound, Table 3"),
    "theta.euler_quad": _n(lambda: q.theta_bounds("quadrotor")[0], ".4g", "Euler positivity step bound, quadrotor"),
    "euler.diverge": _n(lambda: q.euler_limit("diverge"), ".3g", "controller k2 Euler divergence radius"),
    "euler.chatter": _n(lambda: q.euler_limit("chatter"), ".2g", "controller k1 chatter band"),
    "euler.chatter_obs": _n(lambda: q.euler_limit("observer"), ".1g", "observer l1 chatter band"),
}

NUMBERS.update({
    # Ablations (the reports' measured causes), full-length runs of the shipped problems.
    "abl.manip.settling": _n(q.ablation_metric("manipulator", "settling_time"), ".3g", "proposed settling [s]", True),
    "abl.manip.settling.commanded": _n(q.ablation_metric("manipulator", "settling_time", **{"observer.input": "commanded"}), ".3g",
                                       "proposed settling, FTDO fed u* [s]", True),
    "abl.manip.ftcont.settling": _n(q.ablation_metric("manipulator", "settling_time", "ft-cont"), ".3g", "ft-cont settling [s]", True),
    "abl.manip.ftcont.settling.commanded": _n(q.ablation_metric("manipulator", "settling_time", "ft-cont", **{"observer.input": "commanded"}),
                                              ".3g", "ft-cont settling, FTDO fed u* [s]", True),
    "abl.manip.events": _n(q.ablation_metric("manipulator", "events"), "d", "proposed events", True),
    "abl.manip.events.physical": _n(q.ablation_metric("manipulator", "events", **{"trigger.error_units": "physical"}), "d",
                                    "events, hold error in torque units", True),
    "abl.manip.events.raw": _n(q.ablation_metric("manipulator", "events", **{"controller.singularity": "raw"}), "d", "events, raw sig", True),
    "abl.manip.rms": _n(q.ablation_metric("manipulator", "rms_after"), ".3g", "worst RMS e1 after 3 s [rad]", True),
    "abl.manip.rms.raw": _n(q.ablation_metric("manipulator", "rms_after", **{"controller.singularity": "raw"}), ".3g", "worst RMS, raw sig [rad]", True),
    "abl.manip.tv": _n(q.ablation_metric("manipulator", "control_tv"), ".3g", "largest control TV [N m/s]", True),
    "abl.manip.tv.raw": _n(q.ablation_metric("manipulator", "control_tv", **{"controller.singularity": "raw"}), ".3g", "control TV, raw sig", True),
    "abl.manip.settling.paper_coupling": _n(q.ablation_metric("manipulator", "settling_time", **{"controller.coupling": "paper"}), ".3g",
                                            "settling, paper coupling [s]", True),
    "abl.quad.settling": _n(q.ablation_metric("quadrotor", "settling_time"), ".3g", "quadrotor settling, tilt limit [s]", True),
    "abl.quad.settling.norm": _n(q.ablation_metric("quadrotor", "settling_time", saturation_kind="norm"), ".3g",
                                 "quadrotor settling, thrust-norm limit only [s]", True),
    "abl.delay.budget.patched": _n(lambda: q.budget_change(), ".2g", "events change 0 -> 5 ms delay, patched [%]", True),
    "abl.delay.budget.raw": _n(lambda: q.budget_change(**{"controller.singularity": "raw"}), ".2g",
                               "events change 0 -> 5 ms delay, raw sig [%]", True),
    # The FTDO gain search (beyond the paper).
    "search.verdict": _n(lambda: "reachable" if q.search_result()["reachable"] else "not reached", "s", "does any gain meet the 0.5 s claim", True),
    "search.best_pct": _n(lambda: 100 * q.best_gain("closed_loop_relative_error"), ".2g", "best closed-loop error after 0.5 s [% sup|D|]", True),
    "search.table3_pct": _n(lambda: 100 * q.search_result()["table3"]["closed_loop_relative_error"], ".2g",
                            "Table 3 error after 0.5 s [% sup|D|]", True),
    "search.D_bar": _n(lambda: q.search_result()["D_bar"], ".3g", "sup |D| of the run", True),
    **{f"search.best_{g}": _n(lambda g=g: q.best_gain(g), ".4g", f"best {g}", True) for g in ("l1", "l2", "l3", "l4")},
})

#: The six triggers of the how-to's table (one loop, only the trigger changes).
_HOWTO_MODES = ("periodic", "static", "paper", "paper-proj", "girard", "girard-m")
NUMBERS["trig.rms_spread_pct"] = _n(lambda: 100 * (max(q.trigger_run(m)["rms_after"] for m in _HOWTO_MODES)
                                                   / min(q.trigger_run(m)["rms_after"] for m in _HOWTO_MODES) - 1), ".1g",
                                    "spread of the worst RMS after 3 s across the how-to's six triggers [%]")

for _mode in q.TRIGGER_MODES:
    NUMBERS[f"trig.{_mode}.events"] = _n(lambda m=_mode: q.trigger_run(m)["events"], "d", f"events, trigger mode {_mode}")
    NUMBERS[f"trig.{_mode}.theta_min"] = _n(lambda m=_mode: q.trigger_run(m)["theta_min"], ".3g", f"min theta, mode {_mode}")
    NUMBERS[f"trig.{_mode}.theta_neg"] = _n(lambda m=_mode: q.trigger_run(m)["theta_negative"], "d", f"ticks with theta < 0, mode {_mode}")


# The user-guide pages' numbers (falsification table, tuning example), registered by topic.
from . import guide  # noqa: E402  (needs Number, defined above)

NUMBERS.update(guide.numbers())


def value(key: str) -> float:
    """The value of one documented number.

    Parameters
    ----------
    key : str
        A key of `NUMBERS`.

    Raises
    ------
    KeyError
        For an unknown key, naming the known ones.
    """
    if key not in NUMBERS:
        raise KeyError(f"unknown documented number {key!r}; known: {', '.join(sorted(NUMBERS))}")
    return NUMBERS[key].compute()


def text(key: str) -> str:
    """The number as the docs print it (`value` through the key's format).

    Parameters
    ----------
    key : str
        A key of `NUMBERS`.
    """
    v = value(key)
    spec = NUMBERS[key].fmt
    if spec == "s":
        return str(v)
    if spec.startswith("sci"):  # "sci2": 7.1e-4, two significant digits, exponent without padding
        mantissa, exponent = format(float(v), f".{int(spec[3:]) - 1}e").split("e")
        return f"{mantissa}e{int(exponent)}"
    return format(int(v), spec) if spec == "d" else format(float(v), spec)

