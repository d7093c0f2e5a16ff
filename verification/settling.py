"""The controller-phase settling-time bounds of the corrected checklist (errata R3).

Per channel, C3 with the absorption of a linear-gain deficit (errata C1-C3) gives
the effective gains ``k~1, k~2``; from them C4 (aggregation constants, Eq. (40)),
C5 (``T_L1``, ``T*``, ``T(phi)`` of Lemma 1 and Eq. (30)), D6 (the FT-DETM
constants, errata R4), C6 (the residual set, Eq. (41)) and T1. The headline bound
is the channel maximum; the stacked variant uses one Lyapunov function.
`verification.report` calls `channel_terms` then `settling_findings`.
"""
from __future__ import annotations

import math

from symbolic.design import lyapunov_exponents

from . import controller as ctl
from . import trigger
from .findings import Finding, compare, fmt
from .inputs import Inputs
from .lemmas import patch_residual, residual_level, t_l1, t_phi, t_star


def delta_terms(inp: Inputs, opts: dict, ch) -> tuple[dict, list]:
    """The residual delta of errata R3 for one channel: known terms, and names of unknown ones.

    Parameters
    ----------
    inp : Inputs
        Singularity mode, patch width, trigger kind and parameters.
    opts : dict
        The check options (``theta_bar``, ``observer_error_bound``, ``rho_D``).
    ch : Channel
        The channel (its ``k1`` weights the patch residual).

    Returns
    -------
    terms : dict
        ``"patch"``, ``"trigger"``, ``"observer"`` -> their share of delta.
    unknown : list of str
        The terms that could not be bounded (named for the C6 message).
    """
    terms, unknown = {}, []
    if inp.singularity == "patched" and 0 < inp.gamma1 < 1 and inp.patch_width > 0:
        terms["patch"] = sum(ch.k1) * patch_residual(inp.patch_width, inp.gamma1)
    elif inp.singularity == "filter":
        unknown.append("command-filter residual O(tau sup|d alpha_1/dt|)")
    if inp.kind != "periodic":
        theta_term = 0.0
        if inp.kind == "dynamic":
            if inp.sign == "paper" and inp.projection:
                theta_term = inp.sigma * inp.theta0  # theta <= theta(0) exp(-(mu - sigma) t)
            elif opts["theta_bar"] is not None:
                theta_term = inp.sigma * float(opts["theta_bar"])
            else:
                unknown.append("sigma*theta_bar/(2 rho) (give theta_bar)")
        terms["trigger"] = (theta_term + inp.m) / (2 * inp.rho)
    if opts["observer_error_bound"] is not None:
        terms["observer"] = float(opts["observer_error_bound"]) ** 2 / (2 * opts["rho_D"])
    else:
        unknown.append("e_D_bar^2/(2 rho_D) (observer residual, uncertified)")
    return terms, unknown


def channel_terms(inp: Inputs, opts: dict, phi: float, rho_D: float) -> tuple[list, list, tuple, tuple, bool, list]:
    """Per channel: C3 with absorption (errata C1-C3), the C4 constants and the residual set's terms.

    Parameters
    ----------
    inp : Inputs
        Gains, exponents, coupling and trigger of every channel.
    opts : dict
        The check options (see `delta_terms`).
    phi : float
        The ``phi`` of ``T(phi)`` and of the residual set (Lemma 1).
    rho_D : float
        Young weight of the ``e_n e_D`` cross term (errata C2).

    Returns
    -------
    tuple
        ``(findings, channel bounds, k~1 of all steps, k~2 of all steps, whether
        every deficit was absorbed, residuals)``; a residual is ``(level, delta,
        terms, unknown)``.
    """
    findings, channel_bounds, k1_all, k2_all, absorbed_ok, residuals = [], [], [], [], True, []
    bracket = ctl.detm_bracket(inp)
    p, q = lyapunov_exponents(inp.gamma1, inp.gamma2)
    for ch in inp.channels:
        costs, known = ctl.coupling_costs(ch, inp.coupling, bracket, rho_D)
        fs, k1t, k2t = ctl.absorb(ch, costs, ch.name)
        if not known:
            fs = [Finding(f.id, "unknown", f.value, f.requirement + " (|g_i| not constant)", f.margin, f.equation, f.kind,
                          "a non-constant input gain g_i meets the paper coupling; its bound sup|g_i| is unknown: use coupling = \"standard\"") for f in fs]
        findings += fs
        if k1t is None:
            absorbed_ok = False
            continue
        k1_all += k1t
        k2_all += k2t
        cb = ctl.channel_bound(ch.name, ch.n, k1t, k2t, inp, phi)
        channel_bounds.append(cb)
        findings.append(Finding(f"C4[{ch.name}]", "info", cb.a2, f"a1 = 2^p min k~1 = {fmt(cb.a1)}, a2 = 2^q N^(1-q) min k~2 = {fmt(cb.a2)} (N = {cb.N})", None, "(40) corrected; errata A3, C5", "report-only",
                                f"aggregation constants a1 = {fmt(cb.a1)}, a2 = {fmt(cb.a2)} for {cb.N} errors"))
        terms, unknown = delta_terms(inp, opts, ch)
        delta = sum(terms.values())
        if not (math.isfinite(delta) and delta >= 0):
            # A trigger setting outside its range (e.g. m < 0) already fails D1;
            # the residual set is then not defined, rather than a crash.
            unknown.append("delta (a trigger parameter fails D1)")
            level = math.nan
        else:
            level = residual_level(cb.a1, cb.a2, p, q, phi, delta)
        residuals.append((level, delta, terms, unknown))
    return findings, channel_bounds, tuple(k1_all), tuple(k2_all), absorbed_ok, residuals


