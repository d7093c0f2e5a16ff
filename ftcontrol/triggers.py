"""Event-triggering mechanisms on the sample grid, Eqs. (26)-(28) and math-audit section 2.4.

The trigger is tested at the controller ticks ``t_j = j Delta t`` only (audit
section 5: the paper's continuous ``inf`` in Eq. (27) becomes a per-tick test, so
inter-event times are whole multiples of ``Delta t``). Per channel ``j``:

* measurement error, Eq. (26): ``eps = v_eff - u*``, where ``v_eff`` is the channel
  input that the command currently held at the controller would produce now
  (``v_held`` itself when the channel commands are held; ``Phi^{-1}(t, x, u_held)``
  when the physical command is held, see `ftcontrol.actuator`);
* ``periodic``: transmit at every tick;
* ``static``: transmit when ``eps^2 > eta e_n^2 + m``;
* ``dynamic``: transmit when ``eps^2 > sigma theta + eta e_n^2 + m`` (Eq. (27) plus
  the audit's absolute threshold ``m``), with ``theta`` driven by

  - ``sign = "girard"`` (default): ``theta' = -mu theta + eta e_n^2 + m - eps^2``;
  - ``sign = "paper"``: Eq. (28) literally, ``theta' = -mu theta + eps^2 - eta e_n^2``,
    optionally projected onto ``theta >= 0``;
* ``fixed_time`` (FT-DETM): the dynamic test, with ``theta' = -mu theta - mu1 [theta]^p
  - mu2 [theta]^q + eta e_n^2 + m - eps^2`` and the controller's ``p = (1+gamma1)/2``,
  ``q = (1+gamma2)/2``; always projected onto ``theta >= 0`` (audit section 5:
  the ``theta^p`` term can overshoot zero under Euler).

* dwell time: a channel may not transmit again before ``dwell`` seconds have
  passed since its last event (rounded up to whole samples);
* scope ``channel``: each channel transmits on its own events; ``vector``: any
  channel's event transmits every channel.
* the first tick (``t = 0``) always transmits: no command exists before it.

Discretisation of ``theta``: explicit Euler at the sample time (Algorithm 1,
line 13), **with the post-reset eps** (``eps = 0`` on a channel that has just
transmitted, Algorithm 1, line 9; never the pre-reset value). Under the Girard
sign this keeps ``theta >= 0`` whenever ``Delta t <= 1/(mu + sigma)`` (audit
section 5, check D5): on a quiet tick ``eps^2 <= sigma theta + eta e_n^2 + m``
gives ``theta_+ >= (1 - (mu + sigma) Delta t) theta``; on an event tick
``theta_+ = (1 - mu Delta t) theta + Delta t (eta e_n^2 + m)``. Euler was chosen
over the exact exponential update because it is what Algorithm 1 prints, so the
paper's event counts are reproducible; the exact update would only relax the
positivity bound to ``ln(1 + mu/sigma)/mu``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from symbolic.settings import TriggerSettings, lyapunov_exponents

from .observer import sig


@dataclass(frozen=True)
class TriggerSpec:
    """A `TriggerSettings` resolved against the sample time and the controller exponents.

    Attributes
    ----------
    settings : TriggerSettings
    dwell_samples : int
        ``ceil(dwell / Delta t)``, at least 0.
    p, q : float
        Exponents of the FT-DETM terms (``kind = "fixed_time"``).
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
            Controller exponents; the FT-DETM uses ``p = (1+gamma1)/2``, ``q = (1+gamma2)/2``.
        """
        dwell = max(0, math.ceil(settings.dwell / sample_time - 1e-9)) if settings.dwell > 0 else 0
        return cls(settings, dwell, *lyapunov_exponents(gamma1, gamma2))

    @property
    def kind(self) -> str:
        """``"periodic"``, ``"static"`` or ``"dynamic"``."""
        return self.settings.kind

    @property
    def projects(self) -> bool:
        """Whether ``theta`` is clipped at 0 after each update."""
        s = self.settings
        return s.kind == "fixed_time" or bool(s.projection)


def wants_event(spec: TriggerSpec, eps, e_n, theta):
    """The per-channel triggering condition (without dwell and scope), Eq. (27).

    Parameters
    ----------
    spec : TriggerSpec
    eps : casadi.SX
        Measurement error ``eps`` per channel (pre-reset).
    e_n : casadi.SX
        Last backstepping error per channel.
    theta : casadi.SX
        Dynamic-trigger state per channel.

    Returns
    -------
    casadi.SX
        1 for "transmit", per channel.
    """
    s = spec.settings
    if s.kind == "periodic":
        return ca.SX.ones(eps.shape) if isinstance(eps, ca.SX) else eps * 0 + 1
    threshold = s.eta * e_n**2 + s.m
    if s.rule.theta:
        threshold = threshold + s.sigma * theta
    return eps**2 > threshold


def theta_step(spec: TriggerSpec, dt: float, theta, e_n, eps_post):
    """One explicit-Euler step of ``theta`` (Eq. (28) or its corrected forms).

    Parameters
    ----------
    spec : TriggerSpec
    dt : float
        Sample time.
    theta, e_n, eps_post : casadi.SX
        Current ``theta``, the last backstepping error and the post-reset
        measurement error.

    Returns
    -------
    theta_next : casadi.SX
        Unchanged for the periodic and static triggers.
    clipped : casadi.SX
        1 where the projection ``theta <- max(theta, 0)`` was active.
    """
    s = spec.settings
    if not s.rule.theta:
        return theta, theta * 0
    if s.kind == "fixed_time":
        rate = -s.mu * theta - s.mu1 * sig(theta, spec.p) - s.mu2 * sig(theta, spec.q) + s.eta * e_n**2 + s.m - eps_post**2
    elif s.sign == "girard":
        rate = -s.mu * theta + s.eta * e_n**2 + s.m - eps_post**2
    else:  # "paper"
        rate = -s.mu * theta + eps_post**2 - s.eta * e_n**2
    nxt = theta + dt * rate
    if spec.projects:
        return ca.fmax(nxt, 0), nxt < 0
    return nxt, theta * 0


def euler_positivity_limit(settings: TriggerSettings) -> float:
    """Largest sample time for which Euler keeps a Girard ``theta`` nonnegative: ``1/(mu+sigma)``.

    Parameters
    ----------
    settings : TriggerSettings
    """
    return 1.0 / (settings.mu + settings.sigma)


__all__ = ["TriggerSpec", "wants_event", "theta_step", "euler_positivity_limit"]
