"""Read and validate the numbers the checker needs from a `symbolic.problem.Problem`.

One job: turn the problem's settings into plain floats, raising
`symbolic.errors.InputError` with the dotted field (``controller.k1[2]``) for any
missing, non-finite or wrongly typed value. Range checks are *not* done here;
they become findings (`verification.findings`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from symbolic.errors import InputError

from .findings import require_number

CHOICES = {
    "controller.coupling": ("standard", "paper"),
    "controller.singularity": ("patched", "raw", "filter"),
    "trigger.kind": ("periodic", "static", "dynamic"),
    "trigger.sign": ("girard", "paper", "ft"),
}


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
    kind : {"periodic", "static", "dynamic"}
        Trigger kind.
    sign : {"girard", "paper", "ft"}
        Sign convention of the ``theta`` dynamics.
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
    def orders(self) -> tuple:
        """Order ``n`` of every channel."""
        return tuple(ch.n for ch in self.channels)


def _choice(value, fld: str, source) -> str:
    allowed = CHOICES[fld]
    if value not in allowed:
        raise InputError(fld, f"must be one of {', '.join(map(repr, allowed))}, got {value!r}", source)
    return value


def _optional(value, fld: str, source) -> Optional[float]:
    return None if value is None else require_number(value, fld, source)


def _gains(ctrl, name: str, n: int, source) -> tuple:
    raw = getattr(ctrl, name, None)
    fld = f"controller.{name}"
    if raw is None:
        raise InputError(fld, "is missing; expected a number or a list of numbers", source)
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        raw = (raw,)
    if not isinstance(raw, (tuple, list)) or len(raw) == 0:
        raise InputError(fld, f"expected a number or a non-empty list of numbers, got {type(raw).__name__}", source)
    vals = tuple(require_number(v, f"{fld}[{i}]", source) for i, v in enumerate(raw))
    if len(vals) == 1:
        return vals * n
    if len(vals) < n:
        raise InputError(fld, f"has {len(vals)} entries; a channel of order {n} needs 1 or at least {n}", source)
    return vals[:n]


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
        For a missing, non-finite or wrongly typed value, an unknown choice, a gain
        list too short for a channel, or ``trigger.rho <= 0``, naming its dotted field.
    """
    src = getattr(problem, "source", None)
    ctrl, obs, trig, sim = problem.controller, problem.observer, problem.trigger, problem.simulation
    chans = []
    for j, ch in enumerate(problem.plant.channels):
        n = ch.n
        chans.append(Channel(str(getattr(ch, "name", f"channel{j}")), n, _gains(ctrl, "k1", n, src), _gains(ctrl, "k2", n, src), _gains(ctrl, "k3", n, src), _g_abs(ch)))
    num = lambda obj, sec, name: require_number(getattr(obj, name, None), f"{sec}.{name}", src)  # noqa: E731
    alpha2, beta2 = num(obs, "observer", "alpha2"), num(obs, "observer", "beta2")
    a1_raw, b1_raw = getattr(obs, "alpha1", None), getattr(obs, "beta1", None)
    alpha1 = (1 + alpha2) / 2 if a1_raw is None else require_number(a1_raw, "observer.alpha1", src)
    beta1 = (1 + beta2) / 2 if b1_raw is None else require_number(b1_raw, "observer.beta1", src)
    eta = num(trig, "trigger", "eta")
    rho_raw = getattr(trig, "rho", None)
    rho = _optional(rho_raw, "trigger.rho", src)
    if rho is not None and rho <= 0:
        raise InputError("trigger.rho", f"must be > 0 (a Young weight), got {rho}", src)
    if rho is None:
        # sqrt(eta) minimises rho/2 + eta/(2 rho) (audit 2.3); eta <= 0 is reported by D1.
        rho = math.sqrt(eta) if eta > 0 else 1.0
    return Inputs(
        source=src,
        channels=tuple(chans),
        gamma1=num(ctrl, "controller", "gamma1"),
        gamma2=num(ctrl, "controller", "gamma2"),
        coupling=_choice(getattr(ctrl, "coupling", None), "controller.coupling", src),
        singularity=_choice(getattr(ctrl, "singularity", None), "controller.singularity", src),
        patch_width=num(ctrl, "controller", "patch_width"),
        l=tuple(num(obs, "observer", f"l{i}") for i in range(1, 5)),
        alpha1=alpha1,
        alpha2=alpha2,
        beta1=beta1,
        beta2=beta2,
        alpha1_given=a1_raw is not None,
        beta1_given=b1_raw is not None,
        disturbance_bound=_optional(getattr(obs, "disturbance_bound", None), "observer.disturbance_bound", src),
        disturbance_rate_bound=_optional(getattr(obs, "disturbance_rate_bound", None), "observer.disturbance_rate_bound", src),
        observer_enabled=bool(getattr(obs, "enabled", True)),
        kind=_choice(getattr(trig, "kind", None), "trigger.kind", src),
        sign=_choice(getattr(trig, "sign", None), "trigger.sign", src),
        eta=eta,
        sigma=num(trig, "trigger", "sigma"),
        mu=num(trig, "trigger", "mu"),
        theta0=num(trig, "trigger", "theta0"),
        m=num(trig, "trigger", "m"),
        dwell=num(trig, "trigger", "dwell"),
        projection=bool(getattr(trig, "projection", False)),
        rho=rho,
        rho_given=rho_raw is not None,
        mu1=num(trig, "trigger", "mu1"),
        mu2=num(trig, "trigger", "mu2"),
        dt=num(sim, "simulation", "sample_time"),
        settle_band=num(sim, "simulation", "settle_band"),
        divergence_bound=num(sim, "simulation", "divergence_bound"),
    )


__all__ = ["Channel", "Inputs", "read_inputs"]