def settling_findings(inp: Inputs, opts: dict, channel_bounds: list, k_all: tuple, residuals: list, bounds: dict) -> list:
    """D6, C5 (T_L1, T*, T(phi) of Lemma 1, Eq. (30)), C6 (residual set, Eq. (41)) and T1.

    Parameters
    ----------
    inp : Inputs
        Trigger kind and FT-DETM constants (``mu1``, ``mu2``, ``rho``), orders.
    opts : dict
        The check options (``bound``, ``settling_time``).
    channel_bounds : list of ChannelBound
        From `channel_terms`, every deficit absorbed.
    k_all : tuple
        ``(k~1, k~2)`` of all steps, for the stacked variant.
    residuals : list
        From `channel_terms`.
    bounds : dict
        The report's bounds, with ``p``, ``q``, ``phi``; ``T_L1``, ``T_star``,
        ``T_phi``, ``certificate``, ``stacked`` and the residual set are added.

    Returns
    -------
    list of Finding
    """
    findings = []
    p, q, phi = bounds["p"], bounds["q"], bounds["phi"]
    use_ft = inp.kind == "fixed_time" and inp.mu1 > 0 and inp.mu2 > 0
    rows = []
    for cb in channel_bounds:
        a1, a2 = (trigger.ft_detm(cb.a1, cb.a2, p, q, inp.rho, inp.mu1, inp.mu2) if use_ft else (cb.a1, cb.a2))
        rows.append((t_l1(a1, a2, p, q), t_star(a1, a2, p, q), t_phi(a1, a2, p, q, phi), a1, a2))
        if use_ft:
            findings.append(Finding(f"D6[{cb.name}]", "info", a2, f"A1 = min(a1, w^(1-p) mu1) = {fmt(a1)}, A2 = 2^(1-q) min(a2, w^(1-q) mu2) = {fmt(a2)}", None, "errata R4", "report-only",
                                    f"FT-DETM constants for W = V_e + theta/(2 rho): A1 = {fmt(a1)}, A2 = {fmt(a2)}"))
    bounds["T_L1"] = max(r[0] for r in rows)
    bounds["T_star"] = max(r[1] for r in rows)
    bounds["T_phi"] = max(r[2] for r in rows)
    bounds["certificate"] = "FT-DETM (W = V_e + theta/(2 rho))" if use_ft else "V_e (cascade after T_obs)"
    N = sum(inp.orders)
    st = ctl.channel_bound("stacked", N, k_all[0], k_all[1], inp, phi)
    sa1, sa2 = trigger.ft_detm(st.a1, st.a2, p, q, inp.rho, inp.mu1, inp.mu2) if use_ft else (st.a1, st.a2)
    bounds["stacked"] = {"N": N, "a1": sa1, "a2": sa2, "T_L1": t_l1(sa1, sa2, p, q), "T_star": t_star(sa1, sa2, p, q)}
    chosen = bounds["T_star"] if opts["bound"] == "star" else bounds["T_L1"]
    budget = opts["settling_time"]
    label = "T*" if opts["bound"] == "star" else "T_L1"
    if budget is None:
        findings.append(Finding("C5", "pass", chosen, f"T_L1 = {fmt(bounds['T_L1'])} s, T* = {fmt(bounds['T_star'])} s, T(phi={fmt(phi)}) = {fmt(bounds['T_phi'])} s", None, "(30), Lemma 1; errata A1, A2", "sufficient",
                                f"controller phase settles within T* = {fmt(bounds['T_star'])} s (conditional on |e_D| <= e_D_bar after T_obs)"))
    else:
        ok = compare(chosen, float(budget), "<=")
        findings.append(Finding("C5", "pass" if ok else "fail", chosen, f"{label} <= settling_time = {fmt(budget)}", float(budget) - chosen, "(30), Lemma 1; errata A1, A2", "sufficient",
                                f"{label} = {fmt(chosen)} s {'meets' if ok else 'exceeds'} the budget {fmt(budget)} s"))
    level, delta, terms, unknown = max(residuals, key=lambda r: r[0])
    bounds.update(delta=delta, delta_terms=terms, delta_unknown=unknown, residual_level=level, residual_error=math.sqrt(2 * level))
    findings.append(Finding("C6", "info", level, f"V_e <= min[(delta/((1-phi) a1))^(1/p), (delta/((1-phi) a2))^(1/q)], delta = {fmt(delta)}" + (" + unknown terms" if unknown else ""), None, "(41) corrected; errata R1, R3", "report-only",
                            f"residual set V_e <= {fmt(level)} (|e_i| <= {fmt(math.sqrt(2 * level))}) from the known terms" + (f"; not included: {', '.join(unknown)}" if unknown else "")))
    # T1 is reported, not gated: T_obs has no closed-form bound (O5), so no problem could
    # ever pass it, and a "sufficient" row left uncertified would contradict a certified verdict.
    findings.append(Finding("T1", "uncertified", bounds["T_phi"], f"T_tot <= T_obs + T(phi) = T_obs + {fmt(bounds['T_phi'])} s (channel max)", None, "errata R3", "report-only",
                            "total settling time inherits the observer's uncertified T_obs; the verdict covers the controller phase after it"))
    return findings


__all__ = ["delta_terms", "channel_terms", "settling_findings"]
