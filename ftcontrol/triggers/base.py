"""What a trigger rule is, the resolved settings it runs with, and the registry.

A *trigger rule* is one registered `TriggerRule` object (one module per rule in this
package). It owns, per channel and on the sample grid (`docs/timing.md`, steps 4
and 9):

* `TriggerRule.event`: the CasADi event test (before dwell, scope and the first tick);
* `TriggerRule.update`: the CasADi update of its state ``theta`` over one sample, with
  the post-reset error (Algorithm 1, line 9);
* `TriggerRule.event_np` / `TriggerRule.update_np`: their NumPy twins, written
  independently in floats, which `ftcontrol.simulation.reference_stepper` runs (the
  tests require engine and twin to agree to 1e-10);
* its settings fields and the ids of its conditions in `verification`: both are
  declared, as data, by its ``trigger.kind`` entry in `symbolic.problem.settings.TRIGGER_KINDS`
  (`TriggerRule.declaration`), which the problem-file loader and ``ftcontrol check``
  read too.

The engine's controller tick (`ftcontrol.simulation.tick`) and the NumPy stepper
dispatch through `rule_for`; nothing else knows the rules.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from symbolic.problem.schema import Variant
from symbolic.design import lyapunov_exponents
from symbolic.problem.settings import TRIGGER_KINDS, TriggerSettings

#: Rule key -> rule object (`register` fills it; `ftcontrol.triggers` imports every rule module).
REGISTRY: dict = {}


@dataclass(frozen=True)
class TriggerSpec:
    """A `TriggerSettings` resolved against the sample time and the controller exponents.

    Attributes
    ----------
    settings : TriggerSettings
    dwell_samples : int
        ``ceil(dwell / Delta t)``, at least 0.
    p, q : float
        ``(1+gamma1)/2``, ``(1+gamma2)/2`` (`symbolic.design.lyapunov_exponents`),
        the exponents of the fixed-time trigger's ``theta^p``, ``theta^q`` terms.
    """

    settings: TriggerSettings
    dwell_samples: int
    p: float = 0.8
    q: float = 1.2

    @classmethod
    def resolve(cls, settings: TriggerSettings, sample_time: float, gamma1: float = 0.6, gamma2: float = 1.4) -> "TriggerSpec":
        """Build a spec; the dwell time is rounded *up* to whole samples.

        Parameters
        ----------
        settings : TriggerSettings
        sample_time : float
        gamma1, gamma2 : float
            Controller exponents.

        Returns
        -------
        TriggerSpec
        """
        dwell = max(0, math.ceil(settings.dwell / sample_time - 1e-9)) if settings.dwell > 0 else 0
        return cls(settings, dwell, *lyapunov_exponents(gamma1, gamma2))

    @property
    def kind(self) -> str:
        """``trigger.kind``."""
        return self.settings.kind

    @property
    def rule(self) -> "TriggerRule":
        """The registered rule that runs these settings (`rule_for`)."""
        return rule_for(self.settings)

    @property
    def projects(self) -> bool:
        """Whether ``theta`` is clipped at 0 after each update."""
        return self.rule.projects(self.settings)


class TriggerRule:
    """Base class of the trigger rules; a subclass sets `kind` and overrides what differs.

    The defaults describe a rule without state: ``theta`` stays 0 and is never clipped.
    CasADi methods work on column vectors (one entry per channel); the NumPy twins on
    one channel's floats.

    Attributes
    ----------
    kind : str
        The ``trigger.kind`` it implements (a key of `symbolic.problem.settings.TRIGGER_KINDS`).
    sign : str or None
        For ``kind = "dynamic"``: the ``trigger.sign`` it implements.
    """

    kind: str = ""
    sign = None

    @property
    def key(self) -> str:
        """Registry key: ``kind``, or ``"dynamic/<sign>"``."""
        return f"{self.kind}/{self.sign}" if self.sign else self.kind

    @property
    def declaration(self) -> Variant:
        """The kind's declaration: fields it reads (``uses``), conditions (``findings``), equation."""
        return TRIGGER_KINDS[self.kind]

    def theta0(self, settings: TriggerSettings) -> float:
        """Initial ``theta`` of every channel.

        Parameters
        ----------
        settings : TriggerSettings

        Returns
        -------
        float
        """
        return 0.0

    def projects(self, settings: TriggerSettings) -> bool:
        """Whether ``theta`` is clipped at 0 after each update.

        Parameters
        ----------
        settings : TriggerSettings

        Returns
        -------
        bool
        """
        return False

    def event(self, spec: TriggerSpec, eps, e_n, theta):
        """The event test per channel (CasADi; 1 = transmit).

        Parameters
        ----------
        spec : TriggerSpec
        eps : casadi.SX
            Hold error before the reset, Eq. (26).
        e_n : casadi.SX
            Last backstepping error.
        theta : casadi.SX
            The rule's state.

        Returns
        -------
        casadi.SX
        """
        raise NotImplementedError

    def update(self, spec: TriggerSpec, dt: float, theta, e_n, eps_post, fire):
        """``(theta_next, clipped)`` over one sample (CasADi).

        Parameters
        ----------
        spec : TriggerSpec
        dt : float
            Sample time.
        theta, e_n : casadi.SX
            State and last backstepping error at this tick.
        eps_post : casadi.SX
            Hold error after the reset (0 on a channel that transmits).
        fire : casadi.SX
            1 on a channel that transmits at this tick.

        Returns
        -------
        (casadi.SX, casadi.SX)
        """
        return theta, theta * 0

    def event_np(self, spec: TriggerSpec, eps: float, e_n: float, theta: float) -> bool:
        """NumPy twin of `event` for one channel.

        Parameters
        ----------
        spec : TriggerSpec
        eps, e_n, theta : float

        Returns
        -------
        bool
        """
        raise NotImplementedError

    def update_np(self, spec: TriggerSpec, dt: float, theta: float, e_n: float, eps_post: float, fired: bool) -> float:
        """NumPy twin of `update` for one channel (the next ``theta``).

        Parameters
        ----------
        spec : TriggerSpec
        dt : float
        theta, e_n, eps_post : float
        fired : bool

        Returns
        -------
        float
        """
        return theta


