"""Backstepping conditions C1-C8 and the controller-phase settling-time bounds.

Corrected conditions are those of errata R3; the paper's literal
Eq. (30) constants are computed by `paper_bounds`. Channels are checked one by one
with ``N = n_j`` and the headline bound is the channel maximum (errata R3,
checklist T1); the stacked variant uses one Lyapunov function with ``N = sum n_j``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from symbolic.errors import DerivationError
from symbolic.design import lyapunov_exponents, patch_plan

from .findings import Finding, compare, fmt, interval_finding, PARAMETER_CONSTRAINTS
from .inputs import Channel, Inputs
from .lemmas import aggregation_constants, patch_residual, t_l1, t_phi, t_star, residual_level


def detm_bracket(inp: Inputs) -> float:
    """Quadratic cost of ``e_n eps`` in ``c_n``: ``rho/2 + eta/(2 rho)`` (errata R3, R4).

    From ``e_n eps <= rho/2 e_n^2 + eps^2/(2 rho)`` and, between events,
    ``eps^2 <= sigma theta + eta e_n^2 + m``. Periodic transmission has no hold
    error at the samples, hence no cost.

    Parameters
    ----------
    inp : Inputs
        Uses ``kind``, ``rho`` and ``eta``.

    Returns
    -------
    float
        ``0`` for ``kind = "periodic"``, else ``rho/2 + eta/(2 rho)`` (equal to
        ``sqrt(eta)`` at the default ``rho = sqrt(eta)``).
    """
    if inp.kind == "periodic":
        return 0.0
    return inp.rho / 2.0 + inp.eta / (2.0 * inp.rho)


def coupling_costs(ch: Channel, coupling: str, bracket: float, rho_D: float) -> tuple[tuple[float, ...], bool]:
    """The quadratic costs ``c_1..c_n`` of errata R3 for one channel.

    Paper structure: the cross terms ``g_i e_i e_{i+1}`` (i < n) are dominated by
    ``|g_i|/2 (e_i^2 + e_{i+1}^2)``, i.e. ``c = (1/2, 1, ..., 1, 1/2)`` for unit gains.
    Standard structure (``-g_{i-1} e_{i-1}`` added): they cancel exactly. Both add
    ``bracket`` (the DETM) and ``rho_D/2`` (from ``e_n e_D``) to ``c_n``.

    Parameters
    ----------
    ch : Channel
        The channel (order and ``|g_i|``).
    coupling : {"standard", "paper"}
        Controller structure; any value other than ``"paper"`` is treated as standard.
    bracket : float
        DETM cost, from `detm_bracket`.
    rho_D : float
        Young weight of ``e_n e_D``; contributes ``rho_D/2``.

    Returns
    -------
    costs : tuple of float
        ``c_1 .. c_n``.
    known : bool
        False when the paper structure meets a non-constant input gain ``g_i``
        (its bound ``sup |g_i|`` is not known here).
    """
    n = ch.n
    c = [0.0] * n
    known = True
    if coupling == "paper":
        for i in range(n - 1):
            g = ch.g_abs[i]
            if g is None:
                known = False
                g = 1.0
            c[i] += g / 2.0
            c[i + 1] += g / 2.0
    c[n - 1] += bracket + rho_D / 2.0
    return tuple(c), known


@dataclass(frozen=True)
class ChannelBound:
    """Corrected constants and bounds of one channel (or of the stack).

    Attributes
    ----------
    name : str
        Channel label, or ``"stacked"`` for the stack.
    N : int
        Number of aggregated errors (``n_j``, or ``sum n_j`` for the stack).
    k1_tilde, k2_tilde : tuple of float
        Effective gains after deficit absorption (`absorb`).
    a1, a2 : float
        Aggregated decay constants of ``V' <= -a1 V^p - a2 V^q`` (errata C5).
    T_L1 : float
        Lemma 1 bound, Eq. (2), in seconds.
    T_star : float
        Least bound ``T*`` (errata A2), in seconds.
    T_phi : float
        Practical bound ``T(phi)`` (errata A1, R1), in seconds.
    """

    name: str
    N: int
    k1_tilde: tuple
    k2_tilde: tuple
    a1: float
    a2: float
    T_L1: float
    T_star: float
    T_phi: float

    def to_dict(self) -> dict:
        """Plain dict of the fields (tuples as lists), for JSON.

        Returns
        -------
        dict
            Field name to value.
        """
        return {"name": self.name, "N": self.N, "k1_tilde": list(self.k1_tilde), "k2_tilde": list(self.k2_tilde), "a1": self.a1, "a2": self.a2, "T_L1": self.T_L1, "T_star": self.T_star, "T_phi": self.T_phi}


def exponent_findings(inp: Inputs) -> list[Finding]:
    """C1: ``0 < gamma1 < 1 < gamma2`` (Eq. 21), needed for the ``V^p``/``V^q`` form.

    Parameters
    ----------
    inp : Inputs
        Uses ``gamma1`` and ``gamma2``.

    Returns
    -------
    list of Finding
        ``C1.gamma1`` and ``C1.gamma2`` (necessary).
    """
    out = []
    for name in ("gamma1", "gamma2"):
        fid, iv, eq = PARAMETER_CONSTRAINTS[f"controller.{name}"]
        out.append(interval_finding(f"{fid}.{name}", name, getattr(inp, name), iv, eq, why="needed for the V^p/V^q form"))
    return out


def gain_sign_findings(inp: Inputs) -> list[Finding]:
    """C2: ``k_i1, k_i2 > 0`` and ``k_i3 >= 0`` for every step of every channel.

    Parameters
    ----------
    inp : Inputs
        Uses the channels' gains.

    Returns
    -------
    list of Finding
        One finding per channel and gain name, for the step with the smallest margin.
    """
    out = []
    for ch in inp.channels:
        for name in ("k1", "k2", "k3"):
            fid, iv, eq = PARAMETER_CONSTRAINTS[f"controller.{name}[i]"]
            vals = getattr(ch, name)
            worst = min(range(ch.n), key=lambda i: iv.margin(vals[i]))
            label = f"{name}[{worst}]"
            f = interval_finding(f"{fid}[{ch.name}].{name}", label, vals[worst], iv, eq)
            out.append(f)
    return out


def absorb(ch: Channel, costs: tuple, label: str) -> tuple[list[Finding], Optional[tuple], Optional[tuple]]:
    """C3 with deficit absorption (errata R3) for one channel.

    ``k_i3 >= c_i`` passes. Otherwise the deficit ``Delta_i = c_i - k_i3`` is absorbed
    through ``e^2 <= |e|^(1+gamma1) + |e|^(1+gamma2)``, which needs ``k_i1 > Delta_i``
    and ``k_i2 > Delta_i`` and leaves ``k~_i1 = k_i1 - Delta_i``, ``k~_i2 = k_i2 - Delta_i``.

    Parameters
    ----------
    ch : Channel
        The channel's gains.
    costs : tuple of float
        ``c_1 .. c_n`` from `coupling_costs`.
    label : str
        Channel label used in the finding ids ``C3[label].i``.

    Returns
    -------
    findings : list of Finding
        One sufficient-condition finding per step.
    k1_tilde, k2_tilde : tuple of float or None
        The effective gains, or None for both when any step fails.
    """
    out = []
    k1t, k2t = [], []
    ok_all = True
    for i in range(ch.n):
        c, k3 = costs[i], ch.k3[i]
        eq = "(37)-(38) corrected; errata R3"
        req = f"k3[{i}] >= c_{i + 1} = {fmt(c)}"
        if compare(k3, c, ">="):
            out.append(Finding(f"C3[{label}].{i + 1}", "pass", k3, req, k3 - c, eq, "sufficient", f"linear gain k3[{i}] = {fmt(k3)} covers the quadratic cost {fmt(c)}"))
            k1t.append(ch.k1[i])
            k2t.append(ch.k2[i])
            continue
        d = c - k3
        ok = compare(ch.k1[i], d, ">") and compare(ch.k2[i], d, ">")
        margin = min(ch.k1[i], ch.k2[i]) - d
        req_abs = f"{req}, or k1[{i}], k2[{i}] > deficit {fmt(d)}"
        if ok:
            msg = f"k3[{i}] = {fmt(k3)} is {fmt(d)} short of {fmt(c)}; the deficit is absorbed, effective k1, k2 = {fmt(ch.k1[i] - d)}, {fmt(ch.k2[i] - d)}"
            k1t.append(ch.k1[i] - d)
            k2t.append(ch.k2[i] - d)
        else:
            ok_all = False
            msg = f"k3[{i}] = {fmt(k3)} is {fmt(d)} short of {fmt(c)} and k1, k2 are too small to absorb it; raise k3[{i}]"
        out.append(Finding(f"C3[{label}].{i + 1}", "pass" if ok else "fail", k3, req_abs, margin if ok else min(margin, k3 - c), eq, "sufficient", msg))
    if not ok_all:
        return out, None, None
    return out, tuple(k1t), tuple(k2t)


def channel_bound(name: str, N: int, k1t: tuple, k2t: tuple, inp: Inputs, phi: float) -> ChannelBound:
    """Corrected C4/C5 constants: ``a1 = 2^p min k~_i1``, ``a2 = 2^q N^(1-q) min k~_i2``.

    ``p = (1 + gamma1)/2``, ``q = (1 + gamma2)/2`` (`aggregation_constants`, errata
    A3/C5); the bounds are `t_l1`, `t_star` and `t_phi` of these constants.

    Parameters
    ----------
    name : str
        Label of the channel or stack.
    N : int
        Number of aggregated errors.
    k1t, k2t : tuple of float
        Effective gains from `absorb`; must be positive (else `t_l1` raises).
    inp : Inputs
        Uses ``gamma1`` and ``gamma2``.
    phi : float
        Factor ``0 < phi < 1`` of the practical bound.

    Returns
    -------
    ChannelBound
        Constants and the three bounds.

    Raises
    ------
    ValueError
        If the constants are not positive, the exponents not ``0 < p < 1 < q``, or
        ``phi`` is outside ``(0, 1)``.
    """
    p, q, a1, a2 = aggregation_constants(min(k1t), min(k2t), inp.gamma1, inp.gamma2, N)
    return ChannelBound(name, N, k1t, k2t, a1, a2, t_l1(a1, a2, p, q), t_star(a1, a2, p, q), t_phi(a1, a2, p, q, phi))


def paper_bounds(inp: Inputs) -> dict:
    """Eq. (30) with the paper's constants: ``a1 = 2^p min k_i1``, ``a2 = 2^q min k_i2`` (no N).

    Gains are the minima over all channels and steps, without deficit absorption
    (the paper-style constants errata C5 corrects).

    Parameters
    ----------
    inp : Inputs
        Uses the gains and exponents.

    Returns
    -------
    dict
        ``p``, ``q``, ``a1``, ``a2``, ``T_L1`` and ``T_star``.

    Raises
    ------
    ValueError
        If the constants or exponents are outside the lemmas' domain.
    """
    p, q = lyapunov_exponents(inp.gamma1, inp.gamma2)
    k1 = min(min(ch.k1) for ch in inp.channels)
    k2 = min(min(ch.k2) for ch in inp.channels)
    a1, a2 = 2 ** p * k1, 2 ** q * k2
    return {"p": p, "q": q, "a1": a1, "a2": a2, "T_L1": t_l1(a1, a2, p, q), "T_star": t_star(a1, a2, p, q)}


def smoothness_findings(inp: Inputs) -> list[Finding]:
    """C7 (well-posedness of the alpha_i derivatives, errata R5) and C8 (no Delta f, no sgn).

    C7 fails for ``singularity = "raw"`` and for a patch width ``<= 0``; the patched
    message reports the residual `patch_residual` per unit ``k_i1``. C8 always
    passes: the plant classes carry no unknown ``Delta f_i`` (errata C6).

    Parameters
    ----------
    inp : Inputs
        Uses ``singularity``, ``patch_width``, ``gamma1``, ``gamma2`` and the orders.

    Returns
    -------
    list of Finding
        The C7 and C8 findings.
    """
    out = []
    n_max = max(inp.orders)
    if inp.singularity == "raw":
        out.append(Finding("C7", "fail", None, "sig(e, gamma1) patched or command-filtered", None, "(21)-(25); errata R5, C7", "necessary",
                           "d/dt sig(e1, gamma1) is unbounded at e1 = 0, so u* is infinite there; use singularity = \"patched\" or \"filter\""))
    elif inp.singularity == "patched":
        g = patch_residual(inp.patch_width, inp.gamma1) if 0 < inp.gamma1 < 1 and inp.patch_width >= 0 else math.nan
        ok = inp.patch_width > 0
        note = ""
        # The derivation's own patch plan (errata R3): alpha_i must be C^(n-i), so
        # sig(e, gamma2) is patched in the steps i < n with gamma2 < n - i + 1.
        try:
            gamma2_patched = any(m2 is not None for _, m2 in patch_plan(n_max, inp.gamma1, inp.gamma2))
        except DerivationError:  # gamma2 >= 3 would need a patch: derive refuses it
            gamma2_patched = True
        if gamma2_patched:
            note = f"; for n = {n_max} sig(e, gamma2) is patched too in the steps i < n with gamma2 = {fmt(inp.gamma2)} < n - i + 1"
        resid = f"; residual g(w) = {fmt(g)} per unit k_i1" if math.isfinite(g) else " (its residual is defined once 0 < gamma1 < 1, see C1)"
        out.append(Finding("C7", "pass" if ok else "fail", inp.patch_width, "patch_width > 0", inp.patch_width, "(21)-(25); errata R5", "necessary",
                           (f"polynomial patch of half-width {fmt(inp.patch_width)} makes alpha_i smooth{resid}{note}" if ok
                            else "patch_width must be > 0 for the patch to remove the singularity")))
    else:
        out.append(Finding("C7", "pass", None, "command filter (errata R5, remedy 2)", None, "(21)-(25); errata R5", "necessary",
                           "command-filtered backstepping: guarantees hold for the compensated errors, the true error carries an O(tau) residual"))
    out.append(Finding("C8", "pass", None, "Delta f_i = 0 for i < n; no sgn in alpha_i", None, "(23); errata C6", "necessary",
                       "the plant's drift terms are known (no unknown Delta f_i), so alpha_i needs no discontinuous robust term"))
    return out


__all__ = ["detm_bracket", "coupling_costs", "ChannelBound", "exponent_findings", "gain_sign_findings", "absorb", "channel_bound", "paper_bounds", "smoothness_findings"]
