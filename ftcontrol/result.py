"""Former location of `ftcontrol.simulation.result` (kept so old imports work; import from there)."""
from __future__ import annotations

import sys as _sys

from .simulation import result as _module

_sys.modules[__name__] = _module
