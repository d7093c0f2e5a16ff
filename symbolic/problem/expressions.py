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
import difflib
import keyword
import math
import re
from typing import Callable, Mapping, Optional

import sympy as sp

from ..errors import ExpressionError, InputError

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


__all__ = ["FUNCTIONS", "CONSTANTS", "RESERVED", "MAX_LENGTH", "MAX_EXPRESSION_DEPTH", "as_sympy", "expression_depth",
           "parse_expression", "validate_identifier"]
