"""``trigger.kind = "static"``: transmit when ``eps^2 > eta e_n^2 + m`` (Eq. (27) with ``sigma = 0``)."""
from __future__ import annotations

from .base import TriggerRule, register


class _Static(TriggerRule):
    """The static event condition; no state."""

    kind = "static"

    def event(self, spec, eps, e_n, theta):
        """``eps^2 > eta e_n^2 + m`` (see `TriggerRule.event`)."""
        s = spec.settings
        return eps**2 > s.eta * e_n**2 + s.m

    def event_np(self, spec, eps, e_n, theta):
        """``eps^2 > eta e_n^2 + m`` in floats (see `TriggerRule.event_np`)."""
        s = spec.settings
        return eps * eps > s.eta * e_n ** 2 + s.m + 0.0


RULE = register(_Static())
