"""Every number the documentation prints about a computation, computed here.

The explanation pages, the errata page and the reproduction page never type a
computed number: they write ``{num}`key``` and the Sphinx extension
``docs/_ext/computed_numbers.py`` replaces it at build time by `text` of that key.
``tests/test_doc_numbers.py`` scans the same pages and fails on a number with three
or more significant digits that is neither such a role nor a ``{paper}`` quotation of
a value listed in `ftcontrol.reproduction.paper_values`.

Each key maps to a `Number`: a function of no arguments (sharing cached
computations: one `verification.check` per problem, one simulation per trigger mode)
and a format. The computations are the project's own: the checker
(`verification.report.check`), its lemmas, and simulations of the shipped problem
files with `ftcontrol.simulate`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Number:
    """One documented number.

    Attributes
    ----------
    compute : callable
        ``() -> float``: the value.
    fmt : str
        Format spec for `format` (e.g. ``".6g"``, ``"d"``).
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


# ---------------------------------------------------------------- shared computations
@lru_cache(maxsize=None)
def _problem(name: str, **overrides):
    from symbolic.problem_file import load_problem

    from ..simulation import apply_overrides

    problem = load_problem(name)
    return apply_overrides(problem, dict(overrides))[0] if overrides else problem


@lru_cache(maxsize=None)
def _check(name: str, mode: str = "corrected", coupling: str = ""):
    from verification.report import check

    problem = _problem(name, **({"controller.coupling": coupling} if coupling else {}))
    return check(problem, mode=mode)


def _finding(name: str, fid: str, mode: str = "corrected", coupling: str = ""):
    for f in _check(name, mode, coupling).findings:
        if f.id == fid:
            return f
    raise KeyError(f"{name}: no finding {fid!r}")


def _bound(name: str, key: str, mode: str = "corrected"):
    return _check(name, mode).bounds[key]


@lru_cache(maxsize=None)
def _observer_gains(name: str = "manipulator"):
    o = _problem(name).observer
    return (o.l1, o.l2, o.l3, o.l4), o.a1, o.alpha2, o.b1, o.beta2


@lru_cache(maxsize=None)
def _paper_observer_min():
    from verification.observer import _golden_min, paper_observer_time, positivity_window

    l, a1, a2, b1, b2 = _observer_gains()
    lo, hi = positivity_window(l, a2, b2)
    return _golden_min(lambda d: paper_observer_time(l, a1, a2, b1, b2, d), lo * 1.0001, hi * 0.9999)


def _paper_observer_time(dbar: float, literal: bool = False) -> float:
    from verification.observer import paper_observer_time

    l, a1, a2, b1, b2 = _observer_gains()
    return paper_observer_time(l, a1, a2, b1, b2, dbar, literal)


def _sig(x: float, a: float) -> float:
    return math.copysign(abs(x) ** a, x)


def _young_step(ez: float, eD: float, dbar: float) -> tuple[float, float]:
    """Both sides of the observer proof's Step 3 inequality divided by ``l3`` (errata B2).

    Left: the largest value of ``-e_D [e_z]^alpha2`` over the signs, ``|e_D| |e_z|^alpha2``;
    right: ``|e_z|^(alpha1+1) D_bar^(1-alpha2)/2 + |e_D|^(alpha1+1)/2``.
    """
    _, a1, a2, _, _ = _observer_gains()
    lhs = abs(eD) * abs(ez) ** a2
    rhs = abs(ez) ** (a1 + 1) * dbar ** (1 - a2) / 2 + abs(eD) ** (a1 + 1) / 2
    return lhs, rhs


def _vobs_dot(ez: float, eD: float) -> float:
    """``d/dt (e_z^2 + e_D^2)/2`` along Eqs. (10)-(11) with ``dD/dt = 0`` (errata B3)."""
    l, a1, a2, b1, b2 = _observer_gains()
    ez_dot = eD - l[0] * _sig(ez, a1) - l[1] * _sig(ez, b1)
    eD_dot = -l[2] * _sig(ez, a2) - l[3] * _sig(ez, b2)
    return ez * ez_dot + eD * eD_dot


