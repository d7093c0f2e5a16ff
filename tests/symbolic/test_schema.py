"""One settings schema: the loader, Python-side validation and verification read the same rules."""
from __future__ import annotations

import dataclasses

import pytest

from symbolic.problem import schema, validation
from symbolic.errors import InputError
from symbolic.problem.file import loads_problem, validate_settings
from symbolic.problem.settings import SECTIONS, SimulationSettings, TriggerSettings

BASE = """
[plant]
name = "di"
states = ["x1", "x2"]
input = "u"
f = ["0", "0"]
"""

ALL_SPECS = [s for cls in SECTIONS.values() for s in schema.specs(cls)]


def test_every_field_is_declared_with_the_schema():
    for cls in SECTIONS.values():
        for f in dataclasses.fields(cls):
            assert "schema" in f.metadata, f"{cls.__name__}.{f.name} is not declared with symbolic.problem.schema.setting"


def _outside(spec):
    """A value just outside the structural range, of the right type."""
    r = spec.range
    if r.left is not None:
        bad = r.left if r.closed in ("neither", "right") else r.left - 1
    else:
        bad = r.right if r.closed in ("neither", "left") else r.right + 1
    return int(bad) if spec.base is int else float(bad)


RANGED = [s for s in ALL_SPECS if s.range is not None]


@pytest.mark.parametrize("spec", RANGED, ids=lambda s: s.field)
def test_a_structural_range_is_refused_alike_by_file_and_python(spec):
    bad = _outside(spec)
    text = BASE + f"[{spec.section}]\n{spec.name} = {bad!r}\n"
    with pytest.raises(InputError) as from_file:
        loads_problem(text, source="bad.toml")
    assert from_file.value.source == "bad.toml" and from_file.value.field == spec.field
    assert spec.range.requirement(spec.base is int) in from_file.value.message
    plant = loads_problem(BASE).plant
    cls = SECTIONS[spec.section]
    value = (bad,) if spec.sequence else bad
    with pytest.raises(InputError) as from_python:
        validate_settings(dataclasses.replace(cls(), **{spec.name: value}), plant, "simulate() argument")
    assert from_python.value.message == from_file.value.message
    with pytest.raises(InputError) as direct:
        validation.validate(dataclasses.replace(cls(), **{spec.name: value}), cls, "x")
    assert direct.value.message == from_file.value.message


CHOICE = [s for s in ALL_SPECS if s.choices]


@pytest.mark.parametrize("spec", CHOICE, ids=lambda s: s.field)
def test_choices_come_from_the_annotation_and_are_listed(spec):
    with pytest.raises(InputError, match=rf"^bad\.toml: {spec.field}: 'zzzzqq' is not allowed; allowed: " + ", ".join(f"'{c}'" for c in spec.choices)):
        loads_problem(BASE + f'[{spec.section}]\n{spec.name} = "zzzzqq"\n', source="bad.toml")


def test_verification_reads_the_same_declarations():
    from verification.findings import PAPER_CONSTRAINTS, PARAMETER_CONSTRAINTS
    declared = {s.field + ("[i]" if s.per == "steps" else ""): s for s in ALL_SPECS if s.condition is not None}
    assert set(PARAMETER_CONSTRAINTS) == set(declared)
    for key, (fid, iv, eq) in PARAMETER_CONSTRAINTS.items():
        c = declared[key].condition
        assert fid == c.finding and (iv.left, iv.right, iv.closed) == (c.range.left, c.range.right, c.range.closed)
        assert eq == (c.equation or declared[key].equation)
    assert PAPER_CONSTRAINTS["observer.beta2"][1].right == 1.5


def test_verification_refuses_bad_types_with_the_loader_message():
    from verification.inputs import read_inputs
    problem = loads_problem(BASE)
    with pytest.raises(InputError) as from_check:
        read_inputs(problem.replace(trigger=TriggerSettings(eta="0.3")))
    with pytest.raises(InputError) as from_file:
        loads_problem(BASE + '[trigger]\neta = "0.3"\n')
    assert from_check.value.field == from_file.value.field == "trigger.eta"
    assert from_check.value.message == from_file.value.message


