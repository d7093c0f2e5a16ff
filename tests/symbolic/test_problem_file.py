"""TOML problem files: the example loads to the expected plant; bad input is named and refused."""
from __future__ import annotations

import dataclasses
import math
import os
import sys
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from symbolic.errors import InputError
from symbolic.problem.plant import TIME
from symbolic.problem.file import builtin_problems, dump_problem, load_problem, loads_problem, write_problem
from symbolic.problem.settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
EXAMPLE_TEXT = (ROOT / "examples" / "example.toml").read_text()


def variant(*edits: tuple[str, str]) -> str:
    """The example file with text replacements (each `old` must occur)."""
    text = EXAMPLE_TEXT
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def zero(expr) -> bool:
    return sp.simplify(sp.sympify(expr)) == 0


# ------------------------------------------------------------------ the example
def test_example_loads_to_the_expected_plant():
    p = load_problem(ROOT / "examples" / "example.toml")
    x1, x2, x3, u, a = (sp.Symbol(s, real=True) for s in ("x1", "x2", "x3", "u", "a"))
    (ch,) = p.plant.channels
    assert ch.states == (x1, x2, x3) and ch.input == u
    expected_f = [a * x1**2, x1 * x2 - sp.sin(x1), -x3]
    expected_g = [1, 1, 2 + sp.sin(x2)]
    assert all(zero(got - want) for got, want in zip(ch.f, expected_f))
    assert all(zero(got - want) for got, want in zip(ch.g, expected_g))
    assert ch.parameters == {a: 0.3}
    assert zero(p.references[0] - sp.Rational(1, 2) * sp.sin(TIME))
    assert zero(p.disturbance_exprs[0] - sp.Rational(2, 5) * sp.sin(2 * TIME))
    # The physical model is the chain itself, with the disturbance in the last row.
    d = p.plant.disturbances[0]
    assert zero(p.plant.rhs[2] - ((2 + sp.sin(x2)) * u - x3 + d))
    assert p.name == "example" and p.source.endswith("example.toml")


def test_example_settings_are_the_file_values():
    p = loads_problem(EXAMPLE_TEXT)
    assert p.controller == ControllerSettings(k1=(5.0,), k2=(3.0,), k3=(4.0,), gamma1=0.6, gamma2=1.4, patch_width=0.02)
    assert p.observer == ObserverSettings(l1=8.0, l2=5.0, l3=10.0, l4=6.0, alpha2=0.6, beta2=1.4)
    assert p.trigger == TriggerSettings(kind="dynamic", eta=0.3, sigma=0.1, mu=2.0, theta0=1.0, sign="girard")
    assert p.simulation == SimulationSettings(duration=10.0, sample_time=0.001, x0=(0.8, -0.5, 0.3), disturbance=("0.4*sin(2*t)",))
    assert p.raw == tomllib.loads(EXAMPLE_TEXT)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_every_example_loads(path):
    p = load_problem(path)
    assert len(p.simulation.x0) == len(p.plant.states)


def test_optional_sections_default_to_the_settings_dataclasses():
    p = loads_problem('[plant]\nstates = ["x1", "x2"]\ninput = "u"\nf = ["0", "-x1"]\n')
    assert p.controller == ControllerSettings() and p.observer == ObserverSettings()
    assert p.trigger == TriggerSettings() and p.simulation == SimulationSettings()
    assert p.references == (sp.S.Zero,) and p.disturbance_exprs == (sp.S.Zero,)
    assert p.plant.channels[0].g == (1, 1)


def test_gain_conditions_are_not_rejected_by_the_loader():
    # gamma1 >= 1 or a negative observer gain violates the theorems; verification reports it.
    p = loads_problem(variant(("gamma1 = 0.6", "gamma1 = 1.5"), ("l1 = 8.0", "l1 = -1.0")))
    assert p.controller.gamma1 == 1.5 and p.observer.l1 == -1.0


