"""``trigger.kind = "integral"``: transmit when the integral of the trigger's error quadratic turns positive.

The integral-based event trigger of Mousavi, Ghodrat and Marquez ("_Integral-based
event-triggered control scheme for a general class of non-linear systems", IET
Control Theory & Applications 9(13), 2015), with this package's static quadratic
and absolute threshold: a channel transmits at the first tick after its last event
``t_k`` at which

    I(t) = integral from t_k to t of ( eps(s)^2 - eta e_n(s)^2 - m ) ds  >  0.

The static trigger demands ``eps^2 <= eta e_n^2 + m`` at every instant; this one only
on average since the last event, so a brief excursion of ``eps`` does not transmit.

On the sample grid the state ``theta`` is the integral so far, by the left rectangle
rule with the post-reset error (the same Euler discretisation as ``theta`` of the
dynamic trigger, Algorithm 1, line 13): ``theta_{j+1} = (0 if the channel transmitted at
t_j else theta_j) + Delta t (eps+_j^2 - eta e_n,j^2 - m)``, and the event test at
``t_j`` is ``theta_j > 0``. Right after an event the integrand is
``-(eta e_n^2 + m) <= 0``, so with ``eta e_n^2 + m > 0`` a channel waits at least two
samples between events.

What `verification` can say about it (declared with the kind in
`symbolic.problem.settings.TRIGGER_KINDS`): the ranges D1 of ``eta``, ``m``, ``dwell``; and D4,
because an event needs ``eps^2 > eta e_n^2 + m >= m`` at some instant in between,
every inter-event time is at least the static trigger's, so the static MIET bound
holds. The fixed-time settling bounds of Theorem 2 use the pointwise inequality and
are *not* proven for this rule: the check names that assumption (``conditional``).
"""
from __future__ import annotations

import casadi as ca

from .base import TriggerRule, register


class _Integral(TriggerRule):
    """The integral-based event trigger; ``theta`` is the running integral, reset at events."""

    kind = "integral"

    def event(self, spec, eps, e_n, theta):
        """``I(t_j) > 0`` (see `TriggerRule.event`)."""
        return theta > 0

    def update(self, spec, dt, theta, e_n, eps_post, fire):
        """Reset at an event, then one rectangle of the integrand (see `TriggerRule.update`)."""
        s = spec.settings
        return ca.if_else(fire, 0, theta) + dt * (eps_post**2 - s.eta * e_n**2 - s.m), theta * 0

    def event_np(self, spec, eps, e_n, theta):
        """``I(t_j) > 0`` in floats (see `TriggerRule.event_np`)."""
        return theta > 0.0

    def update_np(self, spec, dt, theta, e_n, eps_post, fired):
        """The reset and rectangle in floats (see `TriggerRule.update_np`)."""
        s = spec.settings
        return (0.0 if fired else theta) + dt * (eps_post * eps_post - s.eta * e_n * e_n - s.m)


RULE = register(_Integral())