#: The trigger modes of the errata's event table (errata D1, D2), as overrides of the
#: shipped manipulator problem.
TRIGGER_MODES = {
    "periodic": {"trigger.kind": "periodic"},
    "static": {"trigger.kind": "static"},
    "paper": {"trigger.sign": "paper"},
    "paper-proj": {"trigger.sign": "paper", "trigger.projection": True},
    "girard": {},
    "girard-raw": {"controller.singularity": "raw"},
    "girard-m": {"trigger.m": 1e-4},
}


@lru_cache(maxsize=None)
def trigger_run(mode: str) -> dict:
    """Events and theta statistics of ``proposed`` on the shipped manipulator in one trigger mode.

    Parameters
    ----------
    mode : str
        A key of `TRIGGER_MODES`.

    Returns
    -------
    dict
        ``events``, ``theta_min``, ``theta_negative`` (ticks with theta < 0 on some
        channel), ``rms_after`` (worst joint).
    """
    from .runs import run

    # Uncompiled (CasADi's VM): seven variants cost less than seven C compiles.
    r, _ = run(_problem("manipulator"), "proposed", compiled=False, **TRIGGER_MODES[mode])
    m = r.metrics()
    return {"events": m["events"], "theta_min": float(r.theta.min()), "theta_negative": int(np.sum(np.any(r.theta < 0, axis=0))),
            "rms_after": max(m["rms_error_after"])}


@lru_cache(maxsize=None)
def _proposed():
    """The ``proposed`` run of the shipped manipulator (result, problem that ran)."""
    from .runs import run

    return run(_problem("manipulator"), "proposed")


@lru_cache(maxsize=None)
def _settling(controller: str) -> float:
    from .runs import run

    return run(_problem("manipulator"), controller)[0].metrics()["settling_time"]


def _disturbance_sup() -> tuple:
    """``sup_t |D_j|`` of the lumped disturbance ``D = M(q)^-1 d`` along the ``proposed`` run."""
    return tuple(float(v) for v in np.max(np.abs(_proposed()[0].disturbance), axis=1))


def _observer_error(key: str, j: int) -> float:
    from .runs import observer_error

    return observer_error(_proposed()[0])[key][j]


def _command_at_zero() -> float:
    """Largest ``|tau|`` the law commands at ``t = 0`` (before hold and saturation)."""
    from .runs import commanded_inputs

    res, ran = _proposed()
    return float(np.max(np.abs(commanded_inputs(ran, "proposed", res)[:, 0])))


@lru_cache(maxsize=None)
def _empirical_observer_time(eps: float) -> float:
    from verification.inputs import read_inputs
    from verification.observer import empirical_observer_time

    return empirical_observer_time(read_inputs(_problem("manipulator")), radii=(1.0, 1e2, 1e4), eps=eps)


def _paper(experiment: str, controller: str, metric: str, source: str = "Table") -> float:
    """The paper's value of one metric, from the first source starting with ``source``."""
    from .paper_values import ALL

    for v in ALL:
        if (v.experiment, v.controller, v.metric) == (experiment, controller, metric) and v.source.startswith(source) \
                and not v.source.endswith("(extra rows)"):
            return v.value
    raise KeyError((experiment, controller, metric))


def _theta_bounds(name: str) -> tuple[float, float]:
    from verification.sampling import theta_step_bounds

    t = _problem(name).trigger
    return theta_step_bounds(t.mu, t.sigma)


def _euler(kind: str) -> float:
    from verification.sampling import euler_chatter_band, euler_divergence_radius

    p = _problem("manipulator")
    c, o, dt = p.controller, p.observer, p.simulation.sample_time
    if kind == "diverge":
        return euler_divergence_radius(c.k2[0], c.gamma2, dt)
    if kind == "chatter":
        return euler_chatter_band(c.k1[0], c.gamma1, dt)
    return euler_chatter_band(o.l1, o.a1, dt)