# ------------------------------------------------------------------ bad input
BAD = [
    # expressions that are not plain arithmetic on known names
    (("\"x1*x2 - sin(x1)\"", "\"__import__('os').system('true')\""), r"plant\.f\[1\]", "attribute access"),
    (("\"x1*x2 - sin(x1)\"", "\"x1.real\""), r"plant\.f\[1\]", "attribute access"),
    (("\"x1*x2 - sin(x1)\"", "\"().__class__.__bases__\""), r"plant\.f\[1\]", "attribute access"),
    (("\"x1*x2 - sin(x1)\"", "\"__builtins__\""), r"plant\.f\[1\]", "unknown name '__builtins__'"),
    (("\"x1*x2 - sin(x1)\"", "\"(lambda: 1)()\""), r"plant\.f\[1\]", "only the functions"),
    (("\"x1*x2 - sin(x1)\"", "\"lambda: 1\""), r"plant\.f\[1\]", "lambda is not allowed"),
    (("\"x1*x2 - sin(x1)\"", "\"[x1 for x1 in []]\""), r"plant\.f\[1\]", "comprehensions"),
    (("\"x1*x2 - sin(x1)\"", "\"2**2**2**5\""), r"plant\.f\[1\]", "exponent"),
    (("\"x1*x2 - sin(x1)\"", "\"'a'*99\""), r"plant\.f\[1\]", "strings are not allowed"),
    (("\"x1*x2 - sin(x1)\"", '"' + "x1+" * 1000 + 'x1"'), r"plant\.f\[1\]", "characters long"),
    (("\"x1*x2 - sin(x1)\"", "\"system(x1)\""), r"plant\.f\[1\]", "calling 'system' is not allowed"),
    (("\"-x3\"]", "true]"), r"plant\.f\[2\]", "expected an expression string"),
    # unknown names
    (("\"x1*x2 - sin(x1)\"", "\"x1*x2 - sin(b)\""), r"plant\.f\[1\]", "unknown name 'b'"),
    (('y = "0.5*sin(t)"', 'y = "0.5*sin(t) + x1"'), r"reference\.y", "unknown name 'x1'"),
    (('disturbance = "0.4*sin(2*t)"', 'disturbance = "0.4*sin(2*tt)"'), r"simulation\.disturbance", "unknown name 'tt'.*did you mean 't'"),
    # a non-strict-feedback structure
    (('"a*x1**2"', '"a*x1*x2"'), r"plant\.f\[0\]", "depends on x2; in strict-feedback form"),
    (('g = ["1", "1"', 'g = ["1", "x3"'), r"plant\.g\[1\]", "depends on x3"),
    (('"-x3"]', '"-x3 + u"]'), r"plant\.f\[2\]", "depends on the input u"),
    # an identically zero input gain
    (('"2 + sin(x2)"', '"0"'), r"plant\.g\[2\]", "identically zero"),
    (('"2 + sin(x2)"', '"sin(x2)**2 + cos(x2)**2 - 1"'), r"plant\.g\[2\]", "identically zero"),
    (('"2 + sin(x2)"', '"a - 0.3"'), r"plant\.g\[2\]", "identically zero with the nominal parameters"),
    # wrong list lengths
    (('f = ["a*x1**2", ', 'f = ['), r"plant\.f", "has 2 entries; plant\\.states has 3"),
    (('g = ["1", ', 'g = ["1", "1", '), r"plant\.g", "has 4 entries"),
    (("k1 = 5.0", "k1 = [5.0, 4.0]"), r"controller\.k1", "has 2 entries; give one number or a list of 3"),
    (("x0 = [0.8, -0.5, 0.3]", "x0 = [0.8, -0.5]"), r"simulation\.x0", "needs a list of 3 numbers"),
    (("x0 = [0.8, -0.5, 0.3]", "x0 = 0.8"), r"simulation\.x0", "needs a list of 3 numbers"),
    (('y = "0.5*sin(t)"', 'y = ["0.5*sin(t)", "0"]'), r"reference\.y", "has 2 entries"),
    (('states = ["x1", "x2", "x3"]', "states = []"), r"plant\.states", "non-empty list"),
    # non-finite numbers
    (("k2 = 3.0", "k2 = nan"), r"controller\.k2", r"nan is not allowed for controller\.k2; allowed: a finite number > 0 \(condition C2"),
    (("eta = 0.3", "eta = inf"), r"trigger\.eta", r"inf is not allowed for trigger\.eta; allowed: a finite number > 0"),
    (("duration = 10.0", "duration = 1e400"), r"simulation\.duration", r"inf is not allowed .* > 0 \(.*1e400, also reads as inf"),
    (("gamma1 = 0.6", "gamma1 = nan"), r"controller\.gamma1", r"nan is not allowed .*: a finite number with 0 < gamma1 < 1"),
    (("a = 0.3", "a = -inf"), r"plant\.parameters\.a", "finite number"),
    (("x0 = [0.8, -0.5, 0.3]", "x0 = [0.8, nan, 0.3]"), r"simulation\.x0\[1\]", "finite number"),
    (("k1 = 5.0", "k1 = [5.0, 4.0, inf]"), r"controller\.k1\[2\]", "finite number"),
    (("\"x1*x2 - sin(x1)\"", "\"x1*1e999\""), r"plant\.f\[1\]", "not finite"),
    # unknown keys, with did-you-mean
    (("gamma1 = 0.6", "gama1 = 0.6"), r"controller\.gama1", "unknown key \\(did you mean 'gamma1'\\?\\)"),
    (("[controller]", "[controler]"), r"controler", "unknown key \\(did you mean 'controller'\\?\\)"),
    (('states = ["x1"', 'stats = ["x1"'), r"plant\.stats", "did you mean 'states'"),
    (("[plant.parameters]", "[plant.parametres]"), r"plant\.parametres", "did you mean 'parameters'"),
    (("sample_time = 0.001", "sampletime = 0.001"), r"simulation\.sampletime", "did you mean 'sample_time'"),
    # wrong types and enumerations
    (("k1 = 5.0", "k1 = true"), r"controller\.k1", "expected a number, got a boolean"),
    (("sample_time = 0.001", 'sample_time = "0.001"'), r"simulation\.sample_time", "expected a number, got a string"),
    (('coupling = "standard"', 'coupling = "standrd"'), r"controller\.coupling", "did you mean 'standard'.*allowed: 'standard', 'paper'"),
    (('singularity = "patched"', "singularity = 1"), r"controller\.singularity", "expected a string"),
    (('kind = "dynamic"', 'kind = "event"'), r"trigger\.kind", "allowed: 'periodic', 'static', 'dynamic'"),
    (('sign = "girard"', 'sign = "Girard"'), r"trigger\.sign", "allowed"),
    (("duration = 10.0", "duration = 10.0\nsubsteps = 2.5"), r"simulation\.substeps", "expected a whole number"),
    (("duration = 10.0", 'duration = 10.0\nscope = "all"'), r"simulation\.scope", "unknown key"),
    (('input = "u"', "input = 3"), r"plant\.input", "expected a name"),
    (("a = 0.3", 'a = "0.3"'), r"plant\.parameters\.a", "expected a number"),
    (("[observer]", "[observer]\nenabled = 1"), r"observer\.enabled", "expected true or false"),
    # structural ranges
    (("sample_time = 0.001", "sample_time = 0.0"), r"simulation\.sample_time", "must be > 0"),
    (("sample_time = 0.001", "sample_time = -0.001"), r"simulation\.sample_time", "must be > 0"),
    (("duration = 10.0", "duration = 0"), r"simulation\.duration", "must be > 0"),
    (("duration = 10.0", "duration = 10.0\ndelay = 0.0015"), r"simulation\.delay", "not a whole number of samples"),
    (("duration = 10.0", "duration = 10.0\ndelay = -0.001"), r"simulation\.delay", "must be >= 0"),
    (("duration = 10.0", "duration = 10.0\nsubsteps = 0"), r"simulation\.substeps", "at least 1"),
    (("patch_width = 0.02", "patch_width = 0.0"), r"controller\.patch_width", "must be > 0"),
    (("duration = 10.0", "duration = 10.0\nsaturation = [1.0, 2.0]"), r"simulation\.saturation", "has 2 entries; give one number or a list of 1"),
    (("duration = 10.0", "duration = 10.0\nsaturation = -1.0"), r"simulation\.saturation", "must be > 0"),
    # bad names
    (('states = ["x1", "x2", "x3"]', 'states = ["x1", "x1", "x3"]'), r"plant\.states\[1\]", "declared twice"),
    (('states = ["x1", "x2", "x3"]', 'states = ["x1", "__class__", "x3"]'), r"plant\.states\[1\]", "not a valid name"),
    (('input = "u"', 'input = "sin"'), r"plant\.input", "reserved"),
    (("a = 0.3", "a = 0.3\nt = 1.0"), r"plant\.parameters\.t", "reserved"),
    (("a = 0.3", "a = 0.3\nx1 = 1.0"), r"plant\.parameters\.x1", "declared twice"),
    (('name = "example"', 'name = "../../etc"'), r"plant\.name", "is not allowed; a label"),
    # document structure
    (("a = 0.3", "a = 0.3\na = 0.4"), r"toml", "not valid TOML"),
    (('input = "u"\n', ""), r"plant\.input", "is required"),
]


