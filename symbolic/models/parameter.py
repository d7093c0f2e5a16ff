"""A model parameter (nominal value, unit, admissible range) and the symbol helpers of the models."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import sympy as sp

from ..errors import InputError


@dataclass(frozen=True)
class Parameter:
    """A model parameter: nominal value, unit and admissible range.

    Attributes
    ----------
    name : str
        Keyword of `build_model` and key of ``[plant.parameters]``.
    nominal : float
        Value used when none is given.
    unit : str
        Physical unit.
    meaning : str
        One line for docs and messages.
    minimum : float
        Lower limit (exclusive unless `minimum_inclusive`).
    maximum : float
        Upper limit (exclusive).
    minimum_inclusive : bool
        Whether `minimum` itself is admissible.
    """

    name: str
    nominal: float
    unit: str
    meaning: str
    minimum: float = 0.0
    maximum: float = math.inf
    minimum_inclusive: bool = False

    def check(self, value: object, field: str) -> float:
        """Return ``value`` as a float, or raise `InputError` naming ``field``.

        Parameters
        ----------
        value : object
            The user's value (bools and strings are refused, not converted).
        field : str
            Dotted field for the message, e.g. ``"plant.parameters.m2"``.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(field, f"expected a number ({self.meaning}, {self.unit}), got {type(value).__name__}")
        x = float(value)
        if not math.isfinite(x):
            raise InputError(field, f"must be finite, got {x}")
        low_ok = x >= self.minimum if self.minimum_inclusive else x > self.minimum
        if not low_ok or not x < self.maximum:
            lo = "[" if self.minimum_inclusive else "("
            hi = f"{self.maximum:g})" if math.isfinite(self.maximum) else "inf)"
            raise InputError(field, f"= {x:g} is outside the admissible range {lo}{self.minimum:g}, {hi} ({self.meaning})")
        return x


def _real(*names: str) -> tuple:
    return tuple(sp.Symbol(n, real=True) for n in names)


def _positive(*names: str) -> tuple:
    return tuple(sp.Symbol(n, positive=True) for n in names)


def _parameter_map(symbols: tuple, values: Mapping[str, float]) -> dict:
    return {s: values[s.name] for s in symbols}


__all__ = ["Parameter"]
