"""Numeric design settings of a problem: controller, observer, trigger, simulation.

These are plain, frozen, validated data. They carry numbers only (no SymPy), so that
`verification` can read them without building any expression, and so that a problem
file's sections map one-to-one onto them. The problem-file loader
(`symbolic.problem_file`) builds them; users may also build them directly.

Every field name is the key used in the TOML problem file (see ``docs/problem-file.md``).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Literal, Optional

Coupling = Literal["standard", "paper"]
Singularity = Literal["patched", "raw", "filter"]
TriggerKind = Literal["periodic", "static", "dynamic"]
TriggerSign = Literal["girard", "paper", "ft"]
TriggerScope = Literal["channel", "vector"]


@dataclass(frozen=True)
class ControllerSettings:
    """Gains of the fixed-time backstepping law, Eqs. (21)-(25).

    Gains ``k1, k2, k3`` are tuples with one entry per backstepping step of the
    longest channel (a scalar in the file is broadcast). ``K_i(e) = k1[i] sig(e, gamma1)
    + k2[i] sig(e, gamma2) + k3[i] e``.

    Attributes
    ----------
    k1, k2, k3 : tuple of float
        Finite-time, fast and linear gains ``k_i1, k_i2, k_i3`` per step.
    gamma1, gamma2 : float
        Exponents, ``0 < gamma1 < 1 < gamma2`` for the fixed-time form.
    coupling : {"standard", "paper"}
        ``"standard"`` adds ``-g_{i-1} e_{i-1}`` to each step (cancels cross terms,
        math-audit C1); ``"paper"`` is Eqs. (21)-(25) literally.
    singularity : {"patched", "raw", "filter"}
        How ``sig(e, gamma)`` with ``gamma < 1`` is made differentiable (audit section 3).
    patch_width : float
        Half-width ``varpi`` of the polynomial patch around ``e = 0``.
    filter_time_constant : float
        Time constant ``tau`` of the command filter (``singularity = "filter"``).
    """

    k1: tuple[float, ...] = (5.0,)
    k2: tuple[float, ...] = (3.0,)
    k3: tuple[float, ...] = (4.0,)
    gamma1: float = 0.6
    gamma2: float = 1.4
    coupling: Coupling = "standard"
    singularity: Singularity = "patched"
    patch_width: float = 0.02
    filter_time_constant: float = 0.01

    def gains_for(self, n: int) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Return ``(k1, k2, k3)`` broadcast to ``n`` steps.

        A one-element tuple is repeated; a longer tuple must have at least ``n`` entries
        (only the first ``n`` are used).

        Parameters
        ----------
        n : int
            Order of the channel, i.e. the number of backstepping steps.

        Returns
        -------
        tuple of tuple of float
            ``(k1, k2, k3)``, each with exactly ``n`` entries.

        Raises
        ------
        ValueError
            If a gain has more than one but fewer than ``n`` entries.
        """
        out = []
        for name in ("k1", "k2", "k3"):
            val = getattr(self, name)
            if len(val) == 1:
                out.append(tuple(val) * n)
            elif len(val) >= n:
                out.append(tuple(val[:n]))
            else:
                raise ValueError(f"controller.{name}: has {len(val)} entries, a channel of order {n} needs 1 or {n}")
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class ObserverSettings:
    """Gains of the fixed-time disturbance observer (FTDO), Eqs. (7)-(9).

    ``alpha1`` and ``beta1`` default to ``(1 + alpha2)/2`` and ``(1 + beta2)/2``, the
    coupling Theorem 1 requires; giving them explicitly lets the checker flag a mismatch.

    Attributes
    ----------
    l1, l2, l3, l4 : float
        Observer gains.
    alpha2, beta2 : float
        Injection exponents of Eq. (9).
    alpha1, beta1 : float or None
        Exponents of Eq. (8); ``None`` means derived from ``alpha2, beta2``.
    disturbance_bound : float or None
        A user-supplied ``sup |D|`` (for the paper-literal window O4).
    disturbance_rate_bound : float or None
        A user-supplied ``sup |dD/dt|`` (for the residual estimate O7).
    enabled : bool
        Whether the observer injects; ``False`` keeps the estimate ``Dhat`` at 0
        (no disturbance compensation) and the checker skips the observer conditions.
    """

    l1: float = 8.0
    l2: float = 5.0
    l3: float = 10.0
    l4: float = 6.0
    alpha2: float = 0.6
    beta2: float = 1.4
    alpha1: Optional[float] = None
    beta1: Optional[float] = None
    disturbance_bound: Optional[float] = None
    disturbance_rate_bound: Optional[float] = None
    enabled: bool = True

    @property
    def a1(self) -> float:
        """Effective ``alpha1`` (given, or ``(1 + alpha2)/2``)."""
        return self.alpha1 if self.alpha1 is not None else (1.0 + self.alpha2) / 2.0

    @property
    def b1(self) -> float:
        """Effective ``beta1`` (given, or ``(1 + beta2)/2``)."""
        return self.beta1 if self.beta1 is not None else (1.0 + self.beta2) / 2.0