def _lemma(fn: str, *args):
    from verification import lemmas

    return getattr(lemmas, fn)(*args)


def _manip_constants():
    ch = _bound("manipulator", "channels")[0]
    return ch["a1"], ch["a2"], _bound("manipulator", "p"), _bound("manipulator", "q")


def _omega(delta: float, phi: float = 0.9) -> tuple[float, float]:
    a1, a2, p, q = _manip_constants()
    level = _lemma("residual_level", a1, a2, p, q, phi, delta)
    return level, math.sqrt(2 * level)


@lru_cache(maxsize=None)
def _ablation(name: str, controller: str, items: tuple, delay_ms: int = 0) -> dict:
    """`ablations.summary` of one variant of a shipped problem over its full duration."""
    from . import ablations

    problem = _problem(name)
    v = ablations.Variant("", "", dict(items), controller)
    common = {"delay": delay_ms * 1e-3} if delay_ms else {}
    if name == "quadrotor":
        common["metrics_from"] = 3.0
    # Uncompiled (CasADi's VM): a 10 s run costs less than compiling its loop.
    return ablations.ablate(problem, [v], float(problem.simulation.duration), compiled=False, **common)[v.key]


def _abl(name, key, controller="proposed", delay_ms=0, **overrides):
    return lambda: _ablation(name, controller, tuple(sorted(overrides.items())), delay_ms)[key]


def _budget_change(**overrides) -> float:
    a = _ablation("manipulator", "proposed", tuple(sorted(overrides.items())), 0)["events"]
    b = _ablation("manipulator", "proposed", tuple(sorted(overrides.items())), 5)["events"]
    return 100.0 * (b / a - 1.0)


@lru_cache(maxsize=None)
def _search() -> dict:
    from . import observer_search

    problem = _problem("manipulator")
    return observer_search.search(problem, float(problem.simulation.duration), compiled=False)


def _best(key: str) -> float:
    return min(_search()["best"], key=lambda b: b["closed_loop_relative_error"])[key]


# ---------------------------------------------------------------- the registry
def _n(compute, fmt=".6g", what="", slow=False):
    return Number(compute, fmt, what, slow)


