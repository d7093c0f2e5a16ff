"""The computations behind the documented numbers, shared and cached.

One `verification.check` per problem and mode, one simulation per trigger mode or
ablation variant, one FTDO gain search: the registry (`.registry`) reads its numbers
from these. The computations are the project's own: the checker
(`verification.report.check`), its lemmas, and simulations of the shipped problem files.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

@lru_cache(maxsize=None)
def shipped(name: str, **overrides):
    from symbolic.problem.file import load_problem

    from ...simulation import apply_overrides

    problem = load_problem(name)
    return apply_overrides(problem, dict(overrides))[0] if overrides else problem


@lru_cache(maxsize=None)
def report(name: str, mode: str = "corrected", coupling: str = ""):
    from verification.report import check

    problem = shipped(name, **({"controller.coupling": coupling} if coupling else {}))
    return check(problem, mode=mode)


def finding(name: str, fid: str, mode: str = "corrected", coupling: str = ""):
    """One finding of the checker's `report` of a shipped problem, by id (its ``margin``, ``value``).

    Parameters
    ----------
    name : str
        Shipped problem file (``"manipulator"``, ``"quadrotor"``).
    fid : str
        The finding's id, e.g. ``"D3.39"`` (paper's Eq. (39)) or ``"C3[quadrotor:x].2"``.
    mode : str
        Checker mode, ``"corrected"`` or ``"paper"``.
    coupling : str
        Override of ``controller.coupling`` (``""``: the shipped one).

    Returns
    -------
    verification.findings.Finding

    Raises
    ------
    KeyError
        If the report has no finding ``fid``.
    """
    for f in report(name, mode, coupling).findings:
        if f.id == fid:
            return f
    raise KeyError(f"{name}: no finding {fid!r}")


def bound_of(name: str, key: str, mode: str = "corrected"):
    """One entry of the ``bounds`` of the checker's `report` of a shipped problem (times in s).

    Parameters
    ----------
    name : str
        Shipped problem file (``"manipulator"``, ``"quadrotor"``).
    key : str
        E.g. ``"T_L1"`` (Lemma 1's bound (2); in paper mode Eq. (30)'s ``T_max``),
        ``"T_star"``, ``"p"``, ``"q"``, ``"channels"``, ``"stacked"``, ``"observer_window"``.
    mode : str
        Checker mode, ``"corrected"`` or ``"paper"``.
    """
    return report(name, mode).bounds[key]


@lru_cache(maxsize=None)
def observer_gains(name: str = "manipulator"):
    o = shipped(name).observer
    return (o.l1, o.l2, o.l3, o.l4), o.a1, o.alpha2, o.b1, o.beta2


@lru_cache(maxsize=None)
def paper_observer_min():
    from verification.observer import _golden_min, paper_observer_time, positivity_window

    l, a1, a2, b1, b2 = observer_gains()
    lo, hi = positivity_window(l, a2, b2)
    return _golden_min(lambda d: paper_observer_time(l, a1, a2, b1, b2, d), lo * 1.0001, hi * 0.9999)


def paper_formula_time(dbar: float, literal: bool = False) -> float:
    """``T_obs^pap(D_bar)`` of Eq. (12) for the shipped manipulator's FTDO gains: NOT a bound.

    `verification.observer.paper_observer_time` with `observer_gains` (errata B1, R2).

    Parameters
    ----------
    dbar : float
        The disturbance bound ``D_bar > 0`` in the constants of Eq. (17).
    literal : bool
        The exponents and ``c2`` factor as printed (errata B1), not the corrected ones.

    Returns
    -------
    float
        Seconds; ``nan`` when a constant is not positive.
    """
    from verification.observer import paper_observer_time

    l, a1, a2, b1, b2 = observer_gains()
    return paper_observer_time(l, a1, a2, b1, b2, dbar, literal)


def _sig(x: float, a: float) -> float:
    return math.copysign(abs(x) ** a, x)


def young_step(ez: float, eD: float, dbar: float) -> tuple[float, float]:
    """Both sides of the observer proof's Step 3 inequality divided by ``l3`` (errata B2).

    Left: the largest value of ``-e_D [e_z]^alpha2`` over the signs, ``|e_D| |e_z|^alpha2``;
    right: ``|e_z|^(alpha1+1) D_bar^(1-alpha2)/2 + |e_D|^(alpha1+1)/2``; the shipped
    manipulator's exponents (`observer_gains`). The step holds where ``lhs <= rhs``.

    Parameters
    ----------
    ez, eD : float
        Observer state error ``e_z`` and disturbance estimation error ``e_D``.
    dbar : float
        Disturbance bound ``D_bar > 0``.

    Returns
    -------
    lhs, rhs : float
    """
    _, a1, a2, _, _ = observer_gains()
    lhs = abs(eD) * abs(ez) ** a2
    rhs = abs(ez) ** (a1 + 1) * dbar ** (1 - a2) / 2 + abs(eD) ** (a1 + 1) / 2
    return lhs, rhs


def vobs_dot(ez: float, eD: float) -> float:
    """``d/dt (e_z^2 + e_D^2)/2`` along Eqs. (10)-(11) with ``dD/dt = 0`` (errata B3).

    With the shipped manipulator's FTDO gains (`observer_gains`); positive means
    ``V_obs`` grows there.

    Parameters
    ----------
    ez, eD : float
        Observer state error ``e_z`` and disturbance estimation error ``e_D``.
    """
    l, a1, a2, b1, b2 = observer_gains()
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
    "integral": {"trigger.kind": "integral"},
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
    from ..runs import run

    # Uncompiled (CasADi's VM): seven variants cost less than seven C compiles.
    r, _ = run(shipped("manipulator"), "proposed", compiled=False, **TRIGGER_MODES[mode])
    m = r.metrics()
    return {"events": m["events"], "theta_min": float(r.theta.min()), "theta_negative": int(np.sum(np.any(r.theta < 0, axis=0))),
            "rms_after": max(m["rms_error_after"])}


@lru_cache(maxsize=None)
def proposed_run():
    """The ``proposed`` run of the shipped manipulator (result, problem that ran)."""
    from ..runs import run

    return run(shipped("manipulator"), "proposed")


@lru_cache(maxsize=None)
def settling(controller: str) -> float:
    from ..runs import run

    return run(shipped("manipulator"), controller)[0].metrics()["settling_time"]


def disturbance_sup() -> tuple:
    """``sup_t |D_j|`` of the lumped disturbance ``D = M(q)^-1 d`` along the ``proposed`` run."""
    return tuple(float(v) for v in np.max(np.abs(proposed_run()[0].disturbance), axis=1))


def ftdo_error(key: str, j: int) -> float:
    """One statistic of `ftcontrol.reproduction.runs.observer_error` of `proposed_run` (errata B10).

    Parameters
    ----------
    key : str
        ``"sup_D"``, ``"sup_error"``, ``"rms_D"`` or ``"rms_error"``: sup or RMS after
        ``metrics_from`` of the lumped disturbance ``D`` or of ``D - D_hat`` (unit of ``D``).
    j : int
        Joint index, from 0.
    """
    from ..runs import observer_error

    return observer_error(proposed_run()[0])[key][j]


def command_at_zero() -> float:
    """Largest ``|tau|`` the law commands at ``t = 0`` (before hold and saturation)."""
    from ..runs import commanded_inputs

    res, ran = proposed_run()
    return float(np.max(np.abs(commanded_inputs(ran, "proposed", res)[:, 0])))


@lru_cache(maxsize=None)
def empirical_time(eps: float) -> float:
    from verification.inputs import read_inputs
    from verification.observer import empirical_observer_time

    return empirical_observer_time(read_inputs(shipped("manipulator")), radii=(1.0, 1e2, 1e4), eps=eps)


def paper_value(experiment: str, controller: str, metric: str, source: str = "Table") -> float:
    """The paper's value of one metric, from the first source starting with ``source``.

    From `ftcontrol.reproduction.paper_values.ALL`, skipping its "(extra rows)"
    sources; for the arithmetic on the paper's own numbers (errata F1-F6).

    Parameters
    ----------
    experiment, controller, metric : str
        E.g. ``"manipulator"``, ``"proposed"``, ``"events"``; the value is in the
        metric's unit.
    source : str
        Prefix of the value's place in the paper (``"Table"``, ``"Section 6.5"``).

    Raises
    ------
    KeyError
        If no value matches.
    """
    from ..paper_values import ALL

    for v in ALL:
        if (v.experiment, v.controller, v.metric) == (experiment, controller, metric) and v.source.startswith(source) \
                and not v.source.endswith("(extra rows)"):
            return v.value
    raise KeyError((experiment, controller, metric))


def theta_bounds(name: str) -> tuple[float, float]:
    """Largest sample time keeping theta >= 0 with a shipped problem's trigger ``mu``, ``sigma``.

    `verification.sampling.theta_step_bounds` (errata R4, R7; ``docs/explanation/sampled-data.md``).

    Parameters
    ----------
    name : str
        Shipped problem file (``"manipulator"``, ``"quadrotor"``).

    Returns
    -------
    euler, exact : float
        ``1/(mu + sigma)`` and ``ln(1 + mu/sigma)/mu``, in seconds.
    """
    from verification.sampling import theta_step_bounds

    t = shipped(name).trigger
    return theta_step_bounds(t.mu, t.sigma)


def euler_limit(kind: str) -> float:
    """An Euler-step limit of the shipped manipulator at its sample time (checker S1).

    `verification.sampling.euler_divergence_radius`, `verification.sampling.euler_chatter_band`,
    in the unit of the signal the term acts on (``docs/explanation/sampled-data.md``).

    Parameters
    ----------
    kind : str
        ``"diverge"``: divergence radius of the controller's ``k2`` term (first
        channel); ``"chatter"``: chatter band of its ``k1`` term; anything else: chatter
        band of the observer's ``l1`` term.
    """
    from verification.sampling import euler_chatter_band, euler_divergence_radius

    p = shipped("manipulator")
    c, o, dt = p.controller, p.observer, p.simulation.sample_time
    if kind == "diverge":
        return euler_divergence_radius(c.k2[0], c.gamma2, dt)
    if kind == "chatter":
        return euler_chatter_band(c.k1[0], c.gamma1, dt)
    return euler_chatter_band(o.l1, o.a1, dt)


def lemma(fn: str, *args):
    """Call one function of `verification.lemmas` by name.

    Parameters
    ----------
    fn : str
        Its name, e.g. ``"t_phi"``, ``"residual_level"``, ``"patch_residual"``.
    *args
        Its positional arguments.
    """
    from verification import lemmas

    return getattr(lemmas, fn)(*args)


def manip_constants():
    """``(a1, a2, p, q)`` of Lemma 1's ``V' <= -a1 V^p - a2 V^q`` for the shipped manipulator.

    The corrected checker's bounds (errata A1-A3, C5), ``a1, a2`` of the first channel:
    ``a1 = 2^p min k_i1``, ``a2 = 2^q N^(1-q) min k_i2`` with ``N = 2``.
    """
    ch = bound_of("manipulator", "channels")[0]
    return ch["a1"], ch["a2"], bound_of("manipulator", "p"), bound_of("manipulator", "q")


def omega(delta: float, phi: float = 0.9) -> tuple[float, float]:
    """Level of ``Omega_phi`` (`verification.lemmas.residual_level`, errata R1) of the shipped manipulator.

    Parameters
    ----------
    delta : float
        Residual ``delta >= 0`` of ``V' <= -a1 V^p - a2 V^q + delta`` (`manip_constants`).
    phi : float
        Share of the decay kept for convergence, ``0 < phi < 1``.

    Returns
    -------
    level, e_bound : float
        The level of ``V`` and ``sqrt(2 level)``, the docs' ``|e_i|`` bound inside it.
    """
    a1, a2, p, q = manip_constants()
    level = lemma("residual_level", a1, a2, p, q, phi, delta)
    return level, math.sqrt(2 * level)


@lru_cache(maxsize=None)
def ablation(name: str, controller: str, items: tuple, delay_ms: int = 0) -> dict:
    """`ablations.summary` of one variant of a shipped problem over its full duration."""
    from .. import ablations

    problem = shipped(name)
    v = ablations.Variant("", "", dict(items), controller)
    common = {"delay": delay_ms * 1e-3} if delay_ms else {}
    if name == "quadrotor":
        common["metrics_from"] = 3.0
    # Uncompiled (CasADi's VM): a 10 s run costs less than compiling its loop.
    return ablations.ablate(problem, [v], float(problem.simulation.duration), compiled=False, **common)[v.key]


def ablation_metric(name, key, controller="proposed", delay_ms=0, **overrides):
    """A ``() -> value`` (for `.registry.Number`) reading one metric of one `ablation` variant.

    Parameters
    ----------
    name : str
        Shipped problem file (``"manipulator"``, ``"quadrotor"``).
    key : str
        A key of `ftcontrol.reproduction.ablations.summary`: ``"settling_time"`` (s),
        ``"events"``, ``"rms_after"`` (worst channel), ``"control_tv"`` (largest).
    controller : str
        The controller run.
    delay_ms : int
        Network delay of the command to the actuator, in ms (0: none).
    **overrides
        The variant's problem overrides, e.g. ``{"controller.singularity": "raw"}``.
    """
    return lambda: ablation(name, controller, tuple(sorted(overrides.items())), delay_ms)[key]


def budget_change(**overrides) -> float:
    """``100 (events at 5 ms / events at 0 ms - 1)``: percent change of ``proposed``'s events under delay.

    Two full-length `ablation` runs of the shipped manipulator (network delay 0 and 5 ms).

    Parameters
    ----------
    **overrides
        Problem overrides of both runs, e.g. ``{"controller.singularity": "raw"}``.
    """
    a = ablation("manipulator", "proposed", tuple(sorted(overrides.items())), 0)["events"]
    b = ablation("manipulator", "proposed", tuple(sorted(overrides.items())), 5)["events"]
    return 100.0 * (b / a - 1.0)


@lru_cache(maxsize=None)
def search_result() -> dict:
    from .. import observer_search

    problem = shipped("manipulator")
    return observer_search.search(problem, float(problem.simulation.duration), compiled=False)


def best_gain(key: str) -> float:
    """One entry of the FTDO gain search's candidate with the lowest closed-loop relative error.

    Parameters
    ----------
    key : str
        A key of `ftcontrol.reproduction.observer_search.search`'s ``best`` entries:
        ``"l1"`` ... ``"l4"``, ``"closed_loop_relative_error"`` (worst channel's error
        from 0.5 s on as a fraction of ``sup |D|``), ...
    """
    return min(search_result()["best"], key=lambda b: b["closed_loop_relative_error"])[key]



def pos_window():
    """``(lo, hi)``: the ``D_bar`` where Eq. (17)'s ``c1, c2 > 0`` for the shipped FTDO (errata B6).

    `verification.observer.positivity_window` with `observer_gains`; it may be empty.
    """
    from verification.observer import positivity_window

    l, _, a2, _, b2 = observer_gains()
    return positivity_window(l, a2, b2)


def c38_threshold(name: str) -> float:
    """The paper's Eq. (38) threshold for ``k_n3``: ``1/2 + (1 + sigma) eta/2 + sigma eta/2``.

    With a shipped problem's trigger ``sigma``, ``eta`` (checker D3, errata D5, D6).

    Parameters
    ----------
    name : str
        Shipped problem file (``"manipulator"``, ``"quadrotor"``).
    """
    t = shipped(name).trigger
    return 0.5 + (1 + t.sigma) * t.eta / 2 + t.sigma * t.eta / 2


def c3_paper_margin() -> float:
    """``k_n3 - c_n`` of the quadrotor's x channel with the paper's coupling, before absorption."""
    from verification.controller import coupling_costs, detm_bracket
    from verification.inputs import read_inputs

    inp = read_inputs(shipped("quadrotor", **{"controller.coupling": "paper"}))
    ch = inp.channels[0]
    costs, _ = coupling_costs(ch, "paper", detm_bracket(inp), 1.0)
    return ch.k3[-1] - costs[-1]
