"""Memoised SymPy -> CasADi SX conversion by walking the expression tree.

No string round trip, no ``lambdify``, no ``eval``: every SymPy node type that may
appear in a plant or a derived law is mapped to one CasADi operation, and any other
node raises `ConversionError`. Each node is converted once per *guard context*
(a dict keyed by the node), so subtrees shared in SymPy stay shared in the SX graph
and CasADi's code generator emits them once.

Two numerical hazards are handled here on purpose:

* Fractional powers. ``b**p`` with non-integer ``p`` is converted only when SymPy
  proves ``b >= 0``; ``sig``/``abspow`` (`symbolic.design.sig`) carry their own ``|x|``.
  A fractional power of a possibly negative number is an error, never a NaN.
* Unselected ``Piecewise`` branches. SX ``if_else`` evaluates both branches
  (casadi#1805), and the branch of ``|e| >= varpi`` of a patched law contains
  ``|e|**(gamma - 1)``, which is infinite at ``e = 0``. Inside a branch, the base of
  every singular operation (negative power, ``log``) is replaced by
  ``if_else(selected, base, 1)`` (the "double where" trick), so the unselected branch
  is finite and so are its AD derivatives; the selected branch is unchanged.
"""
from __future__ import annotations

import sys
from typing import Callable, Iterable, Mapping, Optional, Sequence, Union

import casadi as ca
import sympy as sp

from ..errors import InputError

Number = Union[int, float]


class ConversionError(InputError):
    """An expression contains something with no safe CasADi counterpart.

    ``field`` names the converted quantity (e.g. ``"alpha_2"`` or ``"plant.f[1]"``).
    """


# One-argument SymPy functions and their CasADi counterparts.
_UNARY: dict = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.exp: ca.exp,
    sp.tanh: ca.tanh,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.atan: ca.atan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
}

_RELATIONAL: dict = {
    sp.StrictLessThan: lambda a, b: a < b,
    sp.LessThan: lambda a, b: a <= b,
    sp.StrictGreaterThan: lambda a, b: a > b,
    sp.GreaterThan: lambda a, b: a >= b,
    sp.Equality: lambda a, b: a == b,
    sp.Unequality: lambda a, b: a != b,
}


def _sig_classes() -> tuple:
    """Return ``(sig, abspow, PatchedSig)`` from `symbolic.design.sig` and `symbolic.design.patch`.

    Imported lazily so that this module does not depend on the load order.
    """
    from ..design.patch import PatchedSig
    from ..design.sig import abspow, sig

    return sig, abspow, PatchedSig


def _falling(a: float, d: int) -> float:
    out = 1.0
    for j in range(d):
        out *= a - j
    return out


def _is_integer_valued(value: sp.Expr) -> bool:
    return bool(value.is_Integer) or (value.is_Float and float(value).is_integer())


