"""Sampled-data warnings: S1 (explicit Euler bands) and D5 (discrete theta positivity).

Math-audit section 5. For ``x' = -k sig(x, b)`` one explicit Euler step of size
``dt`` overshoots zero (and diverges for ``b > 1``) when ``k |x|^(b-1) dt > 2``:
``|x| > (2/(k dt))^(1/(b-1))`` for ``b > 1``, and it chatters inside
``|x| < (k dt/2)^(1/(1-b))`` for ``b < 1``.
"""
from __future__ import annotations

import math

from .findings import Finding, compare, fmt
from .inputs import Inputs


def euler_divergence_radius(k: float, b: float, dt: float) -> float:
    """``(2/(k dt))^(1/(b-1))`` for ``b > 1``: beyond it an Euler step of ``-k sig(x,b)`` diverges.

    Parameters
    ----------
    k : float
        Gain ``k > 0``.
    b : float
        Exponent ``b > 1``.
    dt : float
        Step size in seconds.

    Returns
    -------
    float
        The radius ``|x|`` (not validated; ``b = 1`` divides by zero).
    """
    # In logs: for b just above 1 the power overflows a float; the radius is then inf.
    log_r = math.log(2.0 / (k * dt)) / (b - 1.0)
    return math.exp(log_r) if log_r < 709.0 else math.inf


def euler_chatter_band(k: float, g: float, dt: float) -> float:
    """``(k dt/2)^(1/(1-g))`` for ``g < 1``: inside it an Euler step of ``-k sig(x,g)`` overshoots.

    Parameters
    ----------
    k : float
        Gain ``k > 0``.
    g : float
        Exponent ``0 < g < 1``.
    dt : float
        Step size in seconds.

    Returns
    -------
    float
        Half-width of the chattering band (not validated).
    """
    # In logs, like the divergence radius: g just below 1 would overflow (or underflow).
    log_r = math.log(k * dt / 2.0) / (1.0 - g)
    return math.exp(log_r) if log_r < 709.0 else math.inf


def theta_step_bounds(mu: float, sigma: float) -> tuple[float, float]:
    """Largest ``dt`` keeping theta >= 0 (Girard sign): Euler ``1/(mu+sigma)``, exact ``ln(1+mu/sigma)/mu``.

    Between events ``theta' >= -(mu + sigma) theta`` at the sample (audit 2.4, 5);
    "exact" integrates ``theta`` over a step with the sampled right-hand side.

    Parameters
    ----------
    mu : float
        Decay rate ``mu > 0``.
    sigma : float
        Dynamic gain ``sigma > 0``.

    Returns
    -------
    euler, exact : float
        The two step-size bounds in seconds.
    """
    return 1.0 / (mu + sigma), math.log1p(mu / sigma) / mu


def euler_findings(inp: Inputs) -> list[Finding]:
    """S1: flag the Euler bands when they reach the settle band or the divergence bound.

    The fastest ``sig(., b > 1)`` term (controller ``k2``, observer ``l2``) gives
    ``S1.diverge`` (radius ``>= divergence_bound`` passes), the slowest
    ``sig(., g < 1)`` term (``k1``, ``l1``) gives ``S1.chatter`` (band ``<=
    settle_band`` passes); both are report-only.

    Parameters
    ----------
    inp : Inputs
        Uses ``dt``, the gains, exponents, ``settle_band`` and ``divergence_bound``.

    Returns
    -------
    list of Finding
        Up to two findings, or one necessary ``S1`` failure when ``dt <= 0``.
    """
    dt = inp.dt
    if not dt > 0:
        return [Finding("S1", "fail", dt, "sample_time > 0", dt, "Alg. 1", "necessary", "simulation.sample_time must be > 0")]
    fast, slow = [], []
    if 1 < inp.gamma2:
        for ch in inp.channels:
            fast += [(f"controller k2 ({ch.name})", k, inp.gamma2) for k in ch.k2 if k > 0]
    if 0 < inp.gamma1 < 1:
        for ch in inp.channels:
            slow += [(f"controller k1 ({ch.name})", k, inp.gamma1) for k in ch.k1 if k > 0]
    l1, l2, l3, l4 = inp.l
    if inp.observer_enabled and inp.beta1 > 1 and l2 > 0:
        fast.append(("observer l2", l2, inp.beta1))
    if inp.observer_enabled and 0 < inp.alpha1 < 1 and l1 > 0:
        slow.append(("observer l1", l1, inp.alpha1))
    out = []
    if fast:
        name, k, b = min(fast, key=lambda t: euler_divergence_radius(t[1], t[2], dt))
        r = euler_divergence_radius(k, b, dt)
        ok = compare(r, inp.divergence_bound, ">=")
        out.append(Finding("S1.diverge", "pass" if ok else "fail", r, f"(2/(k dt))^(1/(b-1)) >= divergence_bound = {fmt(inp.divergence_bound)}", r - inp.divergence_bound, "audit 5", "report-only",
                           f"{name}: an Euler step diverges only beyond |e| = {fmt(r)}" + ("" if ok else "; reduce sample_time or the gain")))
    if slow:
        name, k, g = max(slow, key=lambda t: euler_chatter_band(t[1], t[2], dt))
        w = euler_chatter_band(k, g, dt)
        ok = compare(w, inp.settle_band, "<=")
        out.append(Finding("S1.chatter", "pass" if ok else "fail", w, f"(k dt/2)^(1/(1-g)) <= settle_band = {fmt(inp.settle_band)}", inp.settle_band - w, "audit 5", "report-only",
                           f"{name}: Euler chatters inside |e| < {fmt(w)}" + ("" if ok else ", wider than the settle band")))
    return out


def theta_findings(inp: Inputs, update: str = "euler") -> list[Finding]:
    """D5: discrete theta positivity, ``dt < 1/(mu+sigma)`` (Euler) or ``ln(1+mu/sigma)/mu`` (exact).

    Parameters
    ----------
    inp : Inputs
        Uses ``kind``, ``sign``, ``mu``, ``sigma`` and ``dt``.
    update : {"euler", "exact"}
        How ``theta`` is updated; any value other than ``"euler"`` uses the exact bound.

    Returns
    -------
    list of Finding
        One sufficient ``D5`` finding; empty unless the trigger is dynamic, the
        sign is not ``"paper"`` and ``mu, sigma > 0``.
    """
    if inp.kind != "dynamic" or inp.sign == "paper" or not (inp.mu > 0 and inp.sigma > 0):
        return []
    euler, exact = theta_step_bounds(inp.mu, inp.sigma)
    bound = euler if update == "euler" else exact
    ok = compare(inp.dt, bound, "<")
    return [Finding("D5", "pass" if ok else "fail", inp.dt, f"dt < {'1/(mu+sigma)' if update == 'euler' else 'ln(1+mu/sigma)/mu'} = {fmt(bound)} ({update} update)", bound - inp.dt, "Alg. 1; audit 5", "sufficient",
                    f"sample_time {fmt(inp.dt)} s {'keeps' if ok else 'may not keep'} theta >= 0 (Euler bound {fmt(euler)} s, exact {fmt(exact)} s)")]


__all__ = ["euler_divergence_radius", "euler_chatter_band", "theta_step_bounds", "euler_findings", "theta_findings"]
