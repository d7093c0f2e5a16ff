"""Checking settings values against their declaration (`symbolic.problem.schema`), with clear messages.

One job: turn a value read from a problem file, or passed in Python, into the type its
field declares, or raise `symbolic.errors.InputError` naming the file, the dotted field
and what is allowed. `convert` checks one value (type, choices, structural range);
`validate` a whole settings object (after `upgrade` rewrote old spellings, with a
`FutureWarning`); the primitives `as_number` ... `as_boolean` are the loader's value rules
for every other part of a problem file too. No SymPy, no CasADi.
"""
from __future__ import annotations

import difflib
import math
import warnings
from typing import Any, Callable, Optional

from ..errors import InputError
from .schema import Spec, spec_of, specs


def kind_of(value: Any) -> str:
    """How a value is named in a message: ``"a string 'abc'"``, ``"a boolean (true)"``.

    Parameters
    ----------
    value : object
        Any value read from a file or passed in Python.

    Returns
    -------
    str
        A short description (strings cut at 40 characters).
    """
    if value is None:
        return "nothing (None)"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:40] + "..."
        return f"a string {shown!r}"
    if isinstance(value, (int, float)):
        return f"a number ({value!r})"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def did_you_mean(name: str, candidates) -> str:
    """``" (did you mean 'gamma1'?)"`` for the closest candidate, or ``""``.

    Parameters
    ----------
    name : str
        The unknown name.
    candidates : iterable
        The allowed names.

    Returns
    -------
    str
        The hint, with a leading space, or an empty string.
    """
    close = difflib.get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def plain(value: Any) -> Any:
    """NumPy scalars and arrays as Python numbers and lists (without importing NumPy).

    Parameters
    ----------
    value : object
        Any value.

    Returns
    -------
    object
        ``value.item()`` for a NumPy scalar, ``value.tolist()`` for an array,
        else ``value`` itself.
    """
    if type(value).__module__ == "numpy":
        if getattr(value, "ndim", None) == 0:
            return value.item()
        if hasattr(value, "tolist"):
            return value.tolist()
    return value


def non_finite_message(value: float, field: str, allowed: str = "a finite number") -> str:
    """Why a NaN or an infinity is refused, and what is allowed instead.

    Parameters
    ----------
    value : float
        ``nan``, ``inf`` or ``-inf``.
    field : str
        The dotted field.
    allowed : str
        What the field takes, e.g. ``"a finite number > 0"``.

    Returns
    -------
    str
        E.g. ``"nan is not allowed for controller.k2; allowed: a finite number > 0"``;
        only an infinity mentions overflow (a literal such as ``1e400`` reads as ``inf``).
    """
    text = "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    why = "" if math.isnan(value) else " (a number literal beyond 1.8e308, such as 1e400, also reads as inf)"
    return f"{text} is not allowed for {field}; allowed: {allowed}{why}"


def _type_check(name: str, summary: str, expected: str, accepts: Callable[[Any], bool], returns: str,
                refused: str = "", unwrap: bool = True,
                finish: Optional[Callable[[Any, str, Optional[str]], Any]] = None) -> Callable[..., Any]:
    """A converter that returns the value if ``accepts`` it (through ``finish``), else names ``expected``.

    The number, integer, string and boolean checks differ only in the test, the words
    and (for numbers) the finiteness check after it, so they are made here once.
    """

    def check(value: Any, field: str, source: Optional[str] = None) -> Any:
        if unwrap:  # NumPy scalars count as the Python value they hold
            value = plain(value)
        if not accepts(value):
            raise InputError(field, f"expected {expected}, got {kind_of(value)}", source)
        return value if finish is None else finish(value, field, source)

    check.__name__ = check.__qualname__ = name
    check.__doc__ = f"""{summary}

    Parameters
    ----------
    value : object
        The value.
    field : str
        Dotted field, for the message.
    source : str, optional
        The file, for the message.

    Returns
    -------
    {returns}

    Raises
    ------
    InputError
        For {refused or "anything but " + expected}.
    """
    return check


def _finite_float(value: Any, field: str, source: Optional[str]) -> float:
    if not math.isfinite(value):
        raise InputError(field, non_finite_message(value, field), source)
    return float(value)