class SympyToCasadi:
    """Convert SymPy expressions to CasADi SX, sharing converted subtrees.

    Parameters
    ----------
    symbols : mapping of sympy.Symbol to casadi.SX or float
        What each free symbol becomes: an SX element (a state, ``t``) or a number
        (a nominal parameter value).
    field : str
        Name of the converted quantity, used in error messages.
    deferred : mapping of sympy.Symbol to sympy.Expr, optional
        Definitions converted on first use (the replacements of `sympy.cse`). They are
        converted inside the guard context of their use, so hoisting a subexpression
        out of a ``Piecewise`` branch never exposes it unguarded.

    Examples
    --------
    >>> import casadi as ca, sympy as sp
    >>> x = sp.Symbol("x"); X = ca.SX.sym("x")
    >>> conv = SympyToCasadi({x: X})
    >>> str(conv(sp.sin(x) ** 2))
    'sq(sin(x))'
    """

    def __init__(
        self,
        symbols: Mapping[sp.Symbol, Union[ca.SX, Number]],
        field: str = "expression",
        deferred: Optional[Mapping[sp.Symbol, sp.Expr]] = None,
    ) -> None:
        self._symbols = dict(symbols)
        self._deferred = dict(deferred or {})
        self.field = field
        # (node, guard id) -> SX; guards are kept alive in _guards so ids stay unique.
        self._memo: dict = {}
        self._guards: list = [None]
        self._sig, self._abspow, self._patched = _sig_classes()

    # ------------------------------------------------------------------ public API
    def __call__(self, expr: Union[sp.Basic, Number], field: Optional[str] = None) -> ca.SX:
        """Convert one expression; ``field`` overrides the name used in errors.

        Parameters
        ----------
        expr : sympy.Basic or int or float
            The expression; a Python number becomes a constant SX.
        field : str, optional
            New name for error messages. It replaces `field` for this and all
            later calls of this converter.

        Returns
        -------
        casadi.SX
            A 1x1 SX.

        Raises
        ------
        ConversionError
            For a non-SymPy argument, a node with no safe CasADi counterpart
            (e.g. a fractional power of a possibly negative base), or a tree nested
            too deeply.
        """
        if field is not None:
            self.field = field
        if isinstance(expr, (int, float)) and not isinstance(expr, bool):
            return ca.SX(float(expr))
        if not isinstance(expr, sp.Basic):
            raise ConversionError(self.field, f"expected a SymPy expression, got {type(expr).__name__}")
        # Deep trees from high-order derivations exceed Python's default limit of 1000.
        old = sys.getrecursionlimit()
        sys.setrecursionlimit(max(old, 10000))
        try:
            return self._convert(expr, 0)
        except RecursionError:
            raise ConversionError(self.field, "expression is nested too deeply to convert") from None
        finally:
            sys.setrecursionlimit(old)

    def many(self, exprs: Iterable[sp.Basic]) -> ca.SX:
        """Convert a sequence of expressions into one column SX (shared memo).

        Parameters
        ----------
        exprs : iterable of sympy.Basic
            The expressions, in output order.

        Returns
        -------
        casadi.SX
            A column with one entry per expression (``0x1`` when empty).

        Raises
        ------
        ConversionError
            As for a single call.
        """
        items = [self(e) for e in exprs]
        return ca.vertcat(*items) if items else ca.SX(0, 1)

    @property
    def cache_size(self) -> int:
        """Number of converted (node, guard) pairs; a measure of sharing."""
        return len(self._memo)

    # ------------------------------------------------------------------ internals
    def _fail(self, node: sp.Basic, why: str) -> ConversionError:
        text = str(node)
        if len(text) > 120:
            text = text[:117] + "..."
        return ConversionError(self.field, f"cannot convert `{text}` to CasADi: {why}")

    def _push_guard(self, parent: int, cond: ca.SX) -> int:
        """Register ``parent AND cond`` as a new guard context and return its id."""
        prev = self._guards[parent]
        self._guards.append(cond if prev is None else ca.logic_and(prev, cond))
        return len(self._guards) - 1

    def _safe(self, value: ca.SX, guard: int, fallback: float = 1.0) -> ca.SX:
        """The base of a singular operation: ``value`` where selected, else ``fallback``."""
        cond = self._guards[guard]
        return value if cond is None else ca.if_else(cond, value, fallback)

    def _convert(self, node: sp.Basic, guard: int) -> ca.SX:
        key = (node, guard)
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        out = self._dispatch(node, guard)
        self._memo[key] = out
        return out

    def _number(self, node: sp.Basic) -> ca.SX:
        try:
            value = float(node)
        except (TypeError, OverflowError) as exc:
            raise self._fail(node, f"not a finite real number ({exc})") from None
        if value != value or value in (float("inf"), float("-inf")):
            raise self._fail(node, "not a finite real number")
        return ca.SX(value)

    def _dispatch(self, node: sp.Basic, guard: int) -> ca.SX:  # noqa: C901 - one branch per node type
        conv = self._convert
        if node.is_Symbol:
            if node in self._symbols:
                value = self._symbols[node]
                return ca.SX(float(value)) if isinstance(value, (int, float)) else value
            if node in self._deferred:
                return conv(self._deferred[node], guard)
            raise self._fail(node, f"unknown symbol {node}; known: {', '.join(sorted(map(str, self._symbols))) or 'none'}")
        if node is sp.S.true or node is sp.true:
            return ca.SX(1.0)
        if node is sp.S.false or node is sp.false:
            return ca.SX(0.0)
        if node.is_Number or isinstance(node, sp.NumberSymbol):
            if node.is_real is False or node in (sp.oo, -sp.oo, sp.zoo, sp.nan):
                raise self._fail(node, "not a finite real number")
            return self._number(node)
        if node.is_Add:
            terms = [conv(a, guard) for a in node.args]
            return _fold(terms, lambda a, b: a + b)
        if node.is_Mul:
            return self._mul(node, guard)
        if node.is_Pow:
            return self._pow(node.base, node.exp, guard, node)
        func = node.func
        if func in _UNARY:
            return _UNARY[func](conv(node.args[0], guard))
        if func is sp.log:
            if len(node.args) != 1:
                raise self._fail(node, "log with a base; write log(x)/log(b)")
            return ca.log(self._safe(conv(node.args[0], guard), guard))
        if func is sp.atan2:
            return ca.atan2(conv(node.args[0], guard), conv(node.args[1], guard))
        if func is sp.Min:
            return _fold([conv(a, guard) for a in node.args], ca.fmin)
        if func is sp.Max:
            return _fold([conv(a, guard) for a in node.args], ca.fmax)
        if func is sp.Piecewise:
            return self._piecewise(node, guard)
        if func in _RELATIONAL:
            return _RELATIONAL[func](conv(node.args[0], guard), conv(node.args[1], guard))
        if func is sp.And:
            return _fold([conv(a, guard) for a in node.args], ca.logic_and)
        if func is sp.Or:
            return _fold([conv(a, guard) for a in node.args], ca.logic_or)
        if func is sp.Not:
            return ca.logic_not(conv(node.args[0], guard))
        if self._sig is not None and func is self._sig:
            x, a = node.args
            return ca.sign(conv(x, guard)) * self._abspow_of(x, a, guard, node)
        if self._abspow is not None and func is self._abspow:
            x, b = node.args
            return self._abspow_of(x, b, guard, node)
        if self._patched is not None and func is self._patched:
            return self._patched_sig(node, guard)
        if isinstance(node, (sp.Derivative, sp.Integral)) or func.__name__ in ("DiracDelta", "Heaviside"):
            raise self._fail(node, f"{func.__name__} has no numeric counterpart (a derivative rule is missing)")
        raise self._fail(node, f"unsupported operation {func.__name__}")

    def _mul(self, node: sp.Mul, guard: int) -> ca.SX:
        # Gather negative integer powers into one division: x*y/z**2 rather than x*y*z**-2.
        num, den = [], []
        for factor in node.args:
            if factor.is_Pow and factor.exp.is_Integer and factor.exp < 0:
                den.append(self._pow(factor.base, -factor.exp, guard, factor))
            else:
                num.append(self._convert(factor, guard))
        top = _fold(num, lambda a, b: a * b) if num else ca.SX(1.0)
        if not den:
            return top
        return top / self._safe(_fold(den, lambda a, b: a * b), guard)

    def _pow(self, base: sp.Expr, exp: sp.Expr, guard: int, node: sp.Basic) -> ca.SX:
        if exp.is_Integer or (exp.is_Float and float(exp).is_integer()):
            k = int(exp)
            if abs(k) > 64:
                raise self._fail(node, f"integer exponent {k} is larger than 64 in magnitude")
            b = self._convert(base, guard)
            if k == 0:
                return ca.SX(1.0)
            if k < 0:
                return 1.0 / self._safe(_intpow(b, -k), guard)
            return _intpow(b, k)
        if base.is_nonnegative is not True:
            raise self._fail(
                node,
                f"fractional power {exp} of `{base}`, which is not provably nonnegative; "
                "use sig(x, a) for |x|^a sgn(x) or abspow(x, b) for |x|^b",
            )
        return self._real_pow(self._convert(base, guard), exp, guard, node)

    def _abspow_of(self, x: sp.Expr, b: sp.Expr, guard: int, node: sp.Basic) -> ca.SX:
        """``|x|**b`` for ``sig``/``abspow``: the base is nonnegative by construction."""
        return self._real_pow(ca.fabs(self._convert(x, guard)), b, guard, node)

    def _real_pow(self, base: ca.SX, exp: sp.Expr, guard: int, node: sp.Basic) -> ca.SX:
        """``base**exp`` for a nonnegative ``base``."""
        if exp.is_Number:
            p = float(exp)
            if p == 0.5:
                return ca.sqrt(base)
            if p > 0:
                if p.is_integer():
                    return _intpow(base, int(p))
                return ca.constpow(base, p)
            # Negative exponent: infinite at base = 0; guard it in unselected branches.
            return ca.constpow(self._safe(base, guard), p)
        if exp.free_symbols:
            # A symbolic exponent (a parameter): ca.power handles it; base >= 0 already.
            return ca.power(self._safe(base, guard), self._convert(exp, guard))
        raise self._fail(node, f"exponent {exp} is not a real number")

    def _patched_sig(self, node: sp.Basic, guard: int) -> ca.SX:
        """``PatchedSig(x, a, w, m, d)``: d-th derivative of the C^m patch of ``sig(x, a)``.

        Inside ``|x| < w`` the odd polynomial ``sum_j c_j x^(2j+1)`` (coefficients
        from `symbolic.design.patch.patch_coefficients`), differentiated ``d`` times; outside,
        ``a(a-1)..(a-d+1)`` times ``sig`` (d even) or ``abspow`` (d odd) of exponent
        ``a - d``, evaluated at ``x`` moved to ``w`` when unselected, so that it is
        finite, with finite derivatives, at ``x = 0``.
        """
        from ..design.patch import patch_coefficients

        xe, a, w, m, d = node.args
        if not (a.is_Number and w.is_Number):
            raise self._fail(node, "the exponent and the width of a patch must be numbers")
        a_f, w_f, d_i = float(a), float(w), int(d)
        X = self._convert(xe, guard)
        inside = ca.fabs(X) < w_f
        inner = ca.SX(0.0)
        for j, cj in enumerate(patch_coefficients(a, w, int(m))):
            power = 2 * j + 1
            if power >= d_i:
                inner = inner + float(cj) * _falling(power, d_i) * _intpow_or_one(X, power - d_i)
        x_out = ca.if_else(inside, w_f, X)
        mag = ca.constpow(ca.fabs(x_out), a_f - d_i)
        outer = _falling(a_f, d_i) * (ca.sign(x_out) * mag if d_i % 2 == 0 else mag)
        return ca.if_else(inside, inner, outer)

    def _piecewise(self, node: sp.Piecewise, guard: int) -> ca.SX:
        pieces = []
        taken: Optional[ca.SX] = None  # "an earlier condition held"
        for expr, cond in node.args:
            c = self._convert(cond, guard)
            if cond is sp.true:
                selected = ca.logic_not(taken) if taken is not None else None
            else:
                selected = c if taken is None else ca.logic_and(ca.logic_not(taken), c)
            if selected is None:  # Piecewise((e, True)): no branching at all
                pieces.append((c, self._convert(expr, guard)))
                break
            branch_guard = self._push_guard(guard, selected)
            pieces.append((c, self._convert(expr, branch_guard)))
            taken = c if taken is None else ca.logic_or(taken, c)
            if cond is sp.true:
                break
        else:
            raise self._fail(node, "Piecewise without a final `True` branch is undefined somewhere")
        out = pieces[-1][1]
        for c, value in reversed(pieces[:-1]):
            out = ca.if_else(c, value, out)
        return out


