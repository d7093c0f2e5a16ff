"""Sampled-data warnings: S1 (explicit Euler bands) and D5 (discrete theta positivity).

Errata R6. For ``x' = -k sig(x, b)`` one explicit Euler step of size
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

    Between events ``theta' >= -(mu + sigma) theta`` at the sample (errata R4, 5);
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
        out.append(Finding("S1.diverge", "pass" if ok else "fail", r, f"(2/(k dt))^(1/(b-1)) >= divergence_bound = {fmt(inp.divergence_bound)}", r - inp.divergence_bound, "errata R6", "report-only",
                           f"{name}: an Euler step diverges only beyond |e| = {fmt(r)}" + ("" if ok else "; reduce sample_time or the gain")))
    if slow:
        name, k, g = max(slow, key=lambda t: euler_chatter_band(t[1], t[2], dt))
        w = euler_chatter_band(k, g, dt)
        ok = compare(w, inp.settle_band, "<=")
        out.append(Finding("S1.chatter", "pass" if ok else "fail", w, f"(k dt/2)^(1/(1-g)) <= settle_band = {fmt(inp.settle_band)}", inp.settle_band - w, "errata R6", "report-only",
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
    if not inp.rule.theta or inp.sign == "paper" or not (inp.mu > 0 and inp.sigma > 0):
        return []
    euler, exact = theta_step_bounds(inp.mu, inp.sigma)
    bound = euler if update == "euler" else exact
    ok = compare(inp.dt, bound, "<")
    return [Finding("D5", "pass" if ok else "fail", inp.dt, f"dt < {'1/(mu+sigma)' if update == 'euler' else 'ln(1+mu/sigma)/mu'} = {fmt(bound)} ({update} update)", bound - inp.dt, "Alg. 1; errata R6", "sufficient",
                    f"sample_time {fmt(inp.dt)} s {'keeps' if ok else 'may not keep'} theta >= 0 (Euler bound {fmt(euler)} s, exact {fmt(exact)} s)")]





def step_rate(e: float, k1: float, k2: float, k3: float, g1: float, g2: float, dt: float) -> float:
    """``h(e) = dt (k1 |e|^(g1-1) + k2 |e|^(g2-1) + k3)``: one Euler step multiplies ``e`` by ``1 - h``.

    For the designed error dynamics ``e' = -k1 sig(e, g1) - k2 sig(e, g2) - k3 e``
    held over one sample (ZOH, forward Euler) the next error is ``e (1 - h(|e|))``.

    Parameters
    ----------
    e : float
        Error magnitude, ``> 0``.
    k1, k2, k3 : float
        Gains of the step.
    g1, g2 : float
        Exponents ``gamma1 < 1 < gamma2``.
    dt : float
        Sample time in seconds.

    Returns
    -------
    float
        ``h(e)``; ``inf`` on overflow.
    """
    try:
        return dt * (k1 * e ** (g1 - 1.0) + k2 * e ** (g2 - 1.0) + k3)
    except OverflowError:
        return math.inf


def contraction_radius(k1: float, k2: float, k3: float, g1: float, g2: float, dt: float) -> float:
    """The largest ``|e|`` at which one sampled step does not grow the error: upper root of ``h = 2``.

    ``h`` is convex in ``log |e|`` (a sum of exponentials), large at both ends for
    ``g1 < 1 < g2``. Beyond the upper root ``|1 - h| > 1`` and ``h`` increases, so
    the sampled error grows every step: divergence. Returns 0 when ``h > 2``
    everywhere (no amplitude contracts).

    Parameters
    ----------
    k1, k2, k3 : float
        Gains, ``k2 > 0``.
    g1, g2 : float
        Exponents ``0 < g1 < 1 < g2``.
    dt : float
        Sample time.

    Returns
    -------
    float
        The radius (``inf`` when ``k2 = 0``).
    """
    if k2 <= 0 or g2 <= 1:
        return math.inf
    h = lambda s: step_rate(math.exp(s), k1, k2, k3, g1, g2, dt)  # noqa: E731
    # minimum of h over s = log|e| (convex): golden section on a wide bracket
    a, b = -700.0, 700.0
    r = (math.sqrt(5) - 1) / 2
    for _ in range(200):
        c, d = b - r * (b - a), a + r * (b - a)
        if h(c) < h(d):
            b = d
        else:
            a = c
    smin = 0.5 * (a + b)
    if h(smin) > 2:
        return 0.0
    lo, hi = smin, 700.0
    if h(hi) <= 2:
        return math.inf
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if h(mid) <= 2:
            lo = mid
        else:
            hi = mid
    return math.exp(lo)


def sampled_findings(inp: Inputs, evidence) -> list[Finding]:
    """S2 (sampled-data feasibility at ``sample_time``, necessary) and S3 (input limit).

    The criterion (docs/verification.md):

    * ``S2.step``: ``|e_1(0)|`` and ``|e_n(0)|`` of every channel lie inside the
      contraction radius of the sampled error dynamics (`contraction_radius`);
      outside it the first sample over-corrects and the error grows every step;
    * ``S2.jump``: the first held command moves ``x_n`` by ``dt |g_n v*(0)|``, which
      must stay below ``simulation.divergence_bound``;
    * ``S2.run``: the compiled nominal loop at this sample time completes over
      ``simulation.duration`` (no divergence, nothing non-finite) and settles into
      ``simulation.settle_band`` within it (a bounded run that never settles fails);
    * ``S3``: an input limit active at ``t = 0`` makes the verdict conditional (the
      bound counts from the release); one still active at the end fails.

    Parameters
    ----------
    inp : Inputs
        Gains, exponents, ``dt`` and ``divergence_bound``.
    evidence : dict or None
        From `ftcontrol.loop_evidence.loop_evidence` (numbers only). None gives one
        conditional S2 row: the sampled loop was not examined.

    Returns
    -------
    list of Finding
        The S2 and S3 rows.
    """
    dt = inp.dt
    eq = "Alg. 1 (ZOH); errata R6"
    if evidence is None:
        return [Finding("S2", "conditional", None, "sampled loop examined at sample_time", None, eq, "necessary",
                        f"the sampled loop at dt = {fmt(dt)} s was not examined (no nominal-run numbers); `ftcontrol check` examines it")]
    out = []
    chans = {ch.name: ch for ch in inp.channels}
    for c in evidence.get("channels", []):
        if c["name"] in chans:
            out += _channel_rows(inp, chans[c["name"]], c, eq)
    run = evidence.get("run")
    if run is None:
        out.append(Finding("S2.run", "conditional", None, "compiled nominal run completes", None, eq, "necessary",
                           "the compiled nominal loop was not run (run=False / --no-run; analytic rows only), so the verdict cannot be certified"))
        return out
    ok = run.get("status") == "ok"
    st = run.get("settling_time")
    if ok and st is not None:
        msg = f"the compiled nominal loop at dt = {fmt(dt)} s completes {fmt(run.get('duration'))} s and settles at {fmt(st)} s"
        out.append(Finding("S2.run", "pass", run.get("fault_time"), "nominal run status ok and settles within simulation.duration", None, eq, "necessary", msg))
    elif ok:
        # Bounded is not enough: a fixed-time loop that has not reached the band by the
        # end of its own horizon has not shown that it converges (docs/verification.md).
        end = run.get("final_error")
        if end is not None and end < inp.settle_band:
            # Inside the band at the last sample, yet not settled: it entered too late to
            # show that it stays (the settling rule asks for the last 5 % of the horizon).
            where = (f"the final |e_1| = {fmt(end)} is inside the settle band {fmt(inp.settle_band)}, but the loop "
                     f"entered it only in the last 5 % of the horizon, too late to show that it stays")
        else:
            where = (f"the final |e_1| = {fmt(end) if end is not None else 'n/a'} is outside the settle band "
                     f"{fmt(inp.settle_band)}")
        msg = (f"the compiled nominal loop at dt = {fmt(dt)} s stays finite over simulation.duration = {fmt(run.get('duration'))} s "
               f"but does not settle: {where} (lengthen simulation.duration if the loop is only slow, else reduce sample_time or retune)")
        out.append(Finding("S2.run", "fail", end, f"|e_1| <= settle_band = {fmt(inp.settle_band)} by t = {fmt(run.get('duration'))} s",
                           None if end is None else inp.settle_band - end, eq, "necessary", msg))
    else:
        msg = f"the compiled nominal loop at dt = {fmt(dt)} s fails: {run.get('status')} at t = {fmt(run.get('fault_time'))} s"
        out.append(Finding("S2.run", "fail", run.get("fault_time"), "nominal run status ok", None, eq, "necessary", msg))
    if ok:
        out += _limit_findings(run)
    return out


def _channel_rows(inp: Inputs, ch, c: dict, eq: str) -> list[Finding]:
    """S2.step (e_1, e_n) and S2.jump of one channel from its numbers at x0."""
    dt = inp.dt
    out = []
    for label, key, i in (("e1", "e1", 0), ("en", "en", ch.n - 1)):
        if label == "en" and ch.n == 1:
            continue
        e = c.get(key)
        rad = contraction_radius(ch.k1[i], ch.k2[i], ch.k3[i], inp.gamma1, inp.gamma2, dt)
        fid = f"S2.step[{ch.name}].{label}"
        name = "e_1(0)" if label == "e1" else f"e_{ch.n}(0)"
        if e is None:
            out.append(Finding(fid, "fail", None, f"|{name}| finite", None, eq, "necessary", f"{name} is not finite at x0: the control law is undefined there"))
            continue
        ok = abs(e) <= rad
        h = step_rate(abs(e), ch.k1[i], ch.k2[i], ch.k3[i], inp.gamma1, inp.gamma2, dt) if e else 0.0
        where = (f"no error amplitude contracts at dt = {fmt(dt)} s (one sample over-corrects every |e|)" if rad == 0 else
                 f"{name} = {fmt(e)} is beyond the contraction radius {fmt(rad)} at dt = {fmt(dt)} s")
        msg = (f"{name} = {fmt(e)} lies inside the contraction radius {fmt(rad)} of the sampled error dynamics at dt = {fmt(dt)} s" if ok else
               f"{where}: the first sample multiplies {'it' if rad else name + ' = ' + fmt(e)} by {fmt(abs(1 - h))} and it grows every step "
               "(predicted divergence); reduce sample_time or the gains")
        out.append(Finding(fid, "pass" if ok else "fail", abs(e), f"|{name}| <= r(dt) = {fmt(rad)}", rad - abs(e) if math.isfinite(rad) else None, eq, "necessary", msg))
    v, g = c.get("v_star"), c.get("g_n")
    if v is not None and g is not None:
        jump = dt * abs(g * v)
        ok = jump < inp.divergence_bound
        out.append(Finding(f"S2.jump[{ch.name}]", "pass" if ok else "fail", jump, f"dt |g_n v*(0)| < divergence_bound = {fmt(inp.divergence_bound)}",
                           inp.divergence_bound - jump, eq, "necessary",
                           f"the first held command v*(0) = {fmt(v)} moves x_{ch.n} by about {fmt(jump)} in one sample"
                           + ("" if ok else ", beyond simulation.divergence_bound")))
    return out


def _limit_findings(run: dict) -> list[Finding]:
    eq = "(21)-(25) unsaturated; errata R6"
    kind = run.get("limit_kind")
    if kind is None:
        return []
    if run.get("saturated_at_end"):
        return [Finding("S3", "fail", None, "input limit releases", None, eq, "necessary",
                        "the input limit is still active at the end of the nominal run: the unsaturated certificate never applies")]
    if run.get("saturated_at_start"):
        rel = run.get("saturation_release")
        return [Finding("S3", "conditional", rel, "input limit inactive", None, eq, "necessary",
                        f"the input limit is active at t = 0, so the bound holds from the time the saturation releases (t = {fmt(rel)} s on the nominal run)")]
    return [Finding("S3", "pass", None, "input limit inactive", None, eq, "necessary", "the input limit is never active on the nominal run")]
__all__ = ["euler_divergence_radius", "euler_chatter_band", "theta_step_bounds", "euler_findings", "theta_findings", "step_rate", "contraction_radius", "sampled_findings"]
