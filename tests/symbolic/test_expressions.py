"""The ast-whitelist expression parser: correct SymPy for good input, fast clear errors for bad."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import symbolic.design.sig  # noqa: F401  (imported up front so that timings do not include it)
from symbolic.errors import ExpressionError, InputError
from symbolic.problem.expressions import MAX_LENGTH, RESERVED, parse_expression, validate_identifier

x1, x2, a, t = sp.symbols("x1 x2 a t", real=True)
NAMES = {"x1": x1, "x2": x2, "a": a, "t": t}
FIELD = "plant.f[1]"
SOURCE = "bad.toml"


def parse(text):
    return parse_expression(text, NAMES, field=FIELD, source=SOURCE)


# SymPy imports some modules lazily on first use (a Float in an Add pulls in
# sympy.tensor); do that once here so that the timing assertions measure parsing.
parse("0.5*x1 + 0.25*x2 + sig(x1, 0.5) + 2**0.5 + sin(1.5)")


# ------------------------------------------------------------------ good input
@pytest.mark.parametrize(
    "text, expected",
    [
        ("a*x1**2", a * x1**2),
        ("x1*x2 - sin(x1)", x1 * x2 - sp.sin(x1)),
        ("2 + sin(x2)", 2 + sp.sin(x2)),
        ("-x1 + +x2", x2 - x1),
        ("x1/x2", x1 / x2),
        ("x1**-2", 1 / x1**2),
        ("(x1**2)**3", x1**6),
        ("abs(x1)**0.5", sp.sqrt(sp.Abs(x1))),
        ("(1 + x1**2)**1.5", (1 + x1**2) ** sp.Rational(3, 2)),
        ("sqrt(1 + x2**2)", sp.sqrt(1 + x2**2)),
        ("atan2(x1, x2) + tanh(x1)*cosh(x2) - sinh(t)", sp.atan2(x1, x2) + sp.tanh(x1) * sp.cosh(x2) - sp.sinh(t)),
        ("exp(-t)*log(2 + x1**2)", sp.exp(-t) * sp.log(2 + x1**2)),
        ("sign(x1)*abs(x2)", sp.sign(x1) * sp.Abs(x2)),
        ("pi*t", sp.pi * t),
        ("atan(x1) + asin(0.5) + acos(0.5) + tan(x2)", sp.atan(x1) + sp.asin(sp.Float(0.5)) + sp.acos(sp.Float(0.5)) + sp.tan(x2)),
        ("x1**2.0", x1**2),
        ("abs(x1)**(1/3)", sp.Abs(x1) ** sp.Rational(1, 3)),
        ("abs(x1)**-(1/2)", 1 / sp.sqrt(sp.Abs(x1))),
        ("2**0.5", sp.sqrt(2)),
        ("7", sp.Integer(7)),
    ],
)
def test_good_expressions_build_the_expected_sympy(text, expected):
    got = parse(text)
    assert sp.simplify(got - expected) == 0


def test_numeric_literals_are_passed_through_as_numbers():
    assert parse_expression(3, {}, field="x") == 3
    assert parse_expression(0.25, {}, field="x") == sp.Float(0.25)


def test_float_exponent_becomes_an_exact_rational():
    expr = parse("abs(x1)**0.6")
    assert expr.exp == sp.Rational(3, 5)


def _python_reference(x1v, x2v, av, tv):
    """The same formulas as `PAIRS`, written in plain Python (an independent implementation)."""
    return [
        av * x1v**2 + x1v * x2v - math.sin(x1v),
        math.exp(-0.5 * tv) * math.cos(x2v) / (2 + math.sin(x1v)),
        math.sqrt(1 + x1v**2) - abs(x2v) ** 0.7,
        math.atan2(x1v, x2v) * math.tanh(av * tv) - x1v**-2,
        math.copysign(abs(x1v) ** 0.6, x1v) + 3 * math.copysign(abs(x2v) ** 1.4, x2v),
    ]


PAIRS = [
    "a*x1**2 + x1*x2 - sin(x1)",
    "exp(-0.5*t)*cos(x2)/(2 + sin(x1))",
    "sqrt(1 + x1**2) - abs(x2)**0.7",
    "atan2(x1, x2)*tanh(a*t) - x1**-2",
    "sig(x1, 0.6) + 3*sig(x2, 1.4)",
]


def test_parsed_expressions_agree_with_plain_python_at_random_points():
    rng = np.random.default_rng(20240601)
    exprs = [parse(s) for s in PAIRS]
    for _ in range(25):
        pt = rng.uniform(-3, 3, size=4)
        pt[0] = pt[0] if abs(pt[0]) > 0.1 else 0.5  # keep away from x1**-2's pole
        subs = dict(zip((x1, x2, a, t), map(float, pt)))
        ref = _python_reference(*pt)
        got = [float(sp.N(e.subs(subs), 17)) for e in exprs]
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_sig_is_real_for_negative_arguments():
    expr = parse("sig(x1, 0.5)")
    assert float(sp.N(expr.subs(x1, -4))) == pytest.approx(-2.0)


# ------------------------------------------------------------------ bad input
ATTACKS = [
    ("().__class__.__base__.__subclasses__()", "attribute access"),
    ("__import__('os').system('echo pwned')", "attribute access"),
    ("__import__('os')", "calling '__import__' is not allowed"),
    ("__builtins__", "unknown name '__builtins__'"),
    ("lambda: 0", "lambda is not allowed"),
    ("[c for c in ()]", "comprehensions are not allowed"),
    ("{c: 1 for c in ()}", "comprehensions are not allowed"),
    ("(c for c in ())", "generator expressions are not allowed"),
    ("x1.real", "attribute access"),
    ("sin.__globals__", "attribute access"),
    ("x1[0]", "indexing"),
    ("f'{x1}'", "f-strings are not allowed"),
    ("'abc'", "strings are not allowed"),
    ("'a'*10**6", "strings are not allowed"),
    ("b'abc'", "bytes are not allowed"),
    ("2**2**2**5", "exponent of \\*\\* must be a number literal"),
    ("9**9**9", "exponent of \\*\\* must be a number literal"),
    ("((9**9)**9)**9", "nested powers multiply"),
    ("((9**9)**9999)**9999", "too large"),
    ("x1**x2", "exponent of \\*\\* must be a number literal"),
    ("x1**1e300", "too large"),
    ("x1 + " * 600 + "1", "characters long"),
    ("-(" * 300 + "x1" + ")" * 300, "nested|complex"),
    ("-" * 1500 + "x1", "syntax nodes"),
    ("exec('import os')", "calling 'exec' is not allowed"),
    ("eval('1')", "calling 'eval' is not allowed"),
    ("getattr(x1, 'real')", "calling 'getattr' is not allowed"),
    ("sin(x=1)", "keyword arguments"),
    ("sin(*[x1])", "starred|lists"),
    ("x1 if x2 else 0", "conditional expressions"),
    ("(y := 2)", "assignment expressions"),
    ("x1 < x2", "comparisons"),
    ("x1 and x2", "'and'/'or'"),
    ("x1 ^ 2", "use \\*\\* for powers"),
    ("x1 // 2", "operator '//'"),
    ("~x1", "operator '~'"),
    ("not x1", "operator 'not'"),
    ("True", "booleans are not allowed"),
    ("1j", "complex numbers"),
    ("None", "None"),
    ("...", "'...'"),
    ("(x1, x2)", "tuples are not allowed"),
    ("import os", "not a valid expression"),
    ("x1 = 2", "not a valid expression"),
    ("foo*x1", "unknown name 'foo'"),
    ("sin", "'sin' is a function"),
    ("sin(x1, x2)", "sin takes 1 argument, got 2"),
    ("(x1)(2)", "'x1' is a name, not a function"),
    ("(x1 + 1)(2)", "only the functions"),
    ("1e999", "not finite"),
    ("1/0", "infinite or undefined"),
    ("123456789012345678901234567890", "more than 18 digits"),
    ("(999999999999999989**16)**4", "outside double precision range"),
    ("1e300*1e300", "outside double precision range"),
    ("x1**(1/0)", "divides by zero"),
    ("x1**(1/3)", "fractional power \\(1/3\\) of 'x1'"),
    ("x1**0.5", "fractional power 0.5 of 'x1'.*sig\\(x1, 0.5\\)"),
    ("sqrt(x1)", "fractional power 0.5 of 'x1'"),
    ("(x1 - 2)**1.5", "not provably >= 0"),
    ("", "empty"),
    ("\x00", "not a valid expression|complex"),
]


@pytest.mark.parametrize("text, reason", ATTACKS, ids=[f"attack{k}" for k in range(len(ATTACKS))])
def test_attacks_are_rejected_quickly_with_the_field_and_a_reason(text, reason):
    start = time.perf_counter()
    with pytest.raises(ExpressionError, match=rf"^bad\.toml: plant\.f\[1\]: .*({reason})") as info:
        parse(text)
    elapsed = time.perf_counter() - start
    # A denial-of-service guard, not a speed goal: unguarded, such inputs take tens of
    # seconds and gigabytes in SymPy (reliability-anchors 2.1); rejected, they take
    # about a millisecond. The bound leaves room for a loaded CI machine.
    assert elapsed < 1.0, f"took {elapsed * 1e3:.1f} ms"
    assert info.value.field == FIELD and info.value.source == SOURCE


def test_no_attack_is_executed(tmp_path):
    marker = tmp_path / "pwned"
    payloads = [
        f"__import__('os').system('touch {marker}')",
        f"().__class__.__base__.__subclasses__()[0].__init__.__globals__['os'].system('touch {marker}')",
        f"open('{marker}', 'w')",
    ]
    for p in payloads:
        with pytest.raises(ExpressionError):
            parse(p)
    assert not marker.exists()


def test_unknown_name_lists_known_names_and_suggests_the_closest():
    with pytest.raises(ExpressionError, match=r"unknown name 'x3'; known: a, t, x1, x2, pi \(did you mean 'x[12]'\?\)"):
        parse("x3 + 1")


def test_only_declared_names_are_known():
    # `t` is not implicitly available: a reference may use t, a plant term may not unless declared.
    with pytest.raises(ExpressionError, match="unknown name 't'"):
        parse_expression("sin(t)", {"x1": x1}, field="plant.f[0]")


def test_non_string_input_is_rejected():
    for value in (True, None, [1], {"a": 1}, b"x1"):
        with pytest.raises(ExpressionError, match="plant.f\\[1\\]: expected an expression string"):
            parse(value)


def test_length_limit_is_checked_before_parsing():
    text = "1" * (MAX_LENGTH + 1)
    with pytest.raises(ExpressionError, match="characters long"):
        parse(text)


# ------------------------------------------------------------------ fuzzing
_ALPHABET = st.sampled_from(list("x12at()+-*/.,_[]'\"{}:=<> e9") + ["**", "sin(", "sig(", "__", "lambda", "abs(", "1e400"])


@settings(derandomize=True, max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.lists(_ALPHABET, max_size=40).map("".join), st.text(max_size=80)))
def test_random_strings_raise_only_expression_errors_and_are_fast(text):
    start = time.perf_counter()
    try:
        result = parse(text)
    except ExpressionError as exc:
        assert exc.field == FIELD
    else:
        assert isinstance(result, sp.Expr)
        assert result.free_symbols <= set(NAMES.values())
    assert time.perf_counter() - start < 1.0  # hang guard (see the attack test), not a speed goal


# ------------------------------------------------------------------ identifiers
@pytest.mark.parametrize("name", ["x1", "theta", "q_dot", "A", "k" + "z" * 31])
def test_valid_identifiers_pass(name):
    assert validate_identifier(name, "plant.states[0]") == name


@pytest.mark.parametrize(
    "name, reason",
    [
        ("1x", "not a valid name"),
        ("_x", "not a valid name"),
        ("x-1", "not a valid name"),
        ("x y", "not a valid name"),
        ("k" + "z" * 32, "not a valid name"),
        ("", "not a valid name"),
        ("lambda", "Python keyword"),
        ("match", "Python keyword"),
        ("x__", "may not start or end with '__'"),
        ("sin", "reserved"),
        ("sig", "reserved"),
        ("pi", "reserved"),
        ("t", "reserved"),
        (3, "expected a name"),
        (None, "expected a name"),
    ],
)
def test_invalid_identifiers_are_rejected(name, reason):
    with pytest.raises(InputError, match=rf"^bad\.toml: plant\.states\[0\]: .*{reason}"):
        validate_identifier(name, "plant.states[0]", SOURCE)


def test_identifiers_must_be_unique():
    with pytest.raises(InputError, match="declared twice"):
        validate_identifier("x1", "plant.parameters.x1", SOURCE, taken={"x1", "x2"})


def test_only_the_expression_language_is_reserved():
    """SymPy's names (I, E, S, N, O, Q) are the user's: the parser never consults SymPy."""
    from symbolic.problem.expressions import CONSTANTS, FUNCTIONS

    assert RESERVED == {"t", *FUNCTIONS, *CONSTANTS}
    x = {n: sp.Symbol(n, real=True) for n in ("I", "E", "S", "N", "O", "Q")}
    assert parse_expression("I*E + S - N/O + Q", x, field="f[0]") == x["I"] * x["E"] + x["S"] - x["N"] / x["O"] + x["Q"]


@pytest.mark.parametrize("text, reason", [
    ("log(-1)", "complex value"),
    ("acos(2)", "not a finite real number"),
    ("asin(3)*x1", "not a finite real number"),
    ("exp(exp(exp(1000)))", "cannot be evaluated"),
])
def test_constants_must_be_real_and_finite(text, reason):
    x1 = sp.Symbol("x1", real=True)
    with pytest.raises(ExpressionError, match=rf"plant\.f\[0\]: .*{reason}"):
        parse_expression(text, {"x1": x1}, field="plant.f[0]")


def test_real_constants_still_parse():
    x1 = sp.Symbol("x1", real=True)
    expr = parse_expression("x1 + log(2) + asin(0.5)", {"x1": x1}, field="f")
    assert float(expr.subs(x1, 0)) == pytest.approx(math.log(2) + math.asin(0.5))