def _fold(items: Sequence[ca.SX], op: Callable[[ca.SX, ca.SX], ca.SX]) -> ca.SX:
    """Balanced fold of a non-empty list: shallower graphs than a left fold."""
    items = list(items)
    while len(items) > 1:
        items = [op(items[i], items[i + 1]) if i + 1 < len(items) else items[i] for i in range(0, len(items), 2)]
    return items[0]


def _intpow(b: ca.SX, k: int) -> ca.SX:
    """``b**k`` for an integer ``k >= 1``, exact for negative ``b`` (no log/exp)."""
    # SX ``**`` with a Python int expands to products and ``sq`` (x**3 -> x*sq(x)),
    # which is exact for x < 0 and never goes through log/exp.
    return b if k == 1 else b ** k


def _intpow_or_one(b: ca.SX, k: int) -> ca.SX:
    return ca.SX(1.0) if k == 0 else _intpow(b, k)


def convert(
    exprs: Union[sp.Basic, Sequence[sp.Basic]],
    symbols: Mapping[sp.Symbol, Union[ca.SX, Number]],
    field: str = "expression",
) -> ca.SX:
    """Convert one expression or a list of them (one column) with a shared memo.

    Parameters
    ----------
    exprs : sympy.Expr or sequence of sympy.Expr
        One expression (or a Python number), or several.
    symbols : mapping of sympy.Symbol to casadi.SX or float
        What each free symbol becomes, as for `SympyToCasadi`.
    field : str
        Name used in error messages.

    Returns
    -------
    casadi.SX
        1x1 for a single expression, else a column with one entry per expression.

    Raises
    ------
    ConversionError
        For anything without a safe CasADi counterpart.
    """
    conv = SympyToCasadi(symbols, field)
    if isinstance(exprs, sp.Basic) or isinstance(exprs, (int, float)):
        return conv(exprs)
    return conv.many(exprs)


