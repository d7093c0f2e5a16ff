"""Safe expression parser: user strings to SymPy, through an ``ast`` whitelist.

`sympify` and `parse_expr` call `eval` and run code even with an emptied
namespace (reliability-anchors section 2.1), so no user text ever reaches them.
Instead the text is parsed by Python's own parser into a syntax tree, the tree is
checked node by node against a small whitelist, and the SymPy expression is built
directly from SymPy constructors. Nothing is executed.

Grammar accepted (everything else is rejected with a message naming the field):

* numbers: ``int`` and ``float`` literals (no ``bool``, ``complex``, strings);
* declared names (states, inputs, parameters, ``t``) and the constant ``pi``;
* ``+ - * / **`` and unary ``+ -``;
* calls of the functions in `FUNCTIONS`, positional arguments only.

Exponents of ``**`` must be numeric literals with ``|p| <= 64``, and the product of
nested exponents is capped too, so that ``((9**9)**9)**9`` cannot expand into a
huge number. A non-integer power of a base that SymPy cannot prove ``>= 0`` is
rejected: write ``sig(x, a)`` or ``abs(x)**a`` (the errata's rule that no fractional
power of a negative number is ever taken).

Float literals become `sympy.Float`; float *exponents* become exact `sympy.Rational`
(``x**0.5`` is ``sqrt(x)``), so that integer and half-integer powers are recognised.
"""
from __future__ import annotations

import ast
import keyword
import math
from typing import Mapping, Optional

import sympy as sp

from ..errors import ExpressionError, InputError
from .expression_tree import _Builder
from .language import (
    _IDENTIFIER,
    ALLOWED_SUMMARY,
    CONSTANTS,
    FUNCTIONS,
    MAX_EXPRESSION_DEPTH,
    MAX_LENGTH,
    MAX_NODES,
    MAX_NUMBER_BITS,
    RESERVED,
    _number,
)


def as_sympy(value: object, field: str, names: Optional[Mapping[str, sp.Expr]] = None, source: Optional[str] = None) -> sp.Expr:
    """A value given to the Python API as a SymPy expression, without ever evaluating a string.

    `sympy.sympify` runs ``eval`` on strings, so a string is parsed by `parse_expression`
    when ``names`` says which names it may use, and refused otherwise. SymPy objects
    pass through; Python and NumPy numbers must be finite; anything else goes through
    ``sympify(..., strict=True)``, which never parses text.

    Parameters
    ----------
    value : object
        A SymPy expression, a number, or (with ``names``) an expression string.
    field : str
        The argument or field named in errors, e.g. ``"f[0]"``.
    names : mapping of str to sympy.Expr, optional
        The names a string may use; without it strings are refused.
    source : str, optional
        Where the value came from, for messages.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        For a string without ``names`` (pass SymPy objects), a string that is not
        plain arithmetic on those names, a non-finite number, or a value SymPy does
        not convert without parsing.
    """
    if isinstance(value, sp.Basic):
        return value
    if isinstance(value, (str, bytes)):
        if names is None:
            raise ExpressionError(field, "strings are not evaluated here (SymPy's sympify would run them as code); pass a "
                                         "SymPy expression, e.g. sympy.sin(x1), or read the problem from a file", source)
        return parse_expression(value if isinstance(value, str) else value.decode("ascii", "replace"), names,
                                field=field, source=source)
    if isinstance(value, bool):
        raise ExpressionError(field, "expected an expression, got a boolean", source)
    if isinstance(value, (int, float)):
        return _number(value, field, source)
    try:
        out = sp.sympify(value, strict=True)
    except (sp.SympifyError, TypeError, ValueError) as exc:
        raise ExpressionError(field, f"expected a SymPy expression or a number, got {type(value).__name__} ({exc})", source) from None
    if isinstance(out, sp.Number) and not out.is_finite:
        raise ExpressionError(field, f"number {value!r} is not finite", source)
    return out


def validate_identifier(name: object, field: str, source: Optional[str] = None, taken=()) -> str:
    """Check a user-declared name (state, input or parameter) and return it.

    Parameters
    ----------
    name : object
        The candidate; must be a `str`.
    field : str
        Dotted field for the error message, e.g. ``"plant.states[0]"``.
    source : str, optional
        The file the name comes from.
    taken : collection of str
        Names already declared; a repeat is an error. A mapping (name -> the field
        that declared it) lets the message name both declarations.

    Raises
    ------
    InputError
        When the name is not ``^[A-Za-z][A-Za-z0-9_]{0,31}$``, is a Python keyword,
        a dunder, reserved (`RESERVED`) or already taken.
    """
    if not isinstance(name, str):
        raise InputError(field, f"expected a name (a string), got {type(name).__name__}", source)
    if not _IDENTIFIER.fullmatch(name):
        shown = name if len(name) <= 40 else name[:40] + "..."
        raise InputError(
            field,
            f"{shown!r} is not a valid name; allowed: a letter followed by up to 31 letters, digits or '_'",
            source,
        )
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        raise InputError(field, f"{name!r} is a Python keyword; choose another name", source)
    if name.startswith("__") or name.endswith("__"):
        raise InputError(field, f"{name!r}: names may not start or end with '__'", source)
    if name in RESERVED:
        raise InputError(field, f"{name!r} is reserved; reserved names: {', '.join(sorted(RESERVED))}", source)
    if name in taken:
        first = taken[name] if isinstance(taken, Mapping) else None
        where = f" (first at {first}, again at {field})" if first else ""
        raise InputError(field, f"{name!r} is declared twice{where}; every state, input and parameter needs its own name", source)
    return name


