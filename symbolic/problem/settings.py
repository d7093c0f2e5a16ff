"""Numeric design settings of a problem: controller, observer, trigger, simulation.

These are plain, frozen, validated data. They carry numbers only (no SymPy), so that
`verification` can read them without building any expression, and so that a problem
file's sections map one-to-one onto them. The problem-file loader
(`symbolic.problem.file`) builds them; users may also build them directly.

Every field name is the key used in the TOML problem file (see ``docs/problem-file.md``).
Each field declares its rules once with `symbolic.problem.schema.setting` (unit, structural
range, gain condition with its finding id, equation); the loader, the ``simulate()``
overrides and `verification` all read them from there.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, fields, replace
from typing import Callable, ClassVar, Literal, Optional

from ..design.rules import lyapunov_exponents
from ..errors import InputError
from .schema import AT_LEAST_ONE, NONNEGATIVE, POSITIVE, Condition, Range, Variant, setting

Coupling = Literal["standard", "paper"]
Singularity = Literal["patched", "raw", "filter"]
TriggerSign = Literal["girard", "paper"]
TriggerScope = Literal["channel", "vector"]
ObserverInput = Literal["applied", "commanded"]
ErrorUnits = Literal["channel", "physical"]


def _cross_check_doc(summary: str) -> Callable[[Callable], Callable]:
    """Give a section's ``cross_check`` its docstring: ``summary`` and the protocol's sections.

    `symbolic.problem.validation.validate` calls ``cls.cross_check(values)`` after every
    field has passed its own checks; the rules between fields live there.

    Parameters
    ----------
    summary : str
        The section's rules, in one line.

    Returns
    -------
    callable
        A decorator that sets ``__doc__``.
    """

    def decorate(function: Callable) -> Callable:
        function.__doc__ = f"""{summary}

        Parameters
        ----------
        values : dict
            Field name -> value (fields not given take their defaults).

        Returns
        -------
        (str, str) or None
            ``(dotted field, message)`` of the first broken rule, or None.
        """
        return function

    return decorate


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
        errata C1); ``"paper"`` is Eqs. (21)-(25) literally.
    singularity : {"patched", "raw", "filter"}
        How ``sig(e, gamma)`` with ``gamma < 1`` is made differentiable (errata R5).
    patch_width : float
        Half-width ``varpi`` of the polynomial patch around ``e = 0``.
    filter_time_constant : float
        Time constant ``tau`` of the command filter (``singularity = "filter"``).
    """

    SECTION: ClassVar[str] = "controller"

    k1: tuple[float, ...] = setting((5.0,), per="steps", equation="(21)-(25)", condition=Condition("C2", POSITIVE))
    k2: tuple[float, ...] = setting((3.0,), per="steps", equation="(21)-(25)", condition=Condition("C2", POSITIVE))
    k3: tuple[float, ...] = setting((4.0,), per="steps", equation="(21)-(25)", condition=Condition("C2", NONNEGATIVE))
    gamma1: float = setting(0.6, equation="(21); errata R3", condition=Condition("C1", Range(0.0, 1.0)))
    gamma2: float = setting(1.4, equation="(21); errata R3", condition=Condition("C1", Range(1.0, None)))
    coupling: Coupling = setting("standard", equation="(21)-(25)")
    singularity: Singularity = setting("patched", equation="errata R5")
    patch_width: float = setting(0.02, range=POSITIVE, equation="errata R5")
    filter_time_constant: float = setting(0.01, unit="s", range=POSITIVE)

    @property
    def exponents(self) -> tuple[float, float]:
        """``(p, q) = ((1 + gamma1)/2, (1 + gamma2)/2)`` (`lyapunov_exponents`)."""
        return lyapunov_exponents(self.gamma1, self.gamma2)

    def gains_for(self, n: int, source: Optional[str] = None) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Return ``(k1, k2, k3)`` broadcast to ``n`` steps.

        A one-element tuple is repeated; a longer tuple must have at least ``n`` entries
        (only the first ``n`` are used).

        Parameters
        ----------
        n : int
            Order of the channel, i.e. the number of backstepping steps.
        source : str, optional
            The problem file, for the message.

        Returns
        -------
        tuple of tuple of float
            ``(k1, k2, k3)``, each with exactly ``n`` entries.

        Raises
        ------
        InputError
            (a ``ValueError``) If a gain has more than one but fewer than ``n`` entries.
        """
        out = []
        for name in ("k1", "k2", "k3"):
            val = getattr(self, name)
            if len(val) == 1:
                out.append(tuple(val) * n)
            elif len(val) >= n:
                out.append(tuple(val[:n]))
            else:
                raise InputError(f"controller.{name}", f"has {len(val)} entries; a channel of order {n} needs 1 or at least {n}", source)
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
    input : {"applied", "commanded"}
        The input ``u`` of Eq. (8): ``"applied"`` (default, what the error system (10)
        needs) is the held, delayed, saturated input; ``"commanded"`` is the law's
        ``u*`` of the same tick, before hold, delay and saturation (an ablation: with
        saturation the estimate then absorbs the clipped part, errata R2).
    """

    SECTION: ClassVar[str] = "observer"

    l1: float = setting(8.0, equation="(8)-(9)", condition=Condition("O1", POSITIVE))
    l2: float = setting(5.0, equation="(8)-(9)", condition=Condition("O1", POSITIVE))
    l3: float = setting(10.0, equation="(8)-(9)", condition=Condition("O1", POSITIVE))
    l4: float = setting(6.0, equation="(8)-(9)", condition=Condition("O1", POSITIVE))
    alpha2: float = setting(0.6, equation="Thm 1; errata R2, B9",
                            condition=Condition("O2", Range(0.0, 1.0), paper=Range(0.5, 1.0), paper_equation="Thm 1"))
    beta2: float = setting(1.4, equation="Thm 1; errata R2, B9",
                           condition=Condition("O3", Range(1.0, None), paper=Range(1.0, 1.5), paper_equation="Thm 1"))
    alpha1: Optional[float] = setting(None, equation="(8)")
    beta1: Optional[float] = setting(None, equation="(8)")
    disturbance_bound: Optional[float] = setting(None, equation="Thm 1")
    disturbance_rate_bound: Optional[float] = setting(None, equation="Thm 1")
    enabled: bool = setting(True)
    input: ObserverInput = setting("applied", equation="(8)")

    @property
    def a1(self) -> float:
        """Effective ``alpha1`` (given, or ``(1 + alpha2)/2``)."""
        return self.alpha1 if self.alpha1 is not None else (1.0 + self.alpha2) / 2.0

    @property
    def b1(self) -> float:
        """Effective ``beta1`` (given, or ``(1 + beta2)/2``)."""
        return self.beta1 if self.beta1 is not None else (1.0 + self.beta2) / 2.0