def convert_cse(
    replacements: Sequence[tuple],
    reduced: Sequence[sp.Basic],
    symbols: Mapping[sp.Symbol, Union[ca.SX, Number]],
    field: str = "expression",
) -> ca.SX:
    """Convert the output of `sympy.cse` (``replacements, reduced``) into one column SX.

    The replacement symbols are converted on first use, inside the guard context of
    that use (see the module docstring), and shared afterwards. Each replacement
    symbol is renamed to a `sympy.Dummy` carrying the ``positive``/``nonnegative``
    facts SymPy proves about its definition, so a hoisted ``Abs(e)`` still counts
    as nonnegative under a fractional power.

    Parameters
    ----------
    replacements : sequence of (sympy.Symbol, sympy.Expr)
        The first output of `sympy.cse`, in definition order.
    reduced : sequence of sympy.Basic
        The second output of `sympy.cse`, in output order.
    symbols : mapping of sympy.Symbol to casadi.SX or float
        What each free symbol of the original expressions becomes.
    field : str
        Name used in error messages.

    Returns
    -------
    casadi.SX
        A column with one entry per expression of ``reduced``.

    Raises
    ------
    ConversionError
        If a replacement symbol is also a key of ``symbols``, or an expression
        cannot be converted.
    """
    clash = {sym for sym, _ in replacements} & set(symbols)
    if clash:
        raise ConversionError(field, f"cse symbols clash with inputs: {', '.join(sorted(map(str, clash)))}")
    # cse's x0, x1, ... carry no assumptions, so `Abs(e)**-0.4` hoisted as `x0**-0.4`
    # would look like a fractional power of a possibly negative number. Rename each
    # to a Dummy that inherits the sign facts SymPy can prove about its definition.
    rename: dict = {}
    deferred: dict = {}
    for sym, expr in replacements:
        expr = expr.xreplace(rename)
        facts = {k: True for k in ("positive", "nonnegative") if getattr(expr, f"is_{k}") is True}
        new = sp.Dummy(str(sym), **facts) if facts else sym
        rename[sym] = new
        deferred[new] = expr
    conv = SympyToCasadi(symbols, field, deferred=deferred)
    return conv.many([e.xreplace(rename) for e in reduced])


__all__ = ["ConversionError", "SympyToCasadi", "convert", "convert_cse"]