@pytest.mark.parametrize("edit, field, reason", BAD, ids=[f"bad{k}" for k in range(len(BAD))])
def test_bad_input_names_file_and_field(edit, field, reason):
    text = variant(edit)
    with pytest.raises(InputError, match=rf"^bad\.toml: {field}: .*({reason})"):
        loads_problem(text, source="bad.toml")


def test_load_problem_errors_name_the_file(tmp_path):
    path = tmp_path / "user.toml"
    path.write_text(variant(("k2 = 3.0", "k2 = nan")))
    with pytest.raises(InputError, match=rf"^{path}: controller\.k2: nan is not allowed") as info:
        load_problem(path)
    assert "overflow" not in str(info.value) and "1e400" not in str(info.value)  # nan is no overflow
    with pytest.raises(InputError, match=r"file: cannot be read"):
        load_problem(tmp_path / "missing.toml")
    (tmp_path / "latin1.toml").write_bytes(b"[plant]\nname = \"\xe9\"\n")
    with pytest.raises(InputError, match=r"not UTF-8"):
        load_problem(tmp_path / "latin1.toml")


def test_missing_plant_table():
    with pytest.raises(InputError, match=r"^x\.toml: plant: the \[plant\] table is required"):
        loads_problem("[controller]\nk1 = 2.0\n", source="x.toml")


