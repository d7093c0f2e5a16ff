"""``trigger.kind = "fixed_time"`` (FT-DETM): the dynamic trigger whose ``theta`` decays in fixed time.

``theta' = -mu theta - mu1 [theta]^p - mu2 [theta]^q + eta e_n^2 + m - eps^2`` with
the controller's ``p = (1+gamma1)/2``, ``q = (1+gamma2)/2`` (Girard's sign plus the two
fixed-time terms), always projected onto ``theta >= 0``: the ``theta^p`` term can
overshoot zero under Euler. With it the settling-time bound holds for any ``theta(0)``
(condition D6).
"""
from __future__ import annotations

import math

from ..observers.ftdo import sig
from .base import register
from .dynamic import _DynamicGirard


class _FixedTime(_DynamicGirard):
    """Girard's dynamic trigger with the ``-mu1 theta^p - mu2 theta^q`` terms."""

    kind = "fixed_time"
    sign = None

    def projects(self, settings):
        """Always (see the module docstring)."""
        return True

    def rate(self, spec, theta, e_n, eps_post):
        """``theta'`` with the fixed-time terms (CasADi)."""
        s = spec.settings
        return -s.mu * theta - s.mu1 * sig(theta, spec.p) - s.mu2 * sig(theta, spec.q) + s.eta * e_n**2 + s.m - eps_post**2

    def rate_np(self, spec, theta, e_n, eps_post):
        """``theta'`` with the fixed-time terms in floats."""
        s = spec.settings
        sp_ = math.copysign(abs(theta) ** spec.p, theta)
        sq_ = math.copysign(abs(theta) ** spec.q, theta)
        return -s.mu * theta - s.mu1 * sp_ - s.mu2 * sq_ + s.eta * e_n**2 + s.m - eps_post**2


RULE = register(_FixedTime())