_THETA_FIELDS = ("eta", "sigma", "mu", "theta0", "m", "dwell", "scope", "rho")

#: The trigger kinds: ``trigger.kind`` -> what the rule reads and which conditions
#: `verification` evaluates for it. The engine's rule objects (`ftcontrol.triggers`)
#: are registered under the same names.
TRIGGER_KINDS = {
    v.name: v
    for v in (
        Variant("periodic", "transmit at every sample", equation="Alg. 1"),
        Variant("static", "transmit when eps^2 > eta e_n^2 + m", uses=("eta", "m", "dwell", "scope", "rho"),
                findings=("D1", "D3", "D4"), equation="(27) with sigma = 0"),
        Variant("dynamic", "transmit when eps^2 > sigma theta + eta e_n^2 + m, theta by Eq. (28)",
                uses=(*_THETA_FIELDS, "sign", "projection"), findings=("D1", "D2", "D3", "D4"), equation="(26)-(28)", theta=True),
        Variant("fixed_time", "the dynamic trigger with -mu1 theta^p - mu2 theta^q in theta' (FT-DETM), Girard's sign, projected",
                uses=(*_THETA_FIELDS, "mu1", "mu2"), findings=("D1", "D2", "D3", "D4", "D6"), equation="errata R4", theta=True),
        Variant("integral", "transmit when the integral of eps^2 - eta e_n^2 - m since the last event exceeds 0",
                uses=("eta", "m", "dwell", "scope", "rho"), findings=("D1", "D4", "D7"),
                equation="Mousavi, Ghodrat and Marquez, IET Control Theory Appl. 2015",
                unproven=("the settling-time bounds use the static condition eps^2 <= eta e_n^2 + m at every instant; "
                          "the integral trigger keeps it only on average since the last event",)),
    )
}


