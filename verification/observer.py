"""FTDO conditions O1-O7 (Theorem 1 as errata R2 corrects it).

The paper's proof of Theorem 1 fails (errata B2-B4): no closed-form ``T_obs`` is
certified. What is checked is structural (O1-O3, necessary for the homogeneity
argument with ``W = l3|e_z|^(1+a2)/(1+a2) + l4|e_z|^(1+b2)/(1+b2) + e_D^2/2``);
the paper-literal window (O4) and the paper-intended formula (O6) are reported
but never certify anything.
"""
from __future__ import annotations

import math
from typing import Optional

from .findings import Finding, Interval, PAPER_CONSTRAINTS, PARAMETER_CONSTRAINTS, fmt, interval_finding, is_close
from .inputs import Inputs


def theorem1_window(l: tuple, alpha2: float, beta2: float) -> tuple[float, float]:
    """Paper-literal Theorem 1 interval of ``D_bar``: ``((l2/l4)^(1/(b2-1)), (l3/l1)^(1/(1-a2)))``.

    From ``l3 > l1 D^(1-a2)`` and ``l4 > l2 D^(1-b2)`` (errata B6).

    Parameters
    ----------
    l : tuple of float
        Observer gains ``(l1, l2, l3, l4)``.
    alpha2 : float
        Exponent ``0 < alpha2 < 1`` of Eq. (9).
    beta2 : float
        Exponent ``beta2 > 1`` of Eq. (9).

    Returns
    -------
    lo, hi : float
        The open interval; it may be empty (``lo >= hi``).
    """
    l1, l2, l3, l4 = l
    return (l2 / l4) ** (1 / (beta2 - 1)), (l3 / l1) ** (1 / (1 - alpha2))


def positivity_window(l: tuple, alpha2: float, beta2: float) -> tuple[float, float]:
    """Interval of ``D_bar`` where the paper's ``c_1, c_2 > 0`` (errata B6).

    ``((2 l2/l4)^(-1/(b2-1)), (2 l1/l3)^(1/(1-a2)))``, from ``l1 > l3/2 D^(1-a2)``
    and ``l2 > l4/2 D^(1-b2)`` in Eq. (17).

    Parameters
    ----------
    l : tuple of float
        Observer gains ``(l1, l2, l3, l4)``.
    alpha2 : float
        Exponent ``0 < alpha2 < 1``.
    beta2 : float
        Exponent ``beta2 > 1``.

    Returns
    -------
    lo, hi : float
        The open interval; it may be empty.
    """
    l1, l2, l3, l4 = l
    return (2 * l2 / l4) ** (-1 / (beta2 - 1)), (2 * l1 / l3) ** (1 / (1 - alpha2))


def _power(base: float, exponent: float) -> float:
    return math.inf if base == 0 and exponent < 0 else base ** exponent


def paper_observer_time(l: tuple, alpha1: float, alpha2: float, beta1: float, beta2: float, dbar: float, literal: bool = False) -> float:
    """``T_obs^pap(D_bar)`` of Eq. (12) with the constants of Eq. (17): NOT a bound.

    ``c1 = 2^p1 min{l1 - l3/2 D^(1-a2), l3/2}``, ``c2 = 2 min{l2 - l4/2 D^(1-b2), l4/2}``
    (the 2 is ``2^q1 2^(1-q1)``, errata R2). ``literal=True`` uses the printed
    exponents ``p1 = a1 + 1/2``, ``q1 = b1 + 1/2`` (errata B1) and the printed
    ``c2 = 2^((b1+1)/2) min{...}``; the corrected ones are ``(1 + a1)/2`` and ``(1 + b1)/2``.
    Returns ``nan`` when a constant is not positive.

    Parameters
    ----------
    l : tuple of float
        Observer gains ``(l1, l2, l3, l4)``.
    alpha1, alpha2, beta1, beta2 : float
        Observer exponents of Eqs. (8)-(9).
    dbar : float
        The disturbance bound ``D_bar > 0`` plugged into ``c1, c2``.
    literal : bool
        Use the exponents and ``c2`` factor as printed (errata B1) instead of the
        corrected ones.

    Returns
    -------
    float
        ``1/(c1 (1 - p1)) + 1/(c2 (q1 - 1))`` in seconds; negative in literal mode
        when ``p1 > 1``; ``nan`` if ``c1 <= 0`` or ``c2 <= 0``.
    """
    l1, l2, l3, l4 = l
    if literal:
        p1, q1 = alpha1 + 0.5, beta1 + 0.5
        f2 = 2 ** ((beta1 + 1) / 2)
    else:
        p1, q1 = (1 + alpha1) / 2, (1 + beta1) / 2
        f2 = 2.0
    # D_bar = 0 (no disturbance) makes D_bar^(1 - beta2) infinite, not a ZeroDivisionError.
    c1 = 2 ** ((alpha1 + 1) / 2) * min(l1 - l3 / 2 * _power(dbar, 1 - alpha2), l3 / 2)
    c2 = f2 * min(l2 - l4 / 2 * _power(dbar, 1 - beta2), l4 / 2)
    if c1 <= 0 or c2 <= 0:
        return math.nan
    return 1 / (c1 * (1 - p1)) + 1 / (c2 * (q1 - 1))


