"""DETM conditions D1-D4 and D6 (Eqs. 26-28, 38-39, 43; errata R4).

Which conditions apply to a trigger kind, and which fields ``D1`` checks, is read off
the kind's declaration (`symbolic.problem.settings.TRIGGER_KINDS`, ``inp.rule``), so a new
kind declares its conditions there rather than here.
"""
from __future__ import annotations

import math
from typing import Optional

from .findings import Finding, PARAMETER_CONSTRAINTS, compare, fmt, interval_finding
from .inputs import Inputs
from .lemmas import solve_increasing


def parameter_findings(inp: Inputs) -> list[Finding]:
    """D1: the declared ranges of the fields the trigger kind reads (Eqs. 27-28).

    For the dynamic kinds ``sigma, eta, mu > 0``, ``theta(0), m, dwell >= 0``; a
    static trigger checks only ``eta``, ``m`` and ``dwell``.

    Parameters
    ----------
    inp : Inputs
        The validated numbers.

    Returns
    -------
    list of Finding
        One necessary finding per parameter, or one ``info`` finding for a
        periodic trigger.
    """
    if "D1" not in inp.rule.findings:
        return [Finding("D1", "info", None, "periodic transmission", None, "(27)-(28)", "report-only", "the trigger is periodic: every sample is transmitted, no DETM conditions apply")]
    out = []
    for name in inp.rule.uses:
        if f"trigger.{name}" in PARAMETER_CONSTRAINTS:
            fid, iv, eq = PARAMETER_CONSTRAINTS[f"trigger.{name}"]
            out.append(interval_finding(f"{fid}.{name}", name, getattr(inp, name), iv, eq))
    return out


def sign_finding(inp: Inputs) -> list[Finding]:
    """D2: theta stays >= 0 (Girard's sign, fixed-time kind included; or the paper's sign with projection and mu > sigma).

    The paper's sign without projection fails (errata D1, D2).

    Parameters
    ----------
    inp : Inputs
        The validated numbers.

    Returns
    -------
    list of Finding
        One necessary ``D2`` finding; empty unless the kind carries ``theta``.
    """
    if "D2" not in inp.rule.findings:
        return []
    eq = "(28), Thm 2 Part 2 corrected; errata D1, D2"
    if inp.sign == "girard":
        return [Finding("D2", "pass", inp.mu, "theta' = -mu theta + eta e_n^2 + m - eps^2 (mu > 0)", inp.mu, eq, "necessary",
                        "with Girard's sign theta' >= 0 at theta = 0 between events, so theta stays non-negative")]
    if inp.projection:
        ok = compare(inp.mu, inp.sigma, ">")
        return [Finding("D2", "pass" if ok else "fail", inp.mu, f"mu > sigma = {fmt(inp.sigma)} (paper sign with projection)", inp.mu - inp.sigma, eq, "necessary",
                        "with projection theta <= theta(0) exp(-(mu - sigma) t): a decaying budget" if ok else "the paper's sign with projection needs mu > sigma")]
    return [Finding("D2", "fail", None, "sign = \"girard\", kind = \"fixed_time\", or projection = true", None, eq, "necessary",
                    "the paper's sign of Eq. (28) drives theta negative right after every event (errata D1); use sign = \"girard\" or projection = true")]


def paper_findings(inp: Inputs, mode: str) -> list[Finding]:
    """D3: the paper-literal (38), (39) and ``eta < k_n3`` (sufficient in paper mode only).

    (38): ``k_n3 > 1/2 + (1 + sigma) eta/2 + sigma eta/2`` and ``eta < k_n3`` per
    channel (errata C3, D5); (39): ``mu > 1 + sigma`` for a dynamic trigger (errata D6).

    Parameters
    ----------
    inp : Inputs
        The validated numbers.
    mode : {"corrected", "paper"}
        ``"paper"`` makes the findings sufficient, anything else report-only.

    Returns
    -------
    list of Finding
        Empty unless ``D3`` applies to the trigger kind.
    """
    if "D3" not in inp.rule.findings:
        return []
    kind = "sufficient" if mode == "paper" else "report-only"
    s, e, mu = inp.sigma, inp.eta, inp.mu
    out = []
    thr38 = 0.5 + (1 + s) * e / 2 + s * e / 2
    for ch in inp.channels:
        kn3 = ch.k3[-1]
        ok = compare(kn3, thr38, ">")
        out.append(Finding(f"D3[{ch.name}].38", "pass" if ok else "fail", kn3, f"k_n3 > 1/2 + (1+sigma) eta/2 + sigma eta/2 = {fmt(thr38)}", kn3 - thr38, "(38)", kind,
                           f"paper's condition (38): k_n3 = {fmt(kn3)} {'>' if ok else '<='} {fmt(thr38)}"))
        ok = compare(e, kn3, "<")
        out.append(Finding(f"D3[{ch.name}].eta", "pass" if ok else "fail", e, f"eta < k_n3 = {fmt(kn3)}", kn3 - e, "(27), Table 1", kind,
                           f"paper's stated condition eta < k_n3 (not derived anywhere, errata D5): eta = {fmt(e)}"))
    if inp.rule.theta:
        thr39 = 1 + s
        ok = compare(mu, thr39, ">")
        out.append(Finding("D3.39", "pass" if ok else "fail", mu, f"mu > 1 + sigma = {fmt(thr39)}", mu - thr39, "(39)", kind,
                           f"paper's condition (39): mu = {fmt(mu)} {'>' if ok else '<='} {fmt(thr39)}"))
    return out