NUMBERS: dict[str, Number] = {
    # Settling-time bounds of the manipulator (Table 3 gains), errata A1-A3, C5.
    "manip.a1": _n(lambda: _manip_constants()[0], ".6g", "a1 = 2^p min k_i1"),
    "manip.a2": _n(lambda: _manip_constants()[1], ".6f", "a2 = 2^q N^(1-q) min k_i2, N = 2"),
    "manip.a2_N4": _n(lambda: _bound("manipulator", "stacked")["a2"], ".6g", "a2 with N = 4 (one stacked V)"),
    "manip.a2_paper": _n(lambda: _bound("manipulator", "a2", "paper"), ".6g", "paper's a2 (no N factor)"),
    "manip.T_L1": _n(lambda: _bound("manipulator", "T_L1"), ".7g", "Lemma 1 bound (2), corrected constants"),
    "manip.T_star": _n(lambda: _bound("manipulator", "T_star"), ".6g", "tight bound T*"),
    "manip.T_L1_N4": _n(lambda: _bound("manipulator", "stacked")["T_L1"], ".6g", "T_L1 with N = 4"),
    "manip.T_star_N4": _n(lambda: _bound("manipulator", "stacked")["T_star"], ".6g", "T* with N = 4"),
    "manip.T_paper": _n(lambda: _bound("manipulator", "T_L1", "paper"), ".6g", "paper's Eq. (30) T_max"),
    "manip.T_phi09": _n(lambda: _lemma("t_phi", *_manip_constants(), 0.9), ".6g", "T(phi = 0.9)"),
    "manip.T_phi05": _n(lambda: _lemma("t_phi", *_manip_constants(), 0.5), ".7g", "T(phi = 0.5)"),
    "manip.omega_1e-3": _n(lambda: _omega(1e-3)[0], ".4g", "Omega_0.9 level of V_e for delta = 1e-3"),
    "manip.omega_1e-3_e": _n(lambda: _omega(1e-3)[1], ".3g", "|e_i| bound of Omega_0.9 for delta = 1e-3"),
    # Observer (Theorem 1), errata B1-B10.
    "obs.p1_paper": _n(lambda: _observer_gains()[1] + 0.5, ".2g", "paper's p1 = alpha1 + 1/2"),
    "obs.q1_paper": _n(lambda: _observer_gains()[3] + 0.5, ".2g", "paper's q1 = beta1 + 1/2"),
    "obs.p1": _n(lambda: (1 + _observer_gains()[1]) / 2, ".2g", "corrected p1"),
    "obs.q1": _n(lambda: (1 + _observer_gains()[3]) / 2, ".2g", "corrected q1"),
    "obs.T_literal_1": _n(lambda: _paper_observer_time(1.0, literal=True), ".3g", "Eq. (12) as printed at D_bar = 1"),
    "obs.window_lo": _n(lambda: _bound("manipulator", "observer_window")[0], ".6g", "Theorem 1 window, lower end"),
    "obs.window_hi": _n(lambda: _bound("manipulator", "observer_window")[1], ".6g", "Theorem 1 window, upper end"),
    "obs.pos_lo": _n(lambda: _pos_window()[0], ".6g", "c1, c2 > 0 window, lower end"),
    "obs.pos_hi": _n(lambda: _pos_window()[1], ".6g", "c1, c2 > 0 window, upper end"),
    "obs.T_pap_min": _n(lambda: _paper_observer_min()[1], ".5g", "min over D_bar of the paper-intended formula"),
    "obs.T_pap_argmin": _n(lambda: _paper_observer_min()[0], ".5g", "D_bar of that minimum"),
    "obs.young_lhs": _n(lambda: _young_step(0.1, 0.1, 1.0)[0], ".3g", "Step 3 left side at e_z = e_D = 0.1"),
    "obs.young_rhs": _n(lambda: _young_step(0.1, 0.1, 1.0)[1], ".3g", "Step 3 right side at e_z = e_D = 0.1"),
    "obs.vdot": _n(lambda: _vobs_dot(-0.01, 1.0), ".3g", "dV_obs/dt at (e_z, e_D) = (-0.01, 1)"),
    "obs.T_emp_0.1": _n(lambda: _empirical_observer_time(0.1), ".3g", "empirical sup time to ||e|| <= 0.1, R <= 1e4 (estimate)"),
    "manip.obs_sup_err1": _n(lambda: _observer_error("sup_error", 0), ".3g", "sup |D - D-hat| after metrics_from, joint 1"),
    "manip.obs_sup_D1": _n(lambda: _observer_error("sup_D", 0), ".3g", "sup |D| after metrics_from, joint 1"),
    "manip.settling.proposed": _n(lambda: _settling("proposed"), ".2g", "settling time of proposed [s]"),
    "manip.settling.finite-time": _n(lambda: _settling("finite-time"), ".2g", "settling time of finite-time [s]"),
    "manip.u_cmd0": _n(_command_at_zero, ".3g", "largest commanded |tau| at t = 0"),
    # Arithmetic on the paper's own numbers (errata F1-F6).
    "paper.reduction_847": _n(lambda: 100 * (1 - _paper("manipulator", "proposed", "events") / 10000), ".3g", "100 (1 - 847/10^4)"),
    "paper.reduction_1681": _n(lambda: 100 * (1 - _paper("manipulator", "proposed", "events", "Section 6.5") / 10000), ".3g", "100 (1 - 1681/10^4)"),
    "paper.q2_increase": _n(lambda: 100 * (_paper("delay", "proposed", "rms_error_q2@5ms") / _paper("delay", "proposed", "rms_error_q2@0ms") - 1), ".3g",
                            "Table 6: RMS q2 increase 0 -> 5 ms [%]"),
    "paper.setft_interval_ms": _n(lambda: 10.0 / _paper("manipulator", "set-ft", "events", "Section 6.5") * 1e3, ".3g", "10 s / 3162 events [ms]"),
    "paper.quad_settling_excess": _n(lambda: 100 * (_paper("quadrotor", "proposed", "settling_time") / _paper("quadrotor", "ft-cont", "settling_time") - 1),
                                     ".2g", "Table 4: proposed vs ft-cont settling [%]"),
    "paper.quad_energy_saving": _n(lambda: 100 * (1 - _paper("quadrotor", "proposed", "energy") / _paper("quadrotor", "smc-do", "energy")), ".1g",
                                   "Table 4: energy saving vs smc-do [%]"),
    "manip.supD1": _n(lambda: _disturbance_sup()[0], ".3g", "sup |D_1|, D = M(q)^-1 d"),
    "manip.supD2": _n(lambda: _disturbance_sup()[1], ".3g", "sup |D_2|, D = M(q)^-1 d"),
    # Patch residual g(varpi) for gamma = 0.6 (errata R5).
    "patch.g_0.01": _n(lambda: _lemma("patch_residual", 0.01, 0.6), ".3g", "g(0.01)"),
    "patch.g_0.02": _n(lambda: _lemma("patch_residual", 0.02, 0.6), ".3g", "g(0.02)"),
    "patch.g_0.05": _n(lambda: _lemma("patch_residual", 0.05, 0.6), ".3g", "g(0.05)"),
    # Paper-literal trigger conditions (errata D5, D6, F7).
    "manip.c38_threshold": _n(lambda: _c38("manipulator"), ".3g", "paper's (38) threshold"),
    "manip.c38_margin": _n(lambda: _finding("manipulator", "D3[two-link-manipulator:q1].38").margin, ".3g", "(38) margin"),
    "manip.c39_margin": _n(lambda: _finding("manipulator", "D3.39").margin, ".2g", "(39) margin"),
    "manip.C3_cost": _n(lambda: 4.0 - _finding("manipulator", "C3[two-link-manipulator:q1].2").margin, ".6g", "corrected c_n (standard coupling)"),
    "quad.c38_margin": _n(lambda: _finding("quadrotor", "D3[quadrotor:x].38").margin, ".2g", "(38) margin, quadrotor"),
    "quad.eta_margin": _n(lambda: _finding("quadrotor", "D3[quadrotor:x].eta").margin, ".2g", "eta < k_n3 margin, quadrotor"),
    "quad.c39_margin": _n(lambda: _finding("quadrotor", "D3.39").margin, ".2g", "(39) margin, quadrotor"),
    "quad.C3_margin": _n(lambda: _finding("quadrotor", "C3[quadrotor:x].2").margin, ".3g", "C3 margin, shipped (standard) coupling"),
    "quad.C3_margin_paper": _n(lambda: _c3_paper_margin(), ".3g", "C3 margin with the paper's coupling (before absorption)"),
    "quad.T_L1_paper_coupling": _n(lambda: _check("quadrotor", "corrected", "paper").bounds["T_L1"], ".5g", "quadrotor T_L1, paper coupling, absorbed"),
    "quad.T_L1": _n(lambda: _bound("quadrotor", "T_L1"), ".5g", "quadrotor T_L1, shipped coupling"),
    "quad.T_star": _n(lambda: _bound("quadrotor", "T_star"), ".5g", "quadrotor T*"),
    "quad.T_paper": _n(lambda: _bound("quadrotor", "T_L1", "paper"), ".4g", "quadrotor paper-literal T"),
    # Sampled-data limits (errata R7, checker D5 and S1).
    "theta.euler": _n(lambda: _theta_bounds("manipulator")[0], ".4g", "Euler positivity step bound, Table 3"),
    "theta.exact": _n(lambda: _theta_bounds("manipulator")[1], ".5g", "exact-discretisation step bound, Table 3"),
    "theta.euler_quad": _n(lambda: _theta_bounds("quadrotor")[0], ".4g", "Euler positivity step bound, quadrotor"),
    "euler.diverge": _n(lambda: _euler("diverge"), ".3g", "controller k2 Euler divergence radius"),
    "euler.chatter": _n(lambda: _euler("chatter"), ".2g", "controller k1 chatter band"),
    "euler.chatter_obs": _n(lambda: _euler("observer"), ".1g", "observer l1 chatter band"),
}