as_number = _type_check("as_number", "A finite real number (not a boolean), as a float.", "a number",
                        lambda v: isinstance(v, (int, float)) and not isinstance(v, bool), "float",
                        refused="a non-number, a boolean, NaN or an infinity", finish=_finite_float)
as_integer = _type_check("as_integer", "A whole number (a TOML integer; ``4.0`` is not one).", "a whole number (integer)",
                         lambda v: isinstance(v, int) and not isinstance(v, bool), "int")
as_string = _type_check("as_string", "A string.", "a string", lambda v: isinstance(v, str), "str", unwrap=False)
as_boolean = _type_check("as_boolean", "``true`` or ``false``.", "true or false", lambda v: isinstance(v, bool), "bool")


_CONVERT = {float: as_number, int: as_integer, str: as_string, bool: as_boolean}


# ---------------------------------------------------------------------- checking
def convert(spec: Spec, value: Any, source: Optional[str] = None):
    """Check one value against its declaration and return it in the field's type.

    Accepts what a TOML file holds (a list for a sequence, a scalar meaning one
    entry) and what Python passes (tuples, NumPy scalars). Checks the type, the
    choices and the structural range; not the length against the plant (that is
    `symbolic.problem.file`'s, which sees the plant) and not the gain condition.

    Parameters
    ----------
    spec : Spec
        The field's declaration.
    value : object
        The value; ``None`` is allowed for optional fields only.
    source : str, optional
        The file (or ``"simulate() argument"``), for messages.

    Returns
    -------
    object
        ``float``, ``int``, ``bool``, ``str``, a tuple of those, or ``None``.

    Raises
    ------
    InputError
        Naming ``source``, the dotted field and what is allowed.
    """
    fld = spec.field
    value = plain(value)
    if value is None:
        if spec.optional:
            return None
        raise InputError(fld, f"is missing; expected {_expected(spec)}", source)
    if spec.sequence:
        items = list(value) if isinstance(value, (list, tuple)) else [value]
        if not items and spec.default != ():  # () is a declared "none" (no disturbance strings)
            raise InputError(fld, f"is an empty list; give {_expected(spec)}", source)
        many = isinstance(value, (list, tuple))
        return tuple(_one(spec, v, f"{fld}[{k}]" if many else fld, source) for k, v in enumerate(items))
    return _one(spec, value, fld, source)


def _expected(spec: Spec) -> str:
    what = {float: "number", int: "whole number", str: "string", bool: "true or false"}[spec.base]
    return f"a {what} or a list of {what}s" if spec.sequence else ("true or false" if spec.base is bool else f"a {what}")


def _allowed(spec: Spec) -> str:
    """``"a finite number > 0 (condition C2 of (21)-(25))"``: the value a float field takes."""
    cond = spec.condition
    rng = spec.range if spec.range is not None else (cond.range if cond is not None else None)
    if rng is None:
        return "a finite number"
    if rng.left is not None and rng.right is not None:
        text = f"a finite number with {rng.describe(spec.name)}"
    else:
        text = f"a finite number {rng.requirement()[len('must be '):]}"
    if spec.range is None and cond is not None:
        where = cond.equation or spec.equation
        text += f" (condition {cond.finding}{f' of {where}' if where else ''})"
    return text


def _one(spec: Spec, value: Any, fld: str, source: Optional[str]):
    if spec.base is float and isinstance(value, float) and not math.isfinite(value):
        raise InputError(fld, non_finite_message(value, fld, _allowed(spec)), source)
    out = _CONVERT[spec.base](value, fld, source)
    if spec.choices and out not in spec.choices:
        raise InputError(fld, f"{out[:40]!r} is not allowed{did_you_mean(out, spec.choices)}; allowed: {', '.join(map(repr, spec.choices))}", source)
    if spec.range is not None and not spec.range.contains(out):
        raise InputError(fld, f"{spec.range.requirement(spec.base is int)}, got {out!r}", source)
    return out