def test_unknown_builtin_name_lists_the_builtins():
    with pytest.raises(InputError, match=r"problem: no file 'no-such-problem' and no built-in problem"):
        load_problem("no-such-problem")


@pytest.mark.parametrize("name", builtin_problems())
def test_builtin_problems_load(name):
    assert load_problem(name).plant.channels


def test_nothing_in_a_file_is_executed(tmp_path):
    marker = tmp_path / "pwned"
    text = variant(("\"-x3\"]", f"\"__import__('os').system('touch {marker}')\"]"))
    with pytest.raises(InputError):
        loads_problem(text)
    assert not marker.exists()


# ------------------------------------------------------------------ multi-channel
MULTI = """
[plant]
name = "two-axes"
[plant.parameters]
c = 2.0
[[plant.channel]]
states = ["p1", "v1"]
input = "w1"
f = ["0", "-c*v1"]
[[plant.channel]]
name = "axis2"
states = ["q1", "q2", "q3"]
input = "w2"
f = ["0", "sin(q1)", "-q3"]
g = ["1", "1", "c + q1**2"]
[reference]
y = ["sin(t)", "0.5"]
[controller]
k1 = [1.0, 2.0, 3.0]
[simulation]
x0 = [0.1, 0.0, 0.2, 0.0, 0.0]
disturbance = ["0.1*sin(t)", "0.2*p1"]
saturation = 5.0
"""