NUMBERS.update({
    # Ablations (the reports' measured causes), full-length runs of the shipped problems.
    "abl.manip.settling": _n(_abl("manipulator", "settling_time"), ".3g", "proposed settling [s]", True),
    "abl.manip.settling.commanded": _n(_abl("manipulator", "settling_time", **{"observer.input": "commanded"}), ".3g",
                                       "proposed settling, FTDO fed u* [s]", True),
    "abl.manip.ftcont.settling": _n(_abl("manipulator", "settling_time", "ft-cont"), ".3g", "ft-cont settling [s]", True),
    "abl.manip.ftcont.settling.commanded": _n(_abl("manipulator", "settling_time", "ft-cont", **{"observer.input": "commanded"}),
                                              ".3g", "ft-cont settling, FTDO fed u* [s]", True),
    "abl.manip.events": _n(_abl("manipulator", "events"), "d", "proposed events", True),
    "abl.manip.events.physical": _n(_abl("manipulator", "events", **{"trigger.error_units": "physical"}), "d",
                                    "events, hold error in torque units", True),
    "abl.manip.events.raw": _n(_abl("manipulator", "events", **{"controller.singularity": "raw"}), "d", "events, raw sig", True),
    "abl.manip.rms": _n(_abl("manipulator", "rms_after"), ".3g", "worst RMS e1 after 3 s [rad]", True),
    "abl.manip.rms.raw": _n(_abl("manipulator", "rms_after", **{"controller.singularity": "raw"}), ".3g", "worst RMS, raw sig [rad]", True),
    "abl.manip.tv": _n(_abl("manipulator", "control_tv"), ".3g", "largest control TV [N m/s]", True),
    "abl.manip.tv.raw": _n(_abl("manipulator", "control_tv", **{"controller.singularity": "raw"}), ".3g", "control TV, raw sig", True),
    "abl.manip.settling.paper_coupling": _n(_abl("manipulator", "settling_time", **{"controller.coupling": "paper"}), ".3g",
                                            "settling, paper coupling [s]", True),
    "abl.quad.settling": _n(_abl("quadrotor", "settling_time"), ".3g", "quadrotor settling, tilt limit [s]", True),
    "abl.quad.settling.norm": _n(_abl("quadrotor", "settling_time", saturation_kind="norm"), ".3g",
                                 "quadrotor settling, thrust-norm limit only [s]", True),
    "abl.delay.budget.patched": _n(lambda: _budget_change(), ".2g", "events change 0 -> 5 ms delay, patched [%]", True),
    "abl.delay.budget.raw": _n(lambda: _budget_change(**{"controller.singularity": "raw"}), ".2g",
                               "events change 0 -> 5 ms delay, raw sig [%]", True),
    # The FTDO gain search (beyond the paper).
    "search.verdict": _n(lambda: "reachable" if _search()["reachable"] else "not reached", "s", "does any gain meet the 0.5 s claim", True),
    "search.best_pct": _n(lambda: 100 * _best("closed_loop_relative_error"), ".2g", "best closed-loop error after 0.5 s [% sup|D|]", True),
    "search.table3_pct": _n(lambda: 100 * _search()["table3"]["closed_loop_relative_error"], ".2g",
                            "Table 3 error after 0.5 s [% sup|D|]", True),
    "search.D_bar": _n(lambda: _search()["D_bar"], ".3g", "sup |D| of the run", True),
    **{f"search.best_{g}": _n(lambda g=g: _best(g), ".4g", f"best {g}", True) for g in ("l1", "l2", "l3", "l4")},
})

