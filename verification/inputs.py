"""Read and validate the numbers the checker needs from a `symbolic.problem.Problem`.

One job: turn the problem's settings into plain floats. Every settings object is
checked by its declaration (`symbolic.problem.validation.validate`, the rules the problem-file
loader applies), so a missing, non-finite or wrongly typed value, an unknown choice
or a structurally impossible value raises `symbolic.errors.InputError` with the
dotted field (``controller.k1[2]``). Gain conditions of the theorems are *not*
checked here; they become findings (`verification.findings`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from symbolic.problem import validation
from symbolic.problem.settings import SECTIONS, TRIGGER_KINDS


@dataclass(frozen=True)
class Channel:
    """Numbers of one channel: order, per-step gains and the input gains ``|g_i|``.

    ``g_abs[i]`` is ``|g_{i+1}|`` when it is a constant, else None (it matters only
    for the paper coupling, whose cross terms ``g_i e_i e_{i+1}`` must be dominated).

    Attributes
    ----------
    name : str
        The channel's label (its plant name).
    n : int
        Channel order.
    k1, k2, k3 : tuple of float
        Gains ``k_i1, k_i2, k_i3`` broadcast to exactly ``n`` steps.
    g_abs : tuple of (float or None)
        ``|g_1| .. |g_n|`` at nominal parameters, None where not constant.
    """

    name: str
    n: int
    k1: tuple
    k2: tuple
    k3: tuple
    g_abs: tuple


@dataclass(frozen=True)
class Inputs:
    """Validated numbers of a problem (see the settings dataclasses for meanings).

    Attributes
    ----------
    source : str or None
        The problem file, for messages.
    channels : tuple of Channel
        One entry per channel.
    gamma1, gamma2 : float
        Controller exponents.
    coupling : {"standard", "paper"}
        Controller coupling.
    singularity : {"patched", "raw", "filter"}
        How ``sig(e, gamma1)`` is made differentiable.
    patch_width : float
        Patch half-width ``varpi``.
    l : tuple of float
        Observer gains ``(l1, l2, l3, l4)``.
    alpha1, alpha2, beta1, beta2 : float
        Observer exponents; ``alpha1``, ``beta1`` are ``(1 + alpha2)/2``,
        ``(1 + beta2)/2`` unless given.
    alpha1_given, beta1_given : bool
        Whether ``alpha1`` / ``beta1`` were set explicitly (then a mismatch is a finding).
    disturbance_bound, disturbance_rate_bound : float or None
        User-supplied ``sup |D|`` and ``sup |dD/dt|``.
    observer_enabled : bool
        Whether the FTDO is used.
    kind : str
        Trigger kind, a key of `symbolic.problem.settings.TRIGGER_KINDS`.
    sign : {"girard", "paper"}
        Sign convention of the ``theta`` dynamics (``kind = "dynamic"``).
    eta, sigma, mu, theta0 : float
        Trigger gains and initial ``theta``.
    m : float
        Absolute threshold.
    dwell : float
        Minimum inter-event time in seconds.
    projection : bool
        Whether ``theta`` is clipped at 0.
    rho : float
        Young weight for ``e_n eps``: the given one, else ``sqrt(eta)`` (1.0 when
        ``eta <= 0``).
    rho_given : bool
        Whether ``rho`` was set explicitly.
    mu1, mu2 : float
        FT-DETM gains.
    dt : float
        Sample time in seconds.
    settle_band : float
        Settling band on ``|e_1|``.
    divergence_bound : float
        State magnitude at which a simulation stops.
    extra : dict
        Free-form additions (empty from `read_inputs`).
    """

    source: Optional[str]
    channels: tuple
    gamma1: float
    gamma2: float
    coupling: str
    singularity: str
    patch_width: float
    l: tuple
    alpha1: float
    alpha2: float
    beta1: float
    beta2: float
    alpha1_given: bool
    beta1_given: bool
    disturbance_bound: Optional[float]
    disturbance_rate_bound: Optional[float]
    observer_enabled: bool
    kind: str
    sign: str
    eta: float
    sigma: float
    mu: float
    theta0: float
    m: float
    dwell: float
    projection: bool
    rho: float
    rho_given: bool
    mu1: float
    mu2: float
    dt: float
    settle_band: float
    divergence_bound: float
    extra: dict = field(default_factory=dict)

    @property
    def rule(self):
        """The trigger kind's declaration (`symbolic.problem.schema.Variant`): fields read, conditions that apply."""
        return TRIGGER_KINDS[self.kind]

    @property
    def orders(self) -> tuple:
        """Order ``n`` of every channel."""
        return tuple(ch.n for ch in self.channels)


def _g_abs(channel) -> tuple:
    out = []
    for gi in channel.g:
        try:
            val = gi.subs(channel.parameters) if channel.parameters else gi
            out.append(abs(float(val)) if val.is_number else None)
        except (TypeError, ValueError, AttributeError):
            out.append(None)
    return tuple(out)


def read_inputs(problem) -> Inputs:
    """Extract and validate every number `verification.check` uses.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem; only its ``source``, ``plant.channels`` and settings are read
        (attribute access, so duck-typed stand-ins work).

    Returns
    -------
    Inputs
        Plain numbers, gains broadcast per channel.

    Raises
    ------
    symbolic.errors.InputError
        For a value its declaration in `symbolic.problem.settings` refuses (missing,
        non-finite, wrongly typed, an unknown choice, ``trigger.rho <= 0``, ...) or a
        gain list too short for a channel, naming its dotted field.
    """
    src = getattr(problem, "source", None)
    ctrl, obs, trig, sim = (validation.validate(getattr(problem, name, None), cls, src) for name, cls in SECTIONS.items())
    chans = []
    for j, ch in enumerate(problem.plant.channels):
        chans.append(Channel(str(getattr(ch, "name", f"channel{j}")), ch.n, *ctrl.gains_for(ch.n, src), _g_abs(ch)))
    # sqrt(eta) minimises rho/2 + eta/(2 rho) (errata R3); eta <= 0 is reported by D1.
    rho = trig.rho if trig.rho is not None else (math.sqrt(trig.eta) if trig.eta > 0 else 1.0)
    return Inputs(
        source=src,
        channels=tuple(chans),
        gamma1=ctrl.gamma1,
        gamma2=ctrl.gamma2,
        coupling=ctrl.coupling,
        singularity=ctrl.singularity,
        patch_width=ctrl.patch_width,
        l=(obs.l1, obs.l2, obs.l3, obs.l4),
        alpha1=obs.a1,
        alpha2=obs.alpha2,
        beta1=obs.b1,
        beta2=obs.beta2,
        alpha1_given=obs.alpha1 is not None,
        beta1_given=obs.beta1 is not None,
        disturbance_bound=obs.disturbance_bound,
        disturbance_rate_bound=obs.disturbance_rate_bound,
        observer_enabled=obs.enabled,
        kind=trig.kind,
        sign=trig.sign,
        eta=trig.eta,
        sigma=trig.sigma,
        mu=trig.mu,
        theta0=trig.theta0,
        m=trig.m,
        dwell=trig.dwell,
        projection=trig.projection,
        rho=rho,
        rho_given=trig.rho is not None,
        mu1=trig.mu1,
        mu2=trig.mu2,
        dt=sim.sample_time,
        settle_band=sim.settle_band,
        divergence_bound=sim.divergence_bound,
    )


__all__ = ["Channel", "Inputs", "read_inputs"]
