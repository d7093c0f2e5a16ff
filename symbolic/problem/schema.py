"""The settings schema: each settings field declares its rules once, here they are read.

A field of a settings dataclass (`symbolic.problem.settings`) is declared with `setting`::

    sample_time: float = setting(0.001, unit="s", range=POSITIVE, equation="Alg. 1",
                                 condition=Condition("S1", POSITIVE))

Its *type* and *choices* come from the annotation (``float``, ``Literal[...]``,
``tuple[float, ...]``, ``Optional[...]``); the metadata adds the *unit*, the
*structural range* (without it nothing can run: the loader refuses the value), the
*gain condition* (a theorem's range: `verification` reports it as a finding with its
id, never refuses it), the *equation* it comes from, and ``per`` when its length
follows the plant (``"steps"``, ``"states"``, ``"inputs"``, ``"disturbances"``).

Everything that checks a settings value derives from that declaration: the problem
file loader (`symbolic.problem.file`) converts TOML values with
`symbolic.problem.validation.convert`; the ``simulate()`` overrides and `verification.inputs`
check settings objects built in Python with `symbolic.problem.validation.validate`;
`verification.findings.PARAMETER_CONSTRAINTS` is read off the declared conditions by
`conditions`. Messages name the file (``source``), the dotted field and what is allowed.

This module imports neither SymPy nor CasADi.
"""
from __future__ import annotations

import dataclasses
import functools
import typing
from dataclasses import dataclass
from typing import Any, Literal, Optional, Union

Closed = Literal["neither", "left", "right", "both"]