for _mode in TRIGGER_MODES:
    NUMBERS[f"trig.{_mode}.events"] = _n(lambda m=_mode: trigger_run(m)["events"], "d", f"events, trigger mode {_mode}")
    NUMBERS[f"trig.{_mode}.theta_min"] = _n(lambda m=_mode: trigger_run(m)["theta_min"], ".3g", f"min theta, mode {_mode}")
    NUMBERS[f"trig.{_mode}.theta_neg"] = _n(lambda m=_mode: trigger_run(m)["theta_negative"], "d", f"ticks with theta < 0, mode {_mode}")


def _pos_window():
    from verification.observer import positivity_window

    l, _, a2, _, b2 = _observer_gains()
    return positivity_window(l, a2, b2)


def _c38(name: str) -> float:
    t = _problem(name).trigger
    return 0.5 + (1 + t.sigma) * t.eta / 2 + t.sigma * t.eta / 2


def _c3_paper_margin() -> float:
    """``k_n3 - c_n`` of the quadrotor's x channel with the paper's coupling, before absorption."""
    from verification.controller import coupling_costs, detm_bracket
    from verification.inputs import read_inputs

    inp = read_inputs(_problem("quadrotor", **{"controller.coupling": "paper"}))
    ch = inp.channels[0]
    costs, _ = coupling_costs(ch, "paper", detm_bracket(inp), 1.0)
    return ch.k3[-1] - costs[-1]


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
    return format(int(v), spec) if spec == "d" else format(float(v), spec)