def check_swept(key: str, values, source: Optional[str] = None, label: Optional[str] = None) -> None:
    """Check the values of one swept setting (``sweep --set KEY=...``, `ftcontrol.sweep`) before any run.

    Each value passes `convert` (type, choices, structural range) and, unlike a value in
    a problem file, the field's gain condition too: a file outside a condition gets a
    failed verdict from ``check`` and ``simulate``, but a sweep prints no verdict per
    point, so a point outside the theorem's conditions (``trigger.eta = -1``,
    ``controller.gamma1 = 1.5``) would be tabulated as if it were covered.

    Parameters
    ----------
    key : str
        The dotted field, e.g. ``"trigger.eta"``.
    values : sequence
        The grid values of ``key``.
    source : str, optional
        Where the grid came from (``"--set"``, ``"sweep() argument"``), for messages.
    label : str, optional
        The field as the message names it (default ``key``).

    Raises
    ------
    InputError
        Naming ``label``, the value and what is allowed (with the condition's finding id
        and equation), or a key that is no settings field (with the allowed ones).
    """
    from .settings import SECTIONS

    fld = label or key
    section, _, name = key.partition(".")
    if section not in SECTIONS or not name:
        raise InputError(fld, f"a grid key is a dotted settings field such as 'trigger.eta'; sections: {', '.join(SECTIONS)}", source)
    names = [s.name for s in specs(SECTIONS[section])]
    if name not in names:
        raise InputError(fld, f"unknown field of [{section}]{did_you_mean(name, names)}; allowed: {', '.join(sorted(names))}", source)
    spec = spec_of(SECTIONS[section], name)
    for v in values:
        try:
            value = convert(spec, v, source)
        except InputError as exc:
            raise InputError(fld, exc.message, source) from None
        cond = spec.condition
        bad = [x for x in (value if spec.sequence else (value,)) if cond is not None and not cond.range.contains(x)]
        if bad:
            where = cond.equation or spec.equation
            raise InputError(fld, f"{bad[0]!r} is outside condition {cond.finding}{f' of {where}' if where else ''}; allowed: "
                                  f"{cond.range.describe(name)} (a sweep point must meet the conditions its bounds are proven under)",
                             source)


def validate(settings: Any, cls: type, source: Optional[str] = None):
    """Check a settings object field by field; return a validated ``cls`` instance.

    For settings built in Python (``simulate(**overrides)``, `verification.check`
    on a hand-made `Problem`): every declared field is read by attribute (duck-typed
    stand-ins work; a missing attribute counts as ``None``) and passed to `convert`,
    after old spellings are rewritten (`upgrade`); then the class's cross-field rule
    ``cls.cross_check`` (if any) runs.

    Parameters
    ----------
    settings : object
        The settings object.
    cls : type
        The settings dataclass it should be.
    source : str, optional
        For messages.

    Returns
    -------
    cls instance
        With plain Python values (tuples, floats).

    Raises
    ------
    InputError
        As `convert`, or the cross-field rule.
    """
    raw = {s.name: getattr(settings, s.name, None) for s in specs(cls)}
    raw = upgrade(cls, raw, source)
    values = {s.name: convert(s, raw.get(s.name), source) for s in specs(cls)}
    check = getattr(cls, "cross_check", None)
    problem = check(values) if check is not None else None
    if problem is not None:
        raise InputError(problem[0], problem[1], source)
    return cls(**values)


def upgrade(cls: type, values: dict, source: Optional[str] = None) -> dict:
    """Rewrite old spellings (``cls.upgrade``) with a `FutureWarning` naming the file, field and new spelling.

    Parameters
    ----------
    cls : type
        The settings dataclass.
    values : dict
        Field name -> value, as read (a TOML table or attributes).
    source : str, optional
        The file, for the warning.

    Returns
    -------
    dict
        A new dict in the current spelling (``values`` itself when nothing changed).
    """
    hook = getattr(cls, "upgrade", None)
    if hook is None:
        return values
    new, notes = hook(dict(values))
    for field, message in notes:
        warnings.warn(f"{source + ': ' if source else ''}{field}: {message}", FutureWarning, stacklevel=3)
    return new if notes else values


__all__ = [
    "kind_of",
    "did_you_mean",
    "plain",
    "as_number",
    "as_integer",
    "as_string",
    "as_boolean",
    "convert",
    "check_swept",
    "validate",
    "upgrade",
]