def test_multi_channel_plant():
    p = loads_problem(MULTI)
    assert p.plant.orders == (2, 3) and p.n_channels == 2
    assert [str(s) for s in p.plant.states] == ["p1", "v1", "q1", "q2", "q3"]
    assert [str(s) for s in p.plant.inputs] == ["w1", "w2"]
    assert p.plant.channels[1].name == "axis2"
    assert p.simulation.saturation == (5.0, 5.0)
    # Identity input map, D_j = d_j, and the physical rhs is the channels' rhs.
    assert p.plant.input_map == p.plant.inputs == p.plant.inverse_input_map
    assert p.plant.lumped_disturbance == p.plant.disturbances and len(set(p.plant.disturbances)) == 2
    w2, q1, q3, c = (sp.Symbol(s, real=True) for s in ("w2", "q1", "q3", "c"))
    assert zero(p.plant.rhs[4] - ((c + q1**2) * w2 - q3 + p.plant.disturbances[1]))
    assert zero(p.references[0] - sp.sin(TIME)) and zero(p.references[1] - sp.Rational(1, 2))
    assert zero(p.disturbance_exprs[1] - sp.Rational(1, 5) * sp.Symbol("p1", real=True))


@pytest.mark.parametrize(
    "edit, field, reason",
    [
        (('f = ["0", "sin(q1)"', 'f = ["0", "sin(p1)"'), r"plant\.channel\[1\]\.f\[1\]", "unknown name 'p1'"),
        (('states = ["q1", "q2", "q3"]', 'states = ["q1", "v1", "q3"]'), r"plant\.channel\[1\]\.states\[1\]", "declared twice"),
        (('y = ["sin(t)", "0.5"]', 'y = ["sin(t)"]'), r"reference\.y", "has 1 entries"),
        (('disturbance = ["0.1*sin(t)", "0.2*p1"]', 'disturbance = ["0"]'), r"simulation\.disturbance", "has 1 entries"),
        (("saturation = 5.0", "saturation = [1.0, 2.0, 3.0]"), r"simulation\.saturation", "has 3 entries"),
        (("x0 = [0.1, 0.0, 0.2, 0.0, 0.0]", "x0 = [0.1, 0.0]"), r"simulation\.x0", "needs a list of 5"),
        (("k1 = [1.0, 2.0, 3.0]", "k1 = [1.0, 2.0]"), r"controller\.k1", "list of 3"),
        (('g = ["1", "1", "c + q1**2"]', 'g = ["1", "1", "c - 2"]'), r"plant\.channel\[1\]\.g\[2\]", "identically zero"),
        (('name = "axis2"', 'nme = "axis2"'), r"plant\.channel\[1\]\.nme", "did you mean 'name'"),
        (('[plant.parameters]', 'states = ["z"]\n[plant.parameters]'), r"plant\.states", "not both"),
    ],
)
def test_multi_channel_bad_input(edit, field, reason):
    old, new = edit
    assert old in MULTI
    with pytest.raises(InputError, match=rf"^m\.toml: {field}: .*{reason}"):
        loads_problem(MULTI.replace(old, new, 1), source="m.toml")


def test_disturbance_symbol_avoids_declared_names():
    p = loads_problem('[plant]\nstates = ["d", "x2"]\ninput = "u"\nf = ["0", "-d"]\n')
    (dist,) = p.plant.disturbances
    assert str(dist) != "d" and dist not in p.plant.states


# ------------------------------------------------------------------ built-in models
def test_model_with_parameter_override_matches_build_model():
    import symbolic.models as models
    name = next(m for m in sorted(models.MODELS) if models.build_model(m).parameters)
    base = models.build_model(name)
    pname, value = next(iter(base.parameters.items()))
    new = value * 1.5 if value else 1.0
    p = loads_problem(f'[plant]\nmodel = "{name}"\n[plant.parameters]\n{pname} = {new!r}\n')
    direct = models.build_model(name, **{str(pname): new})
    assert p.plant.parameters == direct.parameters
    assert all(zero(a - b) for a, b in zip(p.plant.rhs, direct.rhs))