# ---------------------------------------------------------------------- declarations
@dataclass(frozen=True)
class Range:
    """An admissible interval, in the style of scikit-learn's ``Interval``.

    Parameters
    ----------
    left, right : float or None
        Bounds; None means unbounded on that side.
    closed : {"neither", "left", "right", "both"}
        Which bounds belong to the interval.
    """

    left: Optional[float] = None
    right: Optional[float] = None
    closed: Closed = "neither"

    def _ops(self) -> tuple[str, str]:
        lo = ">=" if self.closed in ("left", "both") else ">"
        hi = "<=" if self.closed in ("right", "both") else "<"
        return lo, hi

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies in the interval (exact comparison).

        Parameters
        ----------
        x : float
            The value tested.

        Returns
        -------
        bool
            True inside the interval.
        """
        lo, hi = self._ops()
        ok_lo = self.left is None or self._holds(x, self.left, lo)
        ok_hi = self.right is None or self._holds(x, self.right, hi)
        return bool(ok_lo and ok_hi)

    @staticmethod
    def _show(value: float) -> str:
        return f"{value:g}"

    @staticmethod
    def _holds(x: float, bound: float, op: str) -> bool:
        # Exact here; `verification.findings.Interval` puts its tie rule in.
        return {">": x > bound, ">=": x >= bound, "<": x < bound, "<=": x <= bound}[op]

    def requirement(self, integer: bool = False) -> str:
        """The rule as it ends a message: ``"must be > 0"``, ``"must be at least 1"``.

        Parameters
        ----------
        integer : bool
            Whether the value is a whole number (``>= 1`` reads "at least 1").

        Returns
        -------
        str
            A short sentence fragment.
        """
        lo, hi = self._ops()
        if self.right is None and self.left is not None:
            if integer and lo == ">=":
                return f"must be at least {self.left:g}"
            return f"must be {lo} {self.left:g}"
        if self.left is None and self.right is not None:
            return f"must be {hi} {self.right:g}"
        return f"must satisfy {self.describe('x')}"

    def describe(self, name: str, number=None) -> str:
        """``"0 < gamma1 < 1"`` style text.

        Parameters
        ----------
        name : str
            The quantity's name, put between the bounds.
        number : callable, optional
            Formats a bound (default: the class's ``_show``, ``format(x, "g")`` here).

        Returns
        -------
        str
            E.g. ``"0 < gamma1 < 1"`` or ``"0 <= m"``.
        """
        show = number or self._show
        lo, hi = self._ops()
        left = f"{show(self.left)} {'<=' if lo == '>=' else '<'} " if self.left is not None else ""
        right = f" {'<=' if hi == '<=' else '<'} {show(self.right)}" if self.right is not None else ""
        return f"{left}{name}{right}"


POSITIVE = Range(0.0, None, "neither")
NONNEGATIVE = Range(0.0, None, "left")
AT_LEAST_ONE = Range(1.0, None, "left")


@dataclass(frozen=True)
class Condition:
    """A gain condition of a theorem: reported by `verification` as a finding, not refused.

    Parameters
    ----------
    finding : str
        Checklist id of the finding, e.g. ``"C1"``.
    range : Range
        The admissible range of the corrected design.
    equation : str, optional
        Where the condition comes from; default: the field's ``equation``.
    paper : Range, optional
        The paper's own (narrower) range, used in ``mode="paper"``.
    paper_equation : str, optional
        Where the paper states ``paper``.
    """

    finding: str
    range: Range
    equation: str = ""
    paper: Optional[Range] = None
    paper_equation: str = ""


@dataclass(frozen=True)
class Variant:
    """One value of a choice field that selects a rule (a trigger kind): what it reads, what is proven.

    Parameters
    ----------
    name : str
        The value, e.g. ``"dynamic"``.
    summary : str
        One line for messages and docs.
    uses : tuple of str
        The fields of the section the rule reads (the others are ignored for it).
    findings : tuple of str
        Checklist ids `verification` evaluates for it (``"D1"``: the declared
        conditions of the fields in ``uses``; the others are rule-specific).
    equation : str
        Where the rule comes from.
    theta : bool
        Whether the rule carries a dynamic variable ``theta``.
    unproven : tuple of str
        Statements no proof covers for this rule; `verification` reports each as
        ``uncertified``.
    """

    name: str
    summary: str
    uses: tuple = ()
    findings: tuple = ()
    equation: str = ""
    theta: bool = False
    unproven: tuple = ()


def setting(default: Any = None, *, unit: str = "", range: Optional[Range] = None, condition: Optional[Condition] = None,
            equation: str = "", per: Optional[str] = None, choices: tuple = ()):
    """Declare a settings field: its default and its rules (see the module docstring).

    Parameters
    ----------
    default : object
        The default value (immutable: settings are frozen).
    unit : str
        Physical unit, e.g. ``"s"``; ``""`` for a dimensionless value.
    range : Range, optional
        Structural range: a value outside it is refused on load.
    condition : Condition, optional
        Gain condition checked by `verification`.
    equation : str
        Paper equation or section the field belongs to.
    per : {"steps", "states", "inputs", "disturbances"}, optional
        The field has one entry per backstepping step / physical state / input /
        disturbance input; its length is checked against the plant.
    choices : tuple of str, optional
        Allowed values of a ``str`` field when they are not spelled as a ``Literal``
        (e.g. the names of a table of `Variant`).

    Returns
    -------
    dataclasses.Field
        A field whose ``metadata["schema"]`` holds the rules.
    """
    meta = {"unit": unit, "range": range, "condition": condition, "equation": equation, "per": per}
    if choices:
        meta["choices"] = tuple(choices)
    return dataclasses.field(default=default, metadata={"schema": meta})


@dataclass(frozen=True)
class Spec:
    """The resolved declaration of one settings field.

    Attributes
    ----------
    section, name : str
        ``"trigger"``, ``"eta"``: the dotted field is ``section.name``.
    base : type
        ``float``, ``int``, ``bool`` or ``str``: the type of one entry.
    sequence : bool
        Whether the value is a tuple of ``base`` (a scalar in a file is one entry).
    optional : bool
        Whether ``None`` is allowed (then the field may be absent).
    choices : tuple of str
        Allowed values of a ``Literal`` field (empty otherwise).
    default : object
        The default value.
    unit, equation : str
        As declared.
    range : Range or None
        Structural range.
    condition : Condition or None
        Gain condition.
    per : str or None
        What the length follows.
    """

    section: str
    name: str
    base: type
    sequence: bool
    optional: bool
    choices: tuple
    default: Any
    unit: str = ""
    equation: str = ""
    range: Optional[Range] = None
    condition: Optional[Condition] = None
    per: Optional[str] = None

    @property
    def field(self) -> str:
        """The dotted field, ``"section.name"``."""
        return f"{self.section}.{self.name}"


def _resolve(hint: Any) -> tuple[type, bool, bool, tuple]:
    """(base type, sequence, optional, choices) of a settings annotation."""
    optional = False
    if typing.get_origin(hint) is Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional = len(args) < len(typing.get_args(hint))
        (hint,) = args
    if typing.get_origin(hint) is Literal:
        return str, False, optional, tuple(typing.get_args(hint))
    if typing.get_origin(hint) is tuple:
        return typing.get_args(hint)[0], True, optional, ()
    if hint in (float, int, bool, str):
        return hint, False, optional, ()
    raise TypeError(f"unsupported settings type {hint!r}")  # a programming error, not bad input


@functools.lru_cache(maxsize=None)
def specs(cls: type) -> tuple:
    """The `Spec` of every field of a settings dataclass, in declaration order.

    Parameters
    ----------
    cls : type
        A settings dataclass with a ``SECTION`` class attribute.

    Returns
    -------
    tuple of Spec
    """
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        base, sequence, optional, choices = _resolve(hints[f.name])
        meta = dict(f.metadata.get("schema", {}))
        choices = meta.pop("choices", choices)
        out.append(Spec(cls.SECTION, f.name, base, sequence, optional, choices, f.default, **meta))
    return tuple(out)


def spec_of(cls: type, name: str) -> Spec:
    """The `Spec` of field ``name`` of ``cls``.

    Parameters
    ----------
    cls : type
        A settings dataclass.
    name : str
        A field name.

    Returns
    -------
    Spec

    Raises
    ------
    KeyError
        If ``cls`` has no such field.
    """
    for s in specs(cls):
        if s.name == name:
            return s
    raise KeyError(f"{cls.__name__} has no field {name!r}")


def conditions(classes, paper: bool = False) -> dict:
    """Declared gain conditions by dotted field (``"controller.k1[i]"`` for per-step gains).

    Parameters
    ----------
    classes : iterable of type
        Settings dataclasses.
    paper : bool
        Use the paper's ranges where one is declared.

    Returns
    -------
    dict
        ``field -> (finding id, Range, equation)``.
    """
    out = {}
    for cls in classes:
        for s in specs(cls):
            c = s.condition
            if c is None:
                continue
            key = s.field + ("[i]" if s.per == "steps" else "")
            if paper and c.paper is not None:
                out[key] = (c.finding, c.paper, c.paper_equation or c.equation or s.equation)
            else:
                out[key] = (c.finding, c.range, c.equation or s.equation)
    return out


__all__ = [
    "Range",
    "Condition",
    "Spec",
    "Variant",
    "POSITIVE",
    "NONNEGATIVE",
    "AT_LEAST_ONE",
    "setting",
    "specs",
    "spec_of",
    "conditions",
]
