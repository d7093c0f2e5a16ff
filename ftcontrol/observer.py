"""Former location of `ftcontrol.observers.ftdo` (kept so old imports work; import from there)."""
from __future__ import annotations

import sys as _sys

from .observers import ftdo as _module

_sys.modules[__name__] = _module