def parse_expression(
    text: object,
    names: Mapping[str, sp.Expr],
    *,
    field: str,
    source: Optional[str] = None,
) -> sp.Expr:
    """Parse an arithmetic expression string into a SymPy expression, safely.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"x1*x2 - sin(x1)"``. A plain `int` or `float` is
        accepted too and becomes a number.
    names : mapping of str to sympy.Expr
        The names the expression may use (states, inputs, parameters, ``t``);
        ``pi`` is always available.
    field : str
        Dotted field for error messages, e.g. ``"plant.f[1]"``.
    source : str, optional
        The file the expression comes from.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        When the text is not plain arithmetic on known names; the message names
        the construct that is not allowed and what is.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x", real=True)
    >>> parse_expression("2*x**2 - sin(x)", {"x": x}, field="f[0]")
    2*x**2 - sin(x)
    """
    if isinstance(text, bool):
        raise ExpressionError(field, "expected an expression string, got a boolean", source)
    if isinstance(text, (int, float)):
        return _number(text, field, source)
    if not isinstance(text, str):
        raise ExpressionError(field, f"expected an expression string, got {type(text).__name__}", source)
    if len(text) > MAX_LENGTH:
        raise ExpressionError(field, f"expression is {len(text)} characters long; at most {MAX_LENGTH} are allowed", source)
    if not text.strip():
        raise ExpressionError(field, "expression is empty", source)
    if not text.isascii():
        raise ExpressionError(field, _non_ascii(text), source)
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        msg = exc.msg or "invalid syntax"
        raise ExpressionError(field, f"not a valid expression ({msg}); {ALLOWED_SUMMARY}", source) from None
    except (MemoryError, RecursionError, ValueError):
        raise ExpressionError(field, "expression is too deeply nested or too complex to parse", source) from None
    count = 0
    for _ in ast.walk(tree):
        count += 1
        if count > MAX_NODES:
            raise ExpressionError(field, f"expression has more than {MAX_NODES} syntax nodes; split it or simplify it", source)
    table = dict(CONSTANTS)
    table.update(names)
    expr, _ = _Builder(table, field, source).build(tree.body, 0)
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise ExpressionError(field, "expression evaluates to an infinite or undefined value, e.g. a division by zero", source)
    depth = expression_depth(expr)
    if depth > MAX_EXPRESSION_DEPTH:
        raise ExpressionError(field, f"expression is nested {depth} levels deep (functions of functions of ...); at most "
                                     f"{MAX_EXPRESSION_DEPTH} are allowed, as the derivation differentiates it recursively", source)
    for number in expr.atoms(sp.Number):
        _check_magnitude(number, field, source)
    _check_constant_parts(expr, field, source)
    return expr


def _non_ascii(text: str) -> str:
    """Why a non-ASCII character is refused: Python's parser folds look-alikes (NFKC) into other names."""
    import unicodedata

    k, ch = next((k, c) for k, c in enumerate(text) if not c.isascii())
    folded = unicodedata.normalize("NFKC", ch)
    seen = f", which Python would silently read as {folded!r}" if folded != ch and folded.isascii() else ""
    name = unicodedata.name(ch, "unnamed")
    return (f"character {ch!r} (U+{ord(ch):04X} {name}) at position {k} is not allowed{seen}; "
            "expressions are plain ASCII: write names and operators with ASCII letters")


def expression_depth(expr: sp.Basic) -> int:
    """Depth of a SymPy expression tree (a symbol is 1), computed without recursion.

    Parameters
    ----------
    expr : sympy.Basic
    """
    deepest, stack = 0, [(expr, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((a, d + 1) for a in node.args)
    return deepest


def _check_constant_parts(expr: sp.Expr, field: str, source: Optional[str]) -> None:
    """Refuse constant subexpressions that are not real finite numbers.

    SymPy evaluates ``log(-1)`` to ``I*pi`` and keeps ``acos(2)`` as a complex
    constant; ``exp(exp(exp(1000)))`` is too large for a double. A model's terms must be
    real, so each constant part (a node with no free symbols) is evaluated once here.
    """
    if expr.has(sp.I):
        raise ExpressionError(field, "expression has a complex value (e.g. log of a negative number, asin/acos outside [-1, 1]); terms must be real", source)
    for sub in sp.preorder_traversal(expr):
        if not sub.free_symbols and not isinstance(sub, sp.Number) and sub.args:
            try:
                val = complex(sp.N(sub, 20))
            except (OverflowError, TypeError, ValueError):
                raise ExpressionError(field, f"the constant {str(sub)[:40]} cannot be evaluated as a finite real number", source) from None
            if val.imag != 0 or not math.isfinite(val.real):
                raise ExpressionError(field, f"the constant {str(sub)[:40]} is not a finite real number (value {val:.4g}); terms must be real", source)


def _check_magnitude(number: sp.Number, field: str, source: Optional[str]) -> None:
    """Refuse numbers no double can hold, or too long to print (``int`` -> ``str`` caps at 4300 digits)."""
    too_long = isinstance(number, sp.Rational) and max(abs(number.p).bit_length(), number.q.bit_length()) > MAX_NUMBER_BITS
    try:
        finite = math.isfinite(float(number))
    except (OverflowError, TypeError, ValueError):
        finite = False
    if too_long or not finite:
        raise ExpressionError(field, "a constant in the expression is outside double precision range; keep constants between 1e-300 and 1e300", source)


__all__ = ["FUNCTIONS", "CONSTANTS", "RESERVED", "MAX_LENGTH", "MAX_EXPRESSION_DEPTH", "as_sympy", "expression_depth",
           "parse_expression", "validate_identifier"]
