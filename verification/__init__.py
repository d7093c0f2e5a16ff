"""Verification before simulation: gain conditions and settling-time bounds.

Numbers only: this package imports nothing from `ftcontrol` (the simulation side),
and nothing heavy at import time (no NumPy/SciPy), so ``ftcontrol check`` is fast.

>>> from verification import check          # doctest: +SKIP
>>> check(problem).raise_if_failed()        # doctest: +SKIP
"""
from .findings import Finding
from .report import GainConditionError, GainReport, check

__all__ = ["check", "GainReport", "GainConditionError", "Finding"]