def test_model_errors_are_named(monkeypatch):
    import types

    from symbolic.problem.plant import MultiChannelPlant, StrictFeedbackPlant

    x, v, k = (sp.Symbol(s, real=True) for s in ("x", "v", "k"))

    def build_model(name, **params):
        ch = StrictFeedbackPlant(states=[x], input=v, f=[-k * x], parameters={k: params.get("k", 1.0)}, name=name)
        return MultiChannelPlant.from_channel(ch)

    fake = types.ModuleType("symbolic.models")
    fake.MODELS = {"toy": None}
    fake.build_model = build_model
    monkeypatch.setitem(sys.modules, "symbolic.models", fake)
    assert loads_problem('[plant]\nmodel = "toy"\n[plant.parameters]\nk = 2.0\n').plant.parameters == {k: 2.0}
    with pytest.raises(InputError, match=r"plant\.model: unknown model 'tyo' \(did you mean 'toy'\?\); available: toy"):
        loads_problem('[plant]\nmodel = "tyo"\n')
    with pytest.raises(InputError, match=r"plant\.parameters\.kk: model 'toy' has no such parameter \(did you mean 'k'\?\)"):
        loads_problem('[plant]\nmodel = "toy"\n[plant.parameters]\nkk = 2.0\n')
    with pytest.raises(InputError, match=r"plant\.states: is not allowed together with plant\.model"):
        loads_problem('[plant]\nmodel = "toy"\nstates = ["x"]\n')
    with pytest.raises(InputError, match=r"plant\.parameters\.k: nan is not allowed for plant\.parameters\.k; allowed: a finite number"):
        loads_problem('[plant]\nmodel = "toy"\n[plant.parameters]\nk = nan\n')


# ------------------------------------------------------------------ writing
SETTINGS = ("controller", "observer", "trigger", "simulation")


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_dump_then_load_gives_the_same_problem(path):
    p = load_problem(path)
    q = loads_problem(dump_problem(p))
    for section in SETTINGS:
        assert getattr(q, section) == getattr(p, section)
    assert q.name == p.name and q.plant.states == p.plant.states
    for a_ch, b_ch in zip(p.plant.channels, q.plant.channels):
        assert a_ch.f == b_ch.f and a_ch.g == b_ch.g and a_ch.parameters == b_ch.parameters
    assert q.references == p.references and q.disturbance_exprs == p.disturbance_exprs


def test_dump_reflects_replaced_settings():
    p = loads_problem(MULTI)
    tuned = p.replace(controller=dataclasses.replace(p.controller, k1=(7.0, 8.0, 9.0), coupling="paper"),
                      simulation=dataclasses.replace(p.simulation, delay=0.003))
    q = loads_problem(dump_problem(tuned))
    assert q.controller == tuned.controller and q.simulation == tuned.simulation
    assert q.plant.orders == (2, 3)


def test_dump_refuses_a_problem_without_a_file_form():
    p = loads_problem(EXAMPLE_TEXT)
    with pytest.raises(ValueError, match="not read from a file"):
        dump_problem(p.replace(raw={}))


_scalar = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=12),
)
_key = st.text(min_size=1, max_size=8)
_raw = st.recursive(
    st.dictionaries(_key, st.one_of(_scalar, st.lists(_scalar, max_size=4)), max_size=4),
    lambda inner: st.dictionaries(_key, st.one_of(inner, st.lists(inner, min_size=1, max_size=2)), max_size=3),
    max_leaves=12,
)


@settings(derandomize=True, max_examples=150, deadline=None, database=None)
@given(_raw)
def test_serializer_round_trips_through_tomllib(raw):
    # tomllib is an independent TOML implementation: what we write, it reads back unchanged.
    assert tomllib.loads(dump_problem(raw)) == raw


def test_serializer_refuses_what_toml_cannot_hold():
    for bad in ({"a": math.nan}, {"a": math.inf}, {"a": None}, {"a": [1, {"b": 2}]}):
        with pytest.raises(ValueError):
            dump_problem(bad)


def test_write_problem_is_atomic_and_never_writes_invalid_files(tmp_path):
    path = tmp_path / "out.toml"
    p = loads_problem(EXAMPLE_TEXT)
    write_problem(path, p)
    assert loads_problem(path.read_text()).controller == p.controller
    before = path.read_bytes()
    bad = dict(tomllib.loads(EXAMPLE_TEXT))
    bad["controller"] = dict(bad["controller"], gama1=0.5)
    with pytest.raises(InputError, match=r"controller\.gama1"):
        write_problem(path, bad)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["out.toml"]  # no temporary file left behind