_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
_ROLE = re.compile(r"\{(num|paper)\}`([^`]*)`")
_IGNORED = [re.compile(p) for p in (
    r"\{[a-z-]+\}`[^`]*`",  # other roles ({ref}, {doc}, ...)
    r"`[^`]*`",  # inline code: names and commands, not prose numbers
    r"\]\([^)]*\)",  # link targets
    r"^\([a-z0-9-]+\)=$",  # MyST labels
    r"<!--.*?-->",
)]
_NUMBER = re.compile(r"(?<![A-Za-z_\d.])\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![A-Za-z_\d])")


def significant_digits(token: str) -> int:
    """Significant digits of a decimal literal (``"1.4076"`` -> 5, ``"10000"`` -> 1, ``"0.02"`` -> 1).

    Parameters
    ----------
    token : str
        A number as written, optionally with an exponent.
    """
    mantissa = re.split("[eE]", token)[0]
    if "." in mantissa:
        return len(mantissa.replace(".", "").lstrip("0"))
    return len(mantissa.lstrip("0").rstrip("0"))


def scan(markdown: str) -> dict:
    """The numbers of a docs page, sorted by how they got there.

    Parameters
    ----------
    markdown : str
        A MyST page.

    Returns
    -------
    dict
        ``computed`` (keys of ``{num}`` roles), ``paper`` (literals of ``{paper}``
        roles) and ``untracked``: literals with three or more significant digits that
        are neither (years 1900-2099 excepted), outside code.
    """
    text = _FENCE.sub("", markdown)
    computed = [m.group(2).strip() for m in _ROLE.finditer(text) if m.group(1) == "num"]
    paper = [m.group(2).strip() for m in _ROLE.finditer(text) if m.group(1) == "paper"]
    text = _ROLE.sub(" ", text)
    for pat in _IGNORED:
        text = pat.sub(" ", text) if pat.pattern != _IGNORED[3].pattern else re.sub(pat.pattern, " ", text, flags=re.M)
    untracked = [t for t in _NUMBER.findall(text)
                 if significant_digits(t) >= 3 and not (t.isdigit() and len(t) == 4 and 1900 <= int(t) <= 2099)]
    return {"computed": computed, "paper": paper, "untracked": untracked}


__all__ = ["Number", "NUMBERS", "TRIGGER_MODES", "trigger_run", "value", "text", "scan", "significant_digits"]


if __name__ == "__main__":  # pragma: no cover - a listing for authors of docs pages
    for k in NUMBERS:
        print(f"{k:28s} {text(k):>14s}  {NUMBERS[k].what}")