def test_cross_field_rules_live_on_the_settings_class():
    assert SimulationSettings.cross_check({"sample_time": 0.001, "delay": 0.003}) is None
    field, message = SimulationSettings.cross_check({"sample_time": 0.001, "delay": 0.0015})
    assert field == "simulation.delay" and "not a whole number of samples" in message
    field, message = SimulationSettings.cross_check({"sample_time": 0.01, "duration": 0.001})
    assert field == "simulation.duration" and "shorter than one sample" in message
    with pytest.raises(InputError, match=r"^f\.toml: simulation\.duration: 0\.001 s is shorter than one sample"):
        loads_problem(BASE + "[simulation]\nduration = 0.001\nsample_time = 0.01\n", source="f.toml")


def test_units_are_declared_for_times():
    for name in ("duration", "sample_time", "delay", "metrics_from"):
        assert schema.spec_of(SimulationSettings, name).unit == "s"
    assert schema.spec_of(TriggerSettings, "dwell").unit == "s"


# ---------------------------------------------------------------------- old spellings
def test_sign_ft_reads_as_the_fixed_time_kind_with_a_warning_naming_the_file():
    with pytest.warns(FutureWarning, match=r"^old\.toml: trigger\.sign: 'ft' is deprecated; write trigger\.kind = \"fixed_time\""):
        problem = loads_problem(BASE + '[trigger]\nsign = "ft"\nmu1 = 1.0\nmu2 = 1.0\n', source="old.toml")
    assert (problem.trigger.kind, problem.trigger.sign, problem.trigger.mu1) == ("fixed_time", "girard", 1.0)
    with pytest.warns(FutureWarning, match=r"ignored by kind = 'static'"):
        static = loads_problem(BASE + '[trigger]\nkind = "static"\nsign = "ft"\n', source="old.toml")
    assert static.trigger.kind == "static"  # a static trigger never read the sign


def test_sign_ft_in_python_is_rewritten_too():
    with pytest.warns(FutureWarning, match=r"TriggerSettings\(sign='ft'\) is deprecated; use TriggerSettings\(kind='fixed_time'\)"):
        trig = TriggerSettings(sign="ft", mu1=2.0)
    assert trig == TriggerSettings(kind="fixed_time", mu1=2.0)
    with pytest.warns(FutureWarning):
        assert dataclasses.replace(TriggerSettings(), sign="ft").kind == "fixed_time"


def test_the_fixed_time_kind_keeps_girards_sign():
    with pytest.raises(InputError, match=r"^f\.toml: trigger\.sign: 'paper' is not allowed with kind = 'fixed_time'"):
        loads_problem(BASE + '[trigger]\nkind = "fixed_time"\nsign = "paper"\n', source="f.toml")


def test_every_trigger_kind_declares_fields_that_exist():
    from symbolic.problem.settings import TRIGGER_KINDS
    names = {s.name for s in schema.specs(TriggerSettings)}
    assert schema.spec_of(TriggerSettings, "kind").choices == tuple(TRIGGER_KINDS)
    for kind in TRIGGER_KINDS.values():
        assert set(kind.uses) <= names, kind.name


def test_the_problem_file_reference_documents_every_declared_key_and_choice():
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[2] / "docs" / "problem-file.md").read_text()
    for spec in ALL_SPECS:
        assert f"`{spec.name}`" in doc, f"{spec.field} is not in docs/problem-file.md"
        for choice in spec.choices:
            assert f'"{choice}"' in doc, f"{spec.field} = {choice!r} is not in docs/problem-file.md"


def test_verification_and_the_settings_import_without_sympy_casadi_or_numpy():
    import subprocess
    import sys
    code = ("import sys, verification, symbolic.problem.settings, symbolic.problem.schema, symbolic.problem.validation, symbolic.design; "
            "print(sorted(m for m in ('sympy', 'casadi', 'numpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
