"""Former location of `ftcontrol.simulation.reference_stepper` (kept so old imports work; import from there)."""
from __future__ import annotations

import sys as _sys

from .simulation import reference_stepper as _module

_sys.modules[__name__] = _module
