"""Former home of the engine; it now lives in `ftcontrol.simulation` (kept so old imports work).

Import from the modules named below instead: `ftcontrol.simulation.model`
(``LoopModel``), `ftcontrol.simulation.layout` (state, record, faults),
`ftcontrol.simulation.tick` (``build_step``), `ftcontrol.simulation.runner`
(``Engine``), `ftcontrol.simulation.lockstep`, `ftcontrol.simulation.cache`.
"""
from __future__ import annotations

from .simulation.cache import cache_directory
from .simulation.cache import compile_loop as _compile  # noqa: F401
from .simulation.cache import trusted_file as _trusted_file  # noqa: F401
from .simulation.layout import FAULTS, RECORD, StateLayout, record_sizes  # noqa: F401
from .simulation.layout import any_of as _any  # noqa: F401
from .simulation.lockstep import SUMMARY_SIGNALS, build_lockstep, build_summary_run, summarise  # noqa: F401
from .simulation.model import LoopModel  # noqa: F401
from .simulation.runner import Engine, build_run, first_fault, initial_state  # noqa: F401
from .simulation.simd import cpu_flags as _cpu_flags  # noqa: F401
from .simulation.tick import build_step  # noqa: F401