@dataclass(frozen=True)
class TriggerSettings:
    """Event-triggering mechanism, Eqs. (26)-(28) and errata R4.

    Trigger when ``eps^2 > sigma*theta + eta*e_n^2 + m`` (``kind = "dynamic"``) or
    ``eps^2 > eta*e_n^2 + m`` (``"static"``); ``"periodic"`` transmits every sample;
    ``"fixed_time"`` is the dynamic trigger whose ``theta`` decays in fixed time;
    ``"integral"`` transmits when the integral of ``eps^2 - eta e_n^2 - m`` since the last
    event turns positive. The kinds are listed in `TRIGGER_KINDS`, with the fields each
    one reads.

    The old spelling ``sign = "ft"`` still reads as ``kind = "fixed_time"``, with a
    `FutureWarning` naming the file.

    Attributes
    ----------
    kind : {"periodic", "static", "dynamic", "fixed_time", "integral"}
    eta, sigma, mu, theta0 : float
        Static gain, dynamic gain, decay rate and initial value of ``theta``.
    sign : {"girard", "paper"}
        Sign convention of ``theta`` for ``kind = "dynamic"``. ``"girard"``:
        ``theta' = -mu theta + eta e_n^2 + m - eps^2`` (default); ``"paper"``:
        Eq. (28) literally, ``theta' = -mu theta + eps^2 - eta e_n^2``.
    projection : bool
        Clip ``theta`` at 0 after each update (errata D2, "P+proj").
    m : float
        Absolute threshold ``m >= 0`` (errata D3/D4).
    dwell : float
        Minimum time between two events, in seconds (0 = none).
    scope : {"channel", "vector"}
        Each channel transmits on its own events, or any event transmits all channels.
    error_units : {"channel", "physical"}
        Units of the hold error ``eps`` in the trigger test and the theta update:
        ``"channel"`` (default, Eq. (26): ``u*(t_k) - u*(t)``, the units of the last
        error equation the stability argument uses) or ``"physical"`` (the applied
        input's units, ``Phi(t, x, v_held) - Phi(t, x, u*)``; needs one input per
        channel; an ablation).
    rho : float or None
        Young weight for ``e_n * eps`` in the corrected conditions; ``None`` picks ``sqrt(eta)``.
    mu1, mu2 : float
        Gains of the ``theta^p``, ``theta^q`` terms (``kind = "fixed_time"``).
    """

    SECTION: ClassVar[str] = "trigger"

    kind: str = setting("dynamic", equation="(26)-(28)", choices=tuple(TRIGGER_KINDS))
    eta: float = setting(0.3, equation="(27)", condition=Condition("D1", POSITIVE))
    sigma: float = setting(0.1, equation="(27)", condition=Condition("D1", POSITIVE))
    mu: float = setting(2.0, unit="1/s", equation="(28)", condition=Condition("D1", POSITIVE))
    theta0: float = setting(1.0, equation="(28)", condition=Condition("D1", NONNEGATIVE))
    sign: TriggerSign = setting("girard", equation="(28); errata D1, D2")
    projection: bool = setting(False, equation="errata D2")
    m: float = setting(0.0, equation="errata R4", condition=Condition("D1", NONNEGATIVE))
    dwell: float = setting(0.0, unit="s", range=NONNEGATIVE, equation="errata R4", condition=Condition("D1", NONNEGATIVE))
    scope: TriggerScope = setting("channel")
    error_units: ErrorUnits = setting("channel", equation="(26)")
    rho: Optional[float] = setting(None, range=POSITIVE, equation="errata R3")
    mu1: float = setting(0.0, unit="1/s", equation="errata R4")
    mu2: float = setting(0.0, unit="1/s", equation="errata R4")

    def __post_init__(self) -> None:
        # TriggerSettings(sign="ft") built in Python: the same rewrite as in a file.
        if self.sign == "ft":
            new = TriggerSettings.upgrade({"kind": self.kind, "sign": self.sign})[0]
            warnings.warn(f"TriggerSettings(sign='ft') is deprecated; use TriggerSettings(kind={new['kind']!r})", FutureWarning, stacklevel=3)
            object.__setattr__(self, "kind", new["kind"])
            object.__setattr__(self, "sign", new["sign"])

    @property
    def rule(self) -> Variant:
        """The `TRIGGER_KINDS` entry of ``kind``."""
        return TRIGGER_KINDS[self.kind]

    @staticmethod
    def upgrade(values: dict) -> tuple[dict, list]:
        """Old spellings to new: ``sign = "ft"`` is ``kind = "fixed_time"`` (read by `symbolic.problem.validation.upgrade`).

        Parameters
        ----------
        values : dict
            Field name -> value as read; changed in place.

        Returns
        -------
        (dict, list of (str, str))
            The values and one ``(dotted field, message)`` per rewrite.
        """
        notes = []
        if values.get("sign") == "ft":
            values["sign"] = "girard"  # the fixed-time trigger uses Girard's sign
            if values.get("kind", "dynamic") == "dynamic":
                values["kind"] = "fixed_time"
                notes.append(("trigger.sign", "'ft' is deprecated; write trigger.kind = \"fixed_time\" (and no sign)"))
            else:  # the sign was ignored by a static or periodic trigger, and still is
                notes.append(("trigger.sign", f"'ft' is deprecated and ignored by kind = {values['kind']!r}; remove it"))
        return values, notes

    @staticmethod
    @_cross_check_doc('``sign = "paper"`` belongs to the dynamic trigger only.')
    def cross_check(values: dict) -> Optional[tuple[str, str]]:
        kind = values.get("kind", TriggerSettings.kind)
        if kind == "fixed_time" and values.get("sign", "girard") != "girard":
            return "trigger.sign", f"{values['sign']!r} is not allowed with kind = 'fixed_time' (it uses Girard's sign); allowed: 'girard'"
        return None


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
        Integrator steps per sample for the plant.
    integrator : {"rk4", "heun", "euler"}
        The fixed-step method that integrates the plant over a sample:
        classical fourth-order Runge-Kutta (default), Heun's second-order method
        or explicit Euler (`ftcontrol.simulation.integrators`).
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

    SECTION: ClassVar[str] = "simulation"

    duration: float = setting(10.0, unit="s", range=POSITIVE)
    sample_time: float = setting(0.001, unit="s", range=POSITIVE, equation="Alg. 1", condition=Condition("S1", POSITIVE))
    x0: Optional[tuple[float, ...]] = setting(None, per="states")
    disturbance: tuple[str, ...] = setting((), per="disturbances")
    substeps: int = setting(4, range=AT_LEAST_ONE)
    integrator: Literal["rk4", "heun", "euler"] = setting("rk4")
    delay: float = setting(0.0, unit="s", range=NONNEGATIVE, equation="Section 6.5.1")
    saturation: Optional[tuple[float, ...]] = setting(None, range=POSITIVE, per="inputs")
    saturation_kind: Literal["box", "norm", "thrust-tilt"] = setting("box")
    tilt_limit: Optional[float] = setting(None, unit="rad", range=POSITIVE, equation="Section 6.4")
    settle_band: float = setting(0.01, range=POSITIVE)
    metrics_from: float = setting(3.0, unit="s", range=NONNEGATIVE)
    divergence_bound: float = setting(1e6, range=POSITIVE)

    @property
    def samples(self) -> int:
        """Number of controller samples, ``round(duration / sample_time)``."""
        return int(round(self.duration / self.sample_time))

    @property
    def delay_samples(self) -> int:
        """Delay as a whole number of samples (validated by the loader)."""
        return int(round(self.delay / self.sample_time))

    @staticmethod
    @_cross_check_doc("The rules between fields: a run is at least one sample; the delay is whole samples.")
    def cross_check(values: dict) -> Optional[tuple[str, str]]:
        dt = values.get("sample_time", SimulationSettings.sample_time)
        duration = values.get("duration", SimulationSettings.duration)
        delay = values.get("delay", SimulationSettings.delay)
        if duration < dt:
            return "simulation.duration", f"{duration!r} s is shorter than one sample ({dt!r} s)"
        # Relative to the sample time: 0.003 s at 0.001 s is 3 samples despite rounding.
        if abs(delay / dt - round(delay / dt)) > 1e-6:
            return "simulation.delay", f"{delay!r} s is not a whole number of samples of {dt!r} s; allowed: 0, {dt!r}, {2 * dt!r}, ..."
        return None


#: Problem-file section -> settings dataclass; the dataclass field names are the keys.
SECTIONS = {cls.SECTION: cls for cls in (ControllerSettings, ObserverSettings, TriggerSettings, SimulationSettings)}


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
    "SECTIONS",
    "TRIGGER_KINDS",
    "with_overrides",
]