def miet(m: float, C_H: float, h: float, L: float) -> float:
    """MIET lower bound ``tau`` with ``C_H tau^h + L tau = sqrt(m)`` (errata R4, corrected (43)).

    Parameters
    ----------
    m : float
        Absolute trigger threshold ``m >= 0``.
    C_H : float
        Hoelder constant of ``eps`` on the compact set (user-supplied).
    h : float
        Hoelder exponent, ``min(gamma1, gamma2 - 1)``.
    L : float
        Lipschitz-type bound on ``eps`` (user-supplied).

    Returns
    -------
    float
        ``tau`` in seconds, by bisection (`solve_increasing`); ``inf`` if not reached.
    """
    return solve_increasing(lambda t: C_H * t ** h + L * t, math.sqrt(m))


def zeno_finding(inp: Inputs, C_H: Optional[float] = None, L: Optional[float] = None) -> list[Finding]:
    """D4: a uniform MIET needs ``m > 0`` or a dwell time (errata D3).

    Parameters
    ----------
    inp : Inputs
        The validated numbers.
    C_H : float, optional
        Hoelder constant for `miet`; with ``L`` and ``m > 0`` the MIET is computed.
    L : float, optional
        Lipschitz-type bound for `miet`.

    Returns
    -------
    list of Finding
        One report-only ``D4`` finding; empty unless ``D4`` applies to the kind.
    """
    if "D4" not in inp.rule.findings:
        return []
    eq = "(43) corrected; errata D3, R4"
    if inp.dwell > 0:
        return [Finding("D4", "pass", inp.dwell, "dwell > 0", inp.dwell, eq, "report-only", f"the dwell time {fmt(inp.dwell)} s is a MIET by construction")]
    if inp.m > 0:
        h = min(inp.gamma1, inp.gamma2 - 1)
        if C_H is not None and L is not None and h > 0:
            tau = miet(inp.m, C_H, h, L)
            return [Finding("D4", "pass", tau, f"C_H tau^h + L tau = sqrt(m), h = {fmt(h)}", tau, eq, "report-only", f"MIET >= {fmt(tau)} s on the compact set where C_H, L hold")]
        return [Finding("D4", "info", inp.m, "m > 0; MIET needs user bounds C_H, L", None, eq, "report-only", "m > 0 excludes Zeno given a patched law; MIET: not computable without C_H and L")]
    return [Finding("D4", "info", inp.m, "m > 0 or dwell > 0", inp.m, eq, "report-only",
                    "no uniform MIET is provable in continuous time (m = 0, no dwell); the sample grid still prevents Zeno in the implementation")]


def ft_detm(a1: float, a2: float, p: float, q: float, rho: float, mu1: float, mu2: float) -> tuple[float, float]:
    """D6: ``A1 = min(a1, w^(1-p) mu1)``, ``A2 = 2^(1-q) min(a2, w^(1-q) mu2)``, ``w = 1/(2 rho)``.

    For ``W = V_e + w theta`` with ``theta' = ... - mu1 theta^p - mu2 theta^q``
    (errata R4): ``w mu1 theta^p = w^(1-p) mu1 (w theta)^p``, and the sum of the
    two ``V^q`` terms loses ``2^(1-q)``.

    Parameters
    ----------
    a1, a2 : float
        Controller constants of ``V_e' <= -a1 V_e^p - a2 V_e^q`` (`channel_bound`).
    p, q : float
        The exponents of that inequality.
    rho : float
        Young weight of ``e_n eps``, ``rho > 0``.
    mu1, mu2 : float
        FT-DETM gains.

    Returns
    -------
    A1, A2 : float
        Constants of ``W' <= -A1 W^p - A2 W^q + delta``.
    """
    w = 1.0 / (2.0 * rho)
    return min(a1, w ** (1 - p) * mu1), 2 ** (1 - q) * min(a2, w ** (1 - q) * mu2)


def ft_findings(inp: Inputs) -> list[Finding]:
    """D6: FT-DETM gains ``mu1, mu2 > 0`` for ``kind = "fixed_time"``.

    Parameters
    ----------
    inp : Inputs
        The validated numbers.

    Returns
    -------
    list of Finding
        Two necessary findings; empty unless ``D6`` applies to the kind.
    """
    if "D6" not in inp.rule.findings:
        return []
    out = []
    for name in ("mu1", "mu2"):
        v = getattr(inp, name)
        ok = compare(v, 0.0, ">")
        out.append(Finding(f"D6.{name}", "pass" if ok else "fail", v, f"{name} > 0", v, "errata R4", "necessary",
                           f"FT-DETM gain {name} = {fmt(v)}" + ("" if ok else " must be > 0 for the theta^p, theta^q decay")))
    return out


def rule_findings(inp: Inputs) -> list[Finding]:
    """D7: what no proof covers for this trigger kind, as a named assumption of the bounds.

    Each statement the kind declares as ``unproven`` (`symbolic.problem.settings.TRIGGER_KINDS`)
    becomes one ``conditional`` finding: the settling-time bounds of the report hold
    only if that assumption does, and the verdict says so.

    Parameters
    ----------
    inp : Inputs
        The validated numbers.

    Returns
    -------
    list of Finding
        One finding per declared statement; empty for the kinds with a full proof.
    """
    if "D7" not in inp.rule.findings:
        return []
    rule = inp.rule
    return [Finding(f"D7.{k}" if len(rule.unproven) > 1 else "D7", "conditional", None, f"kind = {rule.name!r}: not proven", None,
                    rule.equation, "report-only", f"{text} (an assumption of the bounds, not shown for this trigger)")
            for k, text in enumerate(rule.unproven)]


__all__ = ["parameter_findings", "rule_findings", "sign_finding", "paper_findings", "miet", "zeno_finding", "ft_detm", "ft_findings"]