@dataclass(frozen=True)
class TriggerSettings:
    """Event-triggering mechanism, Eqs. (26)-(28) and math-audit section 2.4.

    Trigger when ``eps^2 > sigma*theta + eta*e_n^2 + m`` (``kind = "dynamic"``) or
    ``eps^2 > eta*e_n^2 + m`` (``"static"``); ``"periodic"`` transmits every sample.

    Attributes
    ----------
    kind : {"periodic", "static", "dynamic"}
    eta, sigma, mu, theta0 : float
        Static gain, dynamic gain, decay rate and initial value of ``theta``.
    sign : {"girard", "paper", "ft"}
        ``"girard"``: ``theta' = -mu theta + eta e_n^2 + m - eps^2`` (default);
        ``"paper"``: Eq. (28) literally, ``theta' = -mu theta + eps^2 - eta e_n^2``;
        ``"ft"``: the certified FT-DETM of audit section 2.4 (adds ``-mu1 theta^p - mu2 theta^q``).
    projection : bool
        Clip ``theta`` at 0 after each update (audit D2, "P+proj").
    m : float
        Absolute threshold ``m >= 0`` (audit D3/D4).
    dwell : float
        Minimum time between two events, in seconds (0 = none).
    scope : {"channel", "vector"}
        Each channel transmits on its own events, or any event transmits all channels.
    rho : float or None
        Young weight for ``e_n * eps`` in the corrected conditions; ``None`` picks ``sqrt(eta)``.
    mu1, mu2 : float
        FT-DETM gains (``sign = "ft"``).
    """

    kind: TriggerKind = "dynamic"
    eta: float = 0.3
    sigma: float = 0.1
    mu: float = 2.0
    theta0: float = 1.0
    sign: TriggerSign = "girard"
    projection: bool = False
    m: float = 0.0
    dwell: float = 0.0
    scope: TriggerScope = "channel"
    rho: Optional[float] = None
    mu1: float = 0.0
    mu2: float = 0.0


@dataclass(frozen=True)
class SimulationSettings:
    """Sampled-data simulation settings (Algorithm 1, section 6).

    Attributes
    ----------
    duration : float
        Simulated time in seconds.
    sample_time : float
        Controller sample time ``Delta t`` in seconds.
    x0 : tuple of float or None
        Initial physical state; ``None`` means zeros.
    disturbance : tuple of str
        Expressions in ``t`` (and states) for each physical disturbance input; "0" if absent.
    substeps : int
        RK4 steps per sample for the plant.
    delay : float
        One-way network delay in seconds; must be a whole number of samples.
    saturation : tuple of float or None
        Symmetric actuator limit per physical input (``None`` = no saturation).
    saturation_kind : {"box", "norm", "thrust-tilt"}
        ``"box"`` clips each input to ``[-s_i, s_i]``; ``"norm"`` scales the input
        vector so that ``||u|| <= s_1`` (a thrust limit); ``"thrust-tilt"`` treats a
        3-vector input as a force ``u = T R(phi, theta) e_z`` and limits the thrust
        ``T <= s_1`` and the roll/pitch commands to ``|phi|, |theta| <= tilt_limit``
        (the quadrotor of Section 6.4: 35 N and 0.4 rad).
    tilt_limit : float or None
        Roll/pitch limit in rad for ``saturation_kind = "thrust-tilt"``.
    settle_band : float
        Band on ``|e_1|`` for the settling-time metric, in output units.
    metrics_from : float
        Start time of ``rms_error_after``.
    divergence_bound : float
        A state of larger magnitude stops the run with status ``diverged``.
    """

    duration: float = 10.0
    sample_time: float = 0.001
    x0: Optional[tuple[float, ...]] = None
    disturbance: tuple[str, ...] = ()
    substeps: int = 4
    delay: float = 0.0
    saturation: Optional[tuple[float, ...]] = None
    saturation_kind: Literal["box", "norm", "thrust-tilt"] = "box"
    tilt_limit: Optional[float] = None
    settle_band: float = 0.01
    metrics_from: float = 3.0
    divergence_bound: float = 1e6

    @property
    def samples(self) -> int:
        """Number of controller samples, ``round(duration / sample_time)``."""
        return int(round(self.duration / self.sample_time))

    @property
    def delay_samples(self) -> int:
        """Delay as a whole number of samples (validated by the loader)."""
        return int(round(self.delay / self.sample_time))


def with_overrides(settings, **changes):
    """Return a copy of a settings dataclass with fields replaced (unknown names raise).

    Parameters
    ----------
    settings : dataclass instance
        A `ControllerSettings`, `ObserverSettings`, `TriggerSettings` or
        `SimulationSettings` (any dataclass works).
    **changes
        Field names and their new values.

    Returns
    -------
    dataclass instance
        A copy of the same type; ``settings`` is unchanged.

    Raises
    ------
    TypeError
        If a name in ``changes`` is not a field; the message lists the allowed names.
    """
    names = {f.name for f in fields(settings)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise TypeError(f"{type(settings).__name__} has no field(s) {unknown}; allowed: {sorted(names)}")
    return replace(settings, **changes)


__all__ = [
    "ControllerSettings",
    "ObserverSettings",
    "TriggerSettings",
    "SimulationSettings",
    "with_overrides",
]