def register(rule: TriggerRule) -> TriggerRule:
    """Add a rule to `REGISTRY` under its key; its kind must be declared in `TRIGGER_KINDS`.

    Parameters
    ----------
    rule : TriggerRule

    Returns
    -------
    TriggerRule
        ``rule`` itself (so a module can write ``RULE = register(MyRule())``).

    Raises
    ------
    ValueError
        If the kind is not declared in `symbolic.problem.settings.TRIGGER_KINDS`, or the key is taken.
    """
    if rule.kind not in TRIGGER_KINDS:
        raise ValueError(f"trigger rule {type(rule).__name__}: kind {rule.kind!r} is not declared in symbolic.problem.settings.TRIGGER_KINDS")
    if rule.key in REGISTRY:
        raise ValueError(f"trigger rule {rule.key!r} is registered twice")
    REGISTRY[rule.key] = rule
    return rule


def rule_for(settings: TriggerSettings) -> TriggerRule:
    """The registered rule of ``settings`` (``kind``; ``"dynamic/<sign>"`` for the dynamic kind).

    Parameters
    ----------
    settings : TriggerSettings

    Returns
    -------
    TriggerRule

    Raises
    ------
    KeyError
        If no rule is registered for it (a kind declared but not implemented).
    """
    key = f"dynamic/{settings.sign}" if settings.kind == "dynamic" else settings.kind
    try:
        return REGISTRY[key]
    except KeyError:
        raise KeyError(f"trigger.kind = {settings.kind!r}: no rule registered for {key!r}; registered: {', '.join(sorted(REGISTRY))}") from None


__all__ = ["REGISTRY", "TriggerRule", "TriggerSpec", "register", "rule_for"]
