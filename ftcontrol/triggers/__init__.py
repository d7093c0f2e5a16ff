"""Event-triggering rules on the sample grid, Eqs. (26)-(28): one registered object per rule.

The trigger is tested at the controller ticks ``t_j = j Delta t`` only: the paper's
continuous ``inf`` in Eq. (27) becomes a per-tick test, so inter-event times are
whole multiples of ``Delta t``. Per channel, with the hold error ``eps = v_eff - u*``
of Eq. (26) (`ftcontrol.simulation.tick`):

* a rule's event test says whether the channel wants to transmit (`TriggerRule.event`);
* a dwell time blocks a channel for ``ceil(dwell / Delta t)`` ticks after its last event;
* ``scope = "vector"``: any channel's event transmits every channel;
* the first tick (``t = 0``) always transmits: no command exists before it;
* the rule's state ``theta`` then takes its step with the post-reset error
  (``eps = 0`` on a channel that has just transmitted, Algorithm 1, line 9).

The rules, one module each: `periodic`, `static`, `dynamic` (Girard's and the
paper's sign), `fixed_time`, `integral`. Every module of this package is imported
here, so a new rule is one new module that calls `register` (and its ``trigger.kind``
entry in `symbolic.problem.settings.TRIGGER_KINDS`); see CONTRIBUTING.md.
"""
from __future__ import annotations

import importlib
import pkgutil

from .base import REGISTRY, TriggerRule, TriggerSpec, register, rule_for

for _info in pkgutil.iter_modules(__path__):
    if _info.name != "base" and not _info.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_info.name}")


__all__ = ["REGISTRY", "TriggerRule", "TriggerSpec", "register", "rule_for"]
