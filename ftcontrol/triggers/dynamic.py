"""``trigger.kind = "dynamic"``: ``eps^2 > sigma theta + eta e_n^2 + m`` with ``theta`` by Eq. (28).

Two signs of the ``theta`` dynamics, one rule each (``trigger.sign``):

* ``"girard"`` (default, Girard 2015): ``theta' = -mu theta + eta e_n^2 + m - eps^2``,
  which keeps ``theta >= 0`` between events;
* ``"paper"``: Eq. (28) as printed, ``theta' = -mu theta + eps^2 - eta e_n^2``, which
  drives ``theta`` negative after every event unless ``projection = true``.

``theta`` takes one explicit-Euler step per sample with the post-reset ``eps``
(Algorithm 1, lines 9 and 13). Under Girard's sign this keeps ``theta >= 0`` whenever
``Delta t <= 1/(mu + sigma)`` (check D5): on a quiet tick ``eps^2 <= sigma theta +
eta e_n^2 + m`` gives ``theta_+ >= (1 - (mu + sigma) Delta t) theta``; on an event
tick ``theta_+ = (1 - mu Delta t) theta + Delta t (eta e_n^2 + m)``. Euler is what
Algorithm 1 prints, so the paper's event counts are reproducible; the exact update
would only relax the positivity bound to ``ln(1 + mu/sigma)/mu``.
"""
from __future__ import annotations

import casadi as ca

from .base import TriggerRule, register


class _DynamicGirard(TriggerRule):
    """The dynamic event condition with Girard's sign of ``theta'``."""

    kind = "dynamic"
    sign = "girard"

    def theta0(self, settings):
        """``trigger.theta0`` (see `TriggerRule.theta0`)."""
        return settings.theta0

    def projects(self, settings):
        """``trigger.projection`` (see `TriggerRule.projects`)."""
        return bool(settings.projection)

    def event(self, spec, eps, e_n, theta):
        """``eps^2 > sigma theta + eta e_n^2 + m``, Eq. (27) (see `TriggerRule.event`)."""
        s = spec.settings
        threshold = s.eta * e_n**2 + s.m
        return eps**2 > threshold + s.sigma * theta

    def event_np(self, spec, eps, e_n, theta):
        """Eq. (27) in floats (see `TriggerRule.event_np`)."""
        s = spec.settings
        return eps * eps > s.eta * e_n ** 2 + s.m + s.sigma * theta

    def rate(self, spec, theta, e_n, eps_post):
        """``theta'`` (CasADi or floats: the same arithmetic on both)."""
        s = spec.settings
        return -s.mu * theta + s.eta * e_n**2 + s.m - eps_post**2

    def update(self, spec, dt, theta, e_n, eps_post, fire):
        """Explicit Euler, projected if `projects` (see `TriggerRule.update`)."""
        nxt = theta + dt * self.rate(spec, theta, e_n, eps_post)
        if self.projects(spec.settings):
            return ca.fmax(nxt, 0), nxt < 0
        return nxt, theta * 0

    def rate_np(self, spec, theta, e_n, eps_post):
        """``theta'`` in floats."""
        s = spec.settings
        return -s.mu * theta + s.eta * e_n**2 + s.m - eps_post**2

    def update_np(self, spec, dt, theta, e_n, eps_post, fired):
        """Explicit Euler in floats (see `TriggerRule.update_np`)."""
        th = theta + dt * self.rate_np(spec, theta, e_n, eps_post)
        return max(th, 0.0) if self.projects(spec.settings) else th


class _DynamicPaper(_DynamicGirard):
    """The dynamic event condition with Eq. (28)'s printed sign."""

    sign = "paper"

    def rate(self, spec, theta, e_n, eps_post):
        """``theta' = -mu theta + eps^2 - eta e_n^2``, Eq. (28)."""
        s = spec.settings
        return -s.mu * theta + eps_post**2 - s.eta * e_n**2

    def rate_np(self, spec, theta, e_n, eps_post):
        """Eq. (28) in floats."""
        s = spec.settings
        return -s.mu * theta + eps_post**2 - s.eta * e_n**2


GIRARD = register(_DynamicGirard())
PAPER = register(_DynamicPaper())
