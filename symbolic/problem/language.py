"""The expression language of problem files: its functions, constants, reserved names and limits.

`symbolic.problem.expressions` parses with these tables; `symbolic.problem.expression_tree`
builds SymPy objects from the checked syntax tree. Nothing here is executed.
"""
from __future__ import annotations

import ast
import difflib
import math
import re
from typing import Callable, Optional

import sympy as sp

from ..errors import ExpressionError


#: Longest accepted expression, in characters (checked before parsing).
MAX_LENGTH = 2000
#: Most syntax-tree nodes in one expression.
MAX_NODES = 500
#: Deepest nesting of the syntax tree (a sum of 200 terms is 200 deep).
MAX_DEPTH = 200
#: Deepest nesting of the SymPy expression built from it (a flat sum is 2 deep, ``sin(sin(x))``
#: 3). SymPy differentiates recursively, about seven Python frames per level, so past
#: about 140 levels the derivation hits Python's recursion limit; at 100 derive, check and
#: simulate of a second-order chain run in seconds (tests/symbolic/test_hardening.py).
MAX_EXPRESSION_DEPTH = 100
#: Largest exponent magnitude of one ``**``.
MAX_EXPONENT = 64
#: Largest product of nested exponents, e.g. ``(x**4)**8`` has 32.
MAX_EXPONENT_PRODUCT = 64
#: Longest integer literal, in digits (write larger numbers as floats, ``1e20``).
MAX_INT_DIGITS = 18
#: Largest numerator or denominator of an exact number after evaluation (about 1e300).
MAX_NUMBER_BITS = 1000


def _sig(x: sp.Expr, a: sp.Expr) -> sp.Expr:
    # Imported lazily: `symbolic.design.sig` is a separate module with its own job, and
    # the parser must stay usable (for every other function) without it.
    from ..design.sig import sig

    return sig(x, a)


#: Function table: name -> (arity, SymPy constructor).
FUNCTIONS: dict[str, tuple[int, Callable[..., sp.Expr]]] = {
    "sin": (1, sp.sin),
    "cos": (1, sp.cos),
    "tan": (1, sp.tan),
    "exp": (1, sp.exp),
    "log": (1, sp.log),
    "sqrt": (1, sp.sqrt),
    "tanh": (1, sp.tanh),
    "sinh": (1, sp.sinh),
    "cosh": (1, sp.cosh),
    "atan": (1, sp.atan),
    "asin": (1, sp.asin),
    "acos": (1, sp.acos),
    "atan2": (2, sp.atan2),
    "abs": (1, sp.Abs),
    "sign": (1, sp.sign),
    "sig": (2, _sig),
}

#: Built-in constants usable in every expression.
CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi}

#: Names a user may not declare: those the expression language itself defines (the
#: time ``t``, the constants and the functions). SymPy's own names (``I``, ``E``, ``S``,
#: ``N``, ``O``, ``Q``, ...) are not reserved: the parser never consults SymPy, so a
#: parameter ``I`` (an inertia) or ``E`` (a modulus) is just a symbol. Internal symbols
#: (the estimate ``Dhat``, reference derivatives) are given fresh names instead.
RESERVED = frozenset({"t"} | set(FUNCTIONS) | set(CONSTANTS))

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}

#: Why a node type is rejected, in the user's words.
_REFUSED = {
    ast.Attribute: "attribute access (a.b) is not allowed",
    ast.Subscript: "indexing and slicing (a[i]) are not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "generator expressions are not allowed",
    ast.JoinedStr: "f-strings are not allowed",
    ast.FormattedValue: "f-strings are not allowed",
    ast.Compare: "comparisons are not allowed",
    ast.BoolOp: "'and'/'or' are not allowed",
    ast.IfExp: "conditional expressions (a if c else b) are not allowed",
    ast.NamedExpr: "assignment expressions (:=) are not allowed",
    ast.Starred: "starred arguments are not allowed",
    ast.Tuple: "tuples are not allowed (one expression per field)",
    ast.List: "lists are not allowed inside an expression",
    ast.Set: "sets are not allowed",
    ast.Dict: "dicts are not allowed",
    ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed",
    ast.YieldFrom: "yield is not allowed",
    ast.Slice: "slices are not allowed",
}

ALLOWED_SUMMARY = (
    "allowed: numbers, declared names, pi, + - * / ** and the functions " + ", ".join(FUNCTIONS)
)


def _hint(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _number(value: object, field: str, source: Optional[str]) -> sp.Expr:
    """A finite `int` or `float` as a SymPy number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExpressionError(field, f"{type(value).__name__} literals are not allowed; {ALLOWED_SUMMARY}", source)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ExpressionError(field, f"number {value!r} is not finite; only finite numbers are allowed", source)
        return sp.Float(value)
    if abs(value) >= 10**MAX_INT_DIGITS:
        raise ExpressionError(field, f"integer literal has more than {MAX_INT_DIGITS} digits; write it as a float, e.g. 1e20", source)
    return sp.Integer(value)


__all__ = ["FUNCTIONS", "CONSTANTS", "RESERVED", "ALLOWED_SUMMARY", "MAX_LENGTH", "MAX_NODES", "MAX_DEPTH",
           "MAX_EXPRESSION_DEPTH", "MAX_EXPONENT", "MAX_EXPONENT_PRODUCT", "MAX_INT_DIGITS", "MAX_NUMBER_BITS"]
