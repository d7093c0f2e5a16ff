"""Former location of `ftcontrol.simulation.actuator` (kept so old imports work; import from there)."""
from __future__ import annotations

import sys as _sys

from .simulation import actuator as _module

_sys.modules[__name__] = _module