def _golden_min(f, lo: float, hi: float, iters: int = 100) -> tuple[float, float]:
    """Minimise a unimodal ``f`` on ``[lo, hi]`` in log-space (pure Python, no SciPy at import)."""
    a, b = math.log(lo), math.log(hi)
    r = (math.sqrt(5) - 1) / 2
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(math.exp(c)), f(math.exp(d))
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(math.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(math.exp(d))
    x = math.exp((a + b) / 2)
    return x, f(x)


def _o4(lo: float, hi: float, dbar: float, mode: str, tag: str) -> Finding:
    """O4: the paper-literal window ``lo < D_bar < hi`` of Theorem 1 (errata B6).

    In corrected mode the lower limit is vacuous (any bound on ``sup|D|`` may be
    inflated into the window), so ``D_bar <= lo`` passes, saying so; only
    ``D_bar >= hi`` is a ``warn``. Paper mode tests the window as printed.
    """
    iv = Interval(lo, hi, "neither")
    eq, kind = "Thm 1 (paper-literal); errata B6", "sufficient" if mode == "paper" else "report-only"
    req = f"{fmt(lo)} < D_bar < {fmt(hi)}"
    caveat = "" if mode == "paper" else "; this does not certify the observer (its proof fails)"
    if mode != "paper" and dbar <= lo:
        return Finding("O4", "pass", dbar, req, hi - dbar, eq, kind,
                       f"D_bar = {fmt(dbar)} is below the window's lower limit {fmt(lo)}, which is vacuous (errata B6): the bound "
                       f"may be inflated into the window, so only D_bar < {fmt(hi)} matters{caveat}{tag}")
    ok = iv.contains(dbar)
    return Finding("O4", "pass" if ok else "fail", dbar, req, iv.margin(dbar), eq, kind,
                   f"D_bar = {fmt(dbar)} is {'inside' if ok else 'outside'} the paper's window{caveat}{tag}")


def _structure_findings(inp: Inputs, mode: str) -> list[Finding]:
    """O1-O3: gains positive, exponent ranges, ``alpha1 = (1 + alpha2)/2``, ``beta1 = (1 + beta2)/2``."""
    out: list[Finding] = []
    cons = PAPER_CONSTRAINTS if mode == "paper" else PARAMETER_CONSTRAINTS
    for i, li in enumerate(inp.l, start=1):
        fid, iv, eq = cons[f"observer.l{i}"]
        out.append(interval_finding(f"{fid}.l{i}", f"l{i}", li, iv, eq))
    for fid_name, exp2, exp1, given, name1 in (("alpha2", inp.alpha2, inp.alpha1, inp.alpha1_given, "alpha1"), ("beta2", inp.beta2, inp.beta1, inp.beta1_given, "beta1")):
        fid, iv, eq = cons[f"observer.{fid_name}"]
        why = "the paper's range" if mode == "paper" else "needed for the homogeneity proof"
        out.append(interval_finding(f"{fid}.{fid_name}", fid_name, exp2, iv, eq, why=why))
        want = (1 + exp2) / 2
        ok = is_close(exp1, want)
        out.append(Finding(f"{fid}.{name1}", "pass" if ok else "fail", exp1, f"{name1} = (1 + {fid_name})/2 = {fmt(want)}", -abs(exp1 - want) if not ok else 0.0, eq, "necessary",
                           f"{name1} {'matches' if ok else 'must equal'} (1 + {fid_name})/2 = {fmt(want)}" + ("" if given else " (derived)")))
    return out


def _paper_time(inp: Inputs, dbar: Optional[float], bounds: dict) -> list[Finding]:
    """Paper mode's O6: ``T_obs`` of Eq. (12) as printed (errata B1); fills ``bounds``."""
    if dbar is None:
        bounds["T_obs_status"] = "paper-literal: needs observer.disturbance_bound"
        return []
    t = paper_observer_time(inp.l, inp.alpha1, inp.alpha2, inp.beta1, inp.beta2, dbar, literal=True)
    ok = math.isfinite(t) and t > 0
    bounds["T_obs"] = t if math.isfinite(t) else None
    bounds["T_obs_status"] = "paper-literal (not a bound)"
    return [Finding("O6", "pass" if ok else "fail", t, "T_obs of Eq. (12) with p1 = alpha1 + 1/2 > 0", t if math.isfinite(t) else None, "(12), (17)", "sufficient",
                    (f"Eq. (12) as printed gives T_obs = {fmt(t)} s" if math.isfinite(t) else f"Eq. (12) as printed is undefined at D_bar = {fmt(dbar)} (a constant c1, c2 is not positive)")
                    + ("" if ok or not math.isfinite(t) else ": p1 = alpha1 + 1/2 > 1 makes the 'time' negative (errata B1)"))]


def _corrected_time(inp: Inputs, dbar: Optional[float], tag: str) -> list[Finding]:
    """Corrected mode's O5 (``T_obs`` uncertified), O6 (paper-intended formula, not a bound) and O7 (residual)."""
    out = [Finding("O5", "uncertified", None, "no closed-form T_obs (the proof of Theorem 1 fails)", None, "(12); errata R2, B2-B4", "estimate",
                   "the observer converges in fixed time for all l_i > 0, but no bound on T_obs is proven; see the optional empirical estimate")]
    plo, phi_ = positivity_window(inp.l, inp.alpha2, inp.beta2)
    f = lambda d: paper_observer_time(inp.l, inp.alpha1, inp.alpha2, inp.beta1, inp.beta2, d)  # noqa: E731
    if dbar is not None:
        t = f(dbar)
        if math.isfinite(t):
            text = f"the paper-intended formula gives {fmt(t)} s at D_bar = {fmt(dbar)}; NOT a bound (refuted by simulation){tag}"
        else:
            text = (f"the paper-intended formula is undefined at D_bar = {fmt(dbar)}: its constants c1, c2 are positive only for "
                    f"D_bar in ({fmt(plo)}, {fmt(phi_)}){tag}")
        out.append(Finding("O6", "info", t if math.isfinite(t) else None, f"T_obs^pap(D_bar = {fmt(dbar)})", None, "(12), (17) corrected exponents; errata R2", "estimate", text))
    elif plo < phi_:
        dmin, tmin = _golden_min(lambda d: f(d) if math.isfinite(f(d)) else math.inf, plo * (1 + 1e-9), phi_ * (1 - 1e-9))
        out.append(Finding("O6", "info", tmin, f"min over D_bar in ({fmt(plo)}, {fmt(phi_)}) of T_obs^pap", None, "(12), (17) corrected exponents; errata R2", "estimate",
                           f"the paper-intended formula is at least {fmt(tmin)} s (at D_bar = {fmt(dmin)}); NOT a bound (refuted by simulation)"))
    rate = inp.disturbance_rate_bound
    out.append(Finding("O7", "info", rate, "residual e_D_bar from sup|dD/dt| (simulation only)", None, "errata R2", "estimate",
                       "with |dD/dt| <= L the observer error is ultimately bounded, not convergent; |e_D| scales like L^(alpha1/alpha2) for small L"
                       + ("" if rate is None else f" (L = {fmt(rate)}{', estimated' if tag else ''})")))
    return out


def observer_findings(inp: Inputs, mode: str = "corrected") -> tuple[list[Finding], dict]:
    """O1-O7 (corrected) or the paper's Theorem 1 conditions (``mode="paper"``).

    O1-O3 are structural (gains positive, exponent ranges, ``alpha1 = (1 +
    alpha2)/2``, ``beta1 = (1 + beta2)/2``); if any fails, nothing else is reported.
    Then O4 (paper window, errata B6), and in corrected mode O5 (``T_obs``
    uncertified, errata B2-B4), O6 (paper-intended formula, not a bound) and O7
    (residual, estimate only); in paper mode O6 is Eq. (12) as printed. With the
    observer disabled there is one ``info`` finding.

    Parameters
    ----------
    inp : Inputs
        Observer gains, exponents and the optional bounds.
    mode : {"corrected", "paper"}
        ``"paper"`` uses the paper's narrower exponent ranges and makes O4/O6
        sufficient conditions; any other value means corrected.

    Returns
    -------
    findings : list of Finding
        The observer findings.
    bounds : dict
        ``T_obs`` (float or None), ``T_obs_status`` (str) and, once the structure
        passes, ``observer_window`` (``[lo, hi]``).
    """
    bounds: dict = {"T_obs": None, "T_obs_status": "uncertified"}
    if not inp.observer_enabled:
        bounds["T_obs_status"] = "disabled"
        return [Finding("O1", "info", None, "observer disabled", None, "(8)-(9)", "report-only", "the FTDO is disabled; D enters the loop uncompensated")], bounds
    out = _structure_findings(inp, mode)
    if not all(f.status == "pass" for f in out):
        return out, bounds
    lo, hi = theorem1_window(inp.l, inp.alpha2, inp.beta2)
    dbar = inp.disturbance_bound
    tag = " (D_bar estimated along the nominal run, see O8)" if inp.extra.get("disturbance_estimated") else ""
    bounds["observer_window"] = [lo, hi]
    if dbar is None:
        out.append(Finding("O4", "info", None, f"{fmt(lo)} < D_bar < {fmt(hi)}", None, "Thm 1 (paper-literal); errata B6", "sufficient" if mode == "paper" else "report-only",
                           f"Theorem 1 needs sup|D| < {fmt(hi)} (the lower limit {fmt(lo)} is vacuous: a bound may be inflated); give observer.disturbance_bound to test it"))
    else:
        out.append(_o4(lo, hi, dbar, mode, tag))
    if mode == "paper":
        return out + _paper_time(inp, dbar, bounds), bounds
    return out + _corrected_time(inp, dbar, tag), bounds


def empirical_observer_time(inp: Inputs, radii=(1.0, 1e2, 1e4), angles: int = 12, eps: float = 1e-3, t_max: float = 60.0) -> Optional[float]:
    """Empirical sup settling time of the nominal error system (10)-(11), ``dD/dt = 0``.

    Integrates ``e_z' = e_D - l1 sig(e_z, a1) - l2 sig(e_z, b1)``,
    ``e_D' = -l3 sig(e_z, a2) - l4 sig(e_z, b2)`` from initial conditions on circles of
    the given radii until ``||e|| <= eps`` (SciPy ``solve_ivp`` with a terminal event).
    An ESTIMATE (checker item O5), never a bound; returns None if a run does not settle.

    Parameters
    ----------
    inp : Inputs
        Observer gains and exponents.
    radii : sequence of float
        Radii of the circles of initial errors ``(e_z, e_D)``.
    angles : int
        Initial conditions per circle, equally spaced.
    eps : float
        Radius of the target ball ``||e|| <= eps``.
    t_max : float
        Integration horizon per run, in seconds.

    Returns
    -------
    float or None
        The largest time to reach the ball over all runs, in seconds; None if any
        run does not reach it within ``t_max``.
    """
    import numpy as np
    from scipy.integrate import solve_ivp

    l1, l2, l3, l4 = inp.l
    a1, a2, b1, b2 = inp.alpha1, inp.alpha2, inp.beta1, inp.beta2

    def sig(x, a):
        return math.copysign(abs(x) ** a, x)

    def rhs(t, y):
        ez, ed = y
        return [ed - l1 * sig(ez, a1) - l2 * sig(ez, b1), -l3 * sig(ez, a2) - l4 * sig(ez, b2)]

    def reached(t, y):
        return math.hypot(y[0], y[1]) - eps

    reached.terminal = True
    reached.direction = -1
    worst = 0.0
    for r in radii:
        for th in np.linspace(0, 2 * math.pi, angles, endpoint=False):
            sol = solve_ivp(rhs, (0, t_max), [r * math.cos(th), r * math.sin(th)], method="LSODA", events=reached, rtol=1e-8, atol=1e-12)
            if not sol.t_events[0].size:
                return None
            worst = max(worst, float(sol.t_events[0][0]))
    return worst


__all__ = ["theorem1_window", "positivity_window", "paper_observer_time", "observer_findings", "empirical_observer_time", "disturbance_rows"]


def disturbance_rows(inp: Inputs, run: Optional[dict]):
    """O8: ``sup|D|`` and ``sup|dD/dt|`` of the lumped disturbance along the nominal run.

    When ``[simulation]`` gives a disturbance and the observer bounds are not
    declared, the estimates replace them in O4, O6 and O7 (each says so) and the
    row is ``conditional``: the bound is estimated on one run, not declared. A
    declared bound that the nominal run exceeds fails (the assumption is false).

    Parameters
    ----------
    inp : Inputs
        The declared ``disturbance_bound`` and ``disturbance_rate_bound``.
    run : dict or None
        The ``run`` part of `ftcontrol.loop_evidence.loop_evidence`; uses
        ``sup_D`` and ``sup_dD`` (per channel, None without a disturbance).

    Returns
    -------
    inputs : Inputs
        ``inp``, with the estimates filled in where nothing was declared.
    findings : list of Finding
        Zero or one O8 row.
    """
    import dataclasses

    if not run or run.get("sup_D") is None or not inp.observer_enabled:
        return inp, []
    d_est, r_est = max(run["sup_D"]), max(run["sup_dD"])
    eq = "Thm 1 (D bounded, dD/dt bounded); errata R2"
    declared_d, declared_r = inp.disturbance_bound, inp.disturbance_rate_bound
    bad = [f"{name} = {fmt(dec)} < {fmt(est)} on the nominal run" for name, dec, est in
           (("observer.disturbance_bound", declared_d, d_est), ("observer.disturbance_rate_bound", declared_r, r_est)) if dec is not None and dec < est]
    if bad:
        return inp, [Finding("O8", "fail", d_est, "declared bounds cover the nominal run", None, eq, "necessary",
                             "the declared disturbance bound is exceeded along the nominal run: " + "; ".join(bad))]
    if declared_d is not None and declared_r is not None:
        return inp, [Finding("O8", "pass", d_est, "declared bounds cover the nominal run", None, eq, "necessary",
                             f"the declared bounds cover the nominal run (sup|D| = {fmt(d_est)}, sup|dD/dt| = {fmt(r_est)})")]
    new = dataclasses.replace(inp, disturbance_bound=declared_d if declared_d is not None else d_est,
                              disturbance_rate_bound=declared_r if declared_r is not None else r_est,
                              extra={**inp.extra, "disturbance_estimated": True})
    return new, [Finding("O8", "conditional", d_est, "sup|D|, sup|dD/dt| declared", None, eq, "estimate",
                         f"sup|D| = {fmt(d_est)} and sup|dD/dt| = {fmt(r_est)} are ESTIMATED along the nominal run from simulation.disturbance, "
                         "not declared; the observer rows use them (declare observer.disturbance_bound and disturbance_rate_bound to own them)")]
