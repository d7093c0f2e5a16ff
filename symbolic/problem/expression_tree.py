"""SymPy objects from a whitelisted syntax tree: the walk behind `symbolic.problem.expressions.parse_expression`.

Every node is checked against the language of `symbolic.problem.language` and built
directly from SymPy constructors (never `sympify`); exponents are literal and bounded.
"""
from __future__ import annotations

import ast
import math
from typing import Mapping, Optional

import sympy as sp

from ..errors import ExpressionError
from .language import (
    _BINOPS,
    _REFUSED,
    ALLOWED_SUMMARY,
    CONSTANTS,
    FUNCTIONS,
    MAX_DEPTH,
    MAX_EXPONENT,
    MAX_EXPONENT_PRODUCT,
    MAX_INT_DIGITS,
    _hint,
    _number,
)


class _Builder:
    """Recursive walk over the whitelisted tree, building SymPy objects directly.

    `build` returns ``(expr, weight)``, where *weight* is the product of the
    exponents nested in the subtree; it bounds how large ``**`` chains can grow.
    """

    def __init__(self, names: Mapping[str, sp.Expr], field: str, source: Optional[str]):
        self.names = names
        self.field = field
        self.source = source

    def fail(self, message: str) -> ExpressionError:
        return ExpressionError(self.field, message, self.source)

    def build(self, node: ast.AST, depth: int) -> tuple[sp.Expr, int]:
        if depth > MAX_DEPTH:
            raise self.fail(f"expression is nested more than {MAX_DEPTH} levels deep")
        if isinstance(node, ast.Constant):
            return _number(node.value, self.field, self.source) if type(node.value) in (int, float) else self._bad_constant(node.value), 1
        if isinstance(node, ast.Name):
            return self._name(node.id), 1
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                val, w = self.build(node.operand, depth + 1)
                return sp.Mul(sp.S.NegativeOne, val), w
            if isinstance(node.op, ast.UAdd):
                return self.build(node.operand, depth + 1)
            raise self.fail(f"operator '{_op_text(node.op)}' is not allowed; {ALLOWED_SUMMARY}")
        if isinstance(node, ast.BinOp):
            return self._binop(node, depth)
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        reason = _REFUSED.get(type(node), f"{type(node).__name__} is not allowed")
        raise self.fail(f"{reason}; {ALLOWED_SUMMARY}")

    def _bad_constant(self, value: object) -> sp.Expr:
        kind = {str: "strings", bytes: "bytes", bool: "booleans", complex: "complex numbers"}.get(type(value))
        if value is None:
            kind = "None"
        elif value is Ellipsis:
            kind = "'...'"
        raise self.fail(f"{kind or type(value).__name__} are not allowed; {ALLOWED_SUMMARY}")

    def _name(self, name: str) -> sp.Expr:
        if name in self.names:
            return self.names[name]
        if name in FUNCTIONS:
            raise self.fail(f"'{name}' is a function; call it, e.g. {name}(x)")
        known = sorted(k for k in self.names if k not in CONSTANTS)
        shown = name if len(name) <= 40 else name[:40] + "..."
        raise self.fail(f"unknown name '{shown}'; known: {', '.join(known + sorted(CONSTANTS))}{_hint(name, self.names)}")

    def _binop(self, node: ast.BinOp, depth: int) -> tuple[sp.Expr, int]:
        if type(node.op) not in _BINOPS:
            extra = " (use ** for powers)" if isinstance(node.op, ast.BitXor) else ""
            raise self.fail(f"operator '{_op_text(node.op)}' is not allowed{extra}; {ALLOWED_SUMMARY}")
        if isinstance(node.op, ast.Pow):
            return self._pow(node, depth)
        left, wl = self.build(node.left, depth + 1)
        right, wr = self.build(node.right, depth + 1)
        if isinstance(node.op, ast.Add):
            out = sp.Add(left, right)
        elif isinstance(node.op, ast.Sub):
            out = sp.Add(left, sp.Mul(sp.S.NegativeOne, right))
        elif isinstance(node.op, ast.Mult):
            out = sp.Mul(left, right)
        else:
            out = sp.Mul(left, sp.Pow(right, sp.S.NegativeOne))
        return out, max(wl, wr)

    def _exponent(self, node: ast.AST) -> sp.Rational:
        """The literal exponent of ``**`` as an exact Rational, or an error."""
        sign = 1
        while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            sign = -sign if isinstance(node.op, ast.USub) else sign
            node = node.operand
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            # A ratio of literals, x**(1/3), is an exact rational exponent.
            num, den = self._literal(node.left), self._literal(node.right)
            if den == 0:
                raise self.fail("the exponent divides by zero")
            value = num / den
        else:
            value = self._literal(node)
        if abs(value) > MAX_EXPONENT:
            raise self.fail(f"exponent {float(value)!r} is too large; |exponent| <= {MAX_EXPONENT} is allowed")
        return sign * value

    def _literal(self, node: ast.AST) -> sp.Rational:
        """A (signed) number literal of an exponent as an exact Rational."""
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            inner = self._literal(node.operand)
            return -inner if isinstance(node.op, ast.USub) else inner
        if not (isinstance(node, ast.Constant) and type(node.value) in (int, float)):
            raise self.fail(
                "the exponent of ** must be a number literal such as 2, -1, 0.5 or (1/3) "
                "(no names or expressions in exponents; nested powers need parentheses: (x**2)**3)"
            )
        value = node.value
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(f"exponent {value!r} is not finite")
        if abs(value) > 10**MAX_INT_DIGITS:
            raise self.fail(f"exponent {value!r} is too large; |exponent| <= {MAX_EXPONENT} is allowed")
        # repr gives the shortest decimal that round-trips, so 0.6 becomes 3/5 exactly.
        return sp.Integer(value) if isinstance(value, int) else sp.Rational(repr(value))

    def _pow(self, node: ast.BinOp, depth: int) -> tuple[sp.Expr, int]:
        p = self._exponent(node.right)
        base, wb = self.build(node.left, depth + 1)
        weight = wb * max(1, math.ceil(abs(p)))
        if weight > MAX_EXPONENT_PRODUCT:
            raise self.fail(f"nested powers multiply to an exponent above {MAX_EXPONENT_PRODUCT}; this could explode")
        if base.is_Number and base != 0 and abs(p) * _log10_magnitude(base) > 300:
            # Checked before SymPy evaluates: a fractional power of a huge integer
            # makes it search for perfect powers, which is slow.
            raise self.fail("a constant in the expression is outside double precision range; keep constants between 1e-300 and 1e300")
        return self._checked_pow(base, p), weight

    def _checked_pow(self, base: sp.Expr, p: sp.Rational) -> sp.Expr:
        if not p.is_integer and base.is_nonnegative is not True:
            a = _exponent_text(p)
            raise self.fail(
                f"fractional power {a} of '{base}', which is not provably >= 0, would be complex for negative "
                f"values; write sig({base}, {a}) for |x|^a*sign(x), or abs({base})**{a}"
            )
        if base.is_Rational and not p.is_integer and max(abs(base.p).bit_length(), base.q.bit_length()) > 20:
            # SymPy looks for perfect powers in a large exact base (slow); a float is exact enough.
            base = sp.Float(base)
        return sp.Pow(base, p)

    def _call(self, node: ast.Call, depth: int) -> tuple[sp.Expr, int]:
        if not isinstance(node.func, ast.Name):
            if isinstance(node.func, ast.Attribute):
                raise self.fail(f"attribute access (a.b) is not allowed; {ALLOWED_SUMMARY}")
            raise self.fail(f"only the functions {', '.join(FUNCTIONS)} may be called")
        name = node.func.id
        if name in self.names:
            raise self.fail(f"'{name}' is a name, not a function; write {name}*(...) for a product")
        if name not in FUNCTIONS:
            raise self.fail(f"calling '{name[:40]}' is not allowed; allowed functions: {', '.join(FUNCTIONS)}{_hint(name, FUNCTIONS)}")
        if node.keywords:
            raise self.fail(f"keyword arguments are not allowed in {name}(...); pass arguments by position")
        arity, make = FUNCTIONS[name]
        if len(node.args) != arity:
            raise self.fail(f"{name} takes {arity} argument{'s' if arity > 1 else ''}, got {len(node.args)}")
        built = [self.build(a, depth + 1) for a in node.args]
        args = [b[0] for b in built]
        weight = max(b[1] for b in built)
        if name == "sqrt":
            return self._checked_pow(args[0], sp.Rational(1, 2)), weight
        if name == "sig":
            try:
                return make(*args), weight
            except ImportError:
                raise self.fail("sig(x, a) is not available in this installation (symbolic.design.sig is missing)") from None
        return make(*args), weight


def _exponent_text(p: sp.Rational) -> str:
    """``0.5`` for 1/2, ``(1/3)`` for 1/3: how a user would write the exponent."""
    short = repr(float(p))
    return short if sp.Rational(short) == p else f"({p})"


def _log10_magnitude(number: sp.Number) -> float:
    """``|log10 |number||``, cheaply (from bit lengths for exact numbers)."""
    if isinstance(number, sp.Rational):
        return abs(abs(number.p).bit_length() - number.q.bit_length()) * math.log10(2)
    return abs(math.log10(abs(float(number))))


def _op_text(op: ast.AST) -> str:
    return {
        ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitXor: "^", ast.BitOr: "|", ast.BitAnd: "&",
        ast.LShift: "<<", ast.RShift: ">>", ast.Not: "not", ast.Invert: "~",
    }.get(type(op), type(op).__name__)


__all__: list = []
