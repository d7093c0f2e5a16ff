"""``trigger.kind = "periodic"``: transmit at every sample (Algorithm 1 without events)."""
from __future__ import annotations

import casadi as ca

from .base import TriggerRule, register


class _Periodic(TriggerRule):
    """Every tick transmits; no state."""

    kind = "periodic"

    def event(self, spec, eps, e_n, theta):
        """All ones (see `TriggerRule.event`)."""
        return ca.SX.ones(eps.shape) if isinstance(eps, ca.SX) else eps * 0 + 1

    def event_np(self, spec, eps, e_n, theta):
        """True (see `TriggerRule.event_np`)."""
        return True


RULE = register(_Periodic())
