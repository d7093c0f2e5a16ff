"""Findings of the gain checker, and constraints declared as data.

A `Finding` is one row of the checklist of errata R8 (ids O1-O7, C1-C8,
D1-D6, S1, T1) evaluated on numbers. Admissible ranges are declared as data in the
style of scikit-learn's ``_parameter_constraints`` (an `Interval` per dotted
field), and evaluated by one function, `interval_finding`, so that every range
check prints the same kind of requirement and margin.

Two layers are kept apart on purpose:

* a value of the wrong *type* (missing, ``str``, ``bool``, NaN, inf) is bad input:
  `verification.inputs` checks it by its declaration (`symbolic.problem.schema`) and raises
  `symbolic.errors.InputError` naming the dotted field;
* a finite number *outside its range* (``gamma1 = 1.2``) is a verdict: a ``fail``
  finding, never a crash.

Ties are decided deterministically: two numbers closer than `REL_TOL` (relative,
with an absolute floor of `REL_TOL` near zero) are treated as equal, so ``k >= c``
passes and ``k > c`` fails at equality, whatever the last bits of rounding are.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal, Optional

from symbolic.problem import schema
from symbolic.problem.schema import Range
from symbolic.problem.settings import SECTIONS

Status = Literal["pass", "fail", "unknown", "uncertified", "info", "conditional", "warn"]
Kind = Literal["necessary", "sufficient", "report-only", "estimate"]

#: The status values of a finding and what each means: the one vocabulary of every
#: row (table, Markdown, JSON, explorer); no other word is a status.
STATUS_MEANINGS = {
    "pass": "the condition holds",
    "fail": "a necessary or sufficient condition does not hold (the verdict is failed)",
    "unknown": "a necessary or sufficient condition could not be decided (the verdict is failed)",
    "uncertified": "a quantity no proof covers (e.g. T_obs, errata R2)",
    "info": "a value reported without a verdict",
    "conditional": "holds only under a named assumption (the verdict is conditional)",
    "warn": "a report-only or estimate condition that does not hold (never blocks)",
}
STATUSES = tuple(STATUS_MEANINGS)
KINDS = ("necessary", "sufficient", "report-only", "estimate")
#: Kinds whose ``fail`` or ``unknown`` decides the verdict.
BLOCKING_KINDS = ("necessary", "sufficient")

#: Relative tolerance of every comparison (documented in docs/verification.md).
REL_TOL = 1e-9


@dataclass(frozen=True)
class Finding:
    """One evaluated checklist condition.

    Attributes
    ----------
    id : str
        Checklist id (``"C3"``); sub-conditions add a suffix (``"D3.38"``,
        ``"C3[q2].2"`` names channel ``q2``, step 2).
    status : {"pass", "fail", "unknown", "uncertified", "info", "conditional", "warn"}
        The verdict, one of `STATUS_MEANINGS`. ``"fail"`` given for a report-only
        or estimate condition is stored as ``"warn"``: only necessary and
        sufficient rows decide the verdict, and a "fail" under a certified or
        conditional verdict would teach readers to ignore the word.
    value : float or None
        The quantity tested (the left-hand side).
    requirement : str
        The condition with numbers filled in, e.g. ``"k_23 >= c_2 = 1.65"``.
    margin : float or None
        ``value - threshold`` (positive is good), or None when not a comparison.
    equation : str
        Where the condition comes from (paper equation and/or errata item).
    kind : {"necessary", "sufficient", "report-only", "estimate"}
        What the condition means for the proof; only ``"necessary"`` and
        ``"sufficient"`` findings can block (see `blocking`).
    message : str
        One line a student understands.

    Raises
    ------
    ValueError
        If ``status`` is not in `STATUSES` or ``kind`` not in `KINDS`.
    """

    id: str
    status: Status
    value: Optional[float]
    requirement: str
    margin: Optional[float]
    equation: str
    kind: Kind
    message: str

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"Finding.status must be one of {STATUSES}, got {self.status!r}")
        if self.kind not in KINDS:
            raise ValueError(f"Finding.kind must be one of {KINDS}, got {self.kind!r}")
        if self.status == "fail" and self.kind not in BLOCKING_KINDS:
            object.__setattr__(self, "status", "warn")  # the rule of STATUS_MEANINGS, here once

    @property
    def blocking(self) -> bool:
        """True when this finding makes the report fail (exit code 1).

        Only necessary and sufficient conditions block, and only when they
        ``fail`` or cannot be decided (``unknown``).
        """
        return self.kind in BLOCKING_KINDS and self.status in ("fail", "unknown")

    def to_dict(self) -> dict:
        """Plain dict with the JSON keys of the issue (non-finite numbers become None).

        Returns
        -------
        dict
            The eight fields by name; ``value`` and ``margin`` pass through
            `finite_or_none`.
        """
        d = asdict(self)
        for key in ("value", "margin"):
            d[key] = finite_or_none(d[key])
        return d


def finite_or_none(x: Any) -> Any:
    """Map NaN and infinities to None (JSON has no such numbers); keep other values.

    Parameters
    ----------
    x : object
        Any value; only a non-finite Python ``float`` is replaced.

    Returns
    -------
    object
        ``None`` or ``x`` itself.
    """
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def fmt(x: Optional[float]) -> str:
    """Format a number for a requirement string (6 significant digits).

    Parameters
    ----------
    x : float or None
        The number; ``None`` is shown as ``"n/a"``, infinities as ``"inf"``/``"-inf"``.

    Returns
    -------
    str
        ``format(x, ".6g")`` or one of the special texts.
    """
    if x is None:
        return "n/a"
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6g}"


def is_close(a: float, b: float, rel: float = REL_TOL) -> bool:
    """``|a - b| <= rel * max(1, |a|, |b|)``: the tie rule of every comparison.

    Parameters
    ----------
    a, b : float
        The numbers compared.
    rel : float
        Relative tolerance; below magnitude 1 it acts as an absolute one.

    Returns
    -------
    bool
        True when ``a`` and ``b`` count as equal.
    """
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def compare(value: float, threshold: float, op: str) -> bool:
    """Evaluate ``value op threshold`` with the tie rule of `is_close`.

    Parameters
    ----------
    value : float
        Left-hand side.
    threshold : float
        Right-hand side.
    op : {">", ">=", "<", "<="}
        Strict operators fail at (near-)equality, non-strict ones pass.

    Returns
    -------
    bool
        The outcome of the comparison.

    Raises
    ------
    KeyError
        If ``op`` is not one of the four operators (and the values are not close).
    """
    if is_close(value, threshold):
        return op in (">=", "<=")
    return {">": value > threshold, ">=": value > threshold, "<": value < threshold, "<=": value < threshold}[op]


class Interval(Range):
    """An admissible range with the tie rule of `compare` (a `symbolic.problem.schema.Range`).

    Parameters
    ----------
    left, right : float or None
        Bounds; None means unbounded on that side.
    closed : {"neither", "left", "right", "both"}
        Which bounds belong to the interval.
    """

    @staticmethod
    def _holds(x: float, bound: float, op: str) -> bool:
        # `Range.contains` with the tie rule: at a bound within REL_TOL only a closed side holds.
        return compare(x, bound, op)

    @staticmethod
    def _show(value: float) -> str:
        # Bounds in requirements and messages with 6 significant digits, as every finding.
        return fmt(value)

    def margin(self, x: float) -> float:
        """Signed distance to the nearest bound (positive inside).

        Parameters
        ----------
        x : float
            The value.

        Returns
        -------
        float
            ``min(x - left, right - x)`` over the finite bounds; ``inf`` when
            unbounded on both sides.
        """
        parts = []
        if self.left is not None:
            parts.append(x - self.left)
        if self.right is not None:
            parts.append(self.right - x)
        return min(parts) if parts else math.inf


POSITIVE = Interval(0.0, None, "neither")
NONNEGATIVE = Interval(0.0, None, "left")


def _constraints(paper: bool) -> dict[str, tuple[str, Interval, str]]:
    return {key: (fid, Interval(r.left, r.right, r.closed), eq) for key, (fid, r, eq) in schema.conditions(SECTIONS.values(), paper).items()}


#: Admissible ranges of the corrected design, read off the settings declarations
#: (`symbolic.problem.settings`): dotted field -> (checklist id, interval, source equation);
#: ``[i]`` stands for every backstepping step.
PARAMETER_CONSTRAINTS: dict[str, tuple[str, Interval, str]] = _constraints(paper=False)

#: The paper's own (narrower) ranges where one is declared, used in ``mode="paper"``.
PAPER_CONSTRAINTS: dict[str, tuple[str, Interval, str]] = _constraints(paper=True)


def interval_finding(fid: str, name: str, value: float, interval: Interval, equation: str, kind: Kind = "necessary", why: str = "") -> Finding:
    """Evaluate one range constraint as a `Finding`.

    Parameters
    ----------
    fid : str
        Finding id, e.g. ``"C1.gamma1"``.
    name : str
        Name of the quantity in the requirement and message.
    value : float
        The value tested.
    interval : Interval
        The admissible range.
    equation : str
        Source of the constraint (paper equation, errata item).
    kind : {"necessary", "sufficient", "report-only", "estimate"}
        Kind of the finding.
    why : str
        Optional explanation appended to the message in parentheses.

    Returns
    -------
    Finding
        ``"pass"`` or ``"fail"``, with `Interval.margin` as the margin.
    """
    ok = interval.contains(value)
    req = interval.describe(name)
    msg = f"{name} = {fmt(value)} {'satisfies' if ok else 'violates'} {req}"
    if why:
        msg += f" ({why})"
    return Finding(fid, "pass" if ok else "fail", value, req, interval.margin(value), equation, kind, msg)


__all__ = [
    "Finding",
    "Interval",
    "KINDS",
    "STATUSES",
    "STATUS_MEANINGS",
    "BLOCKING_KINDS",
    "REL_TOL",
    "PARAMETER_CONSTRAINTS",
    "PAPER_CONSTRAINTS",
    "compare",
    "is_close",
    "fmt",
    "finite_or_none",
    "interval_finding",
]
