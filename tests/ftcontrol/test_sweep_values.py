"""Every swept value is checked by the settings schema, gain conditions included, before any run.

Before: ``sweep --set trigger.eta=-1`` and ``--set controller.gamma1=1.5`` ran every point
and tabulated them as if the bounds covered them (a sweep prints no verdict per point);
``ftcontrol.sweep(problem, {"trigger.eta": [-1]})`` the same. Now both are exit 2 /
`InputError`, naming the key and the allowed range, and nothing is written.
"""
from __future__ import annotations

import math

import pytest

import ftcontrol
from ftcontrol.cli import main
from symbolic.errors import InputError
from symbolic.problem.schema import specs
from symbolic.problem.settings import SECTIONS
from symbolic.problem.validation import check_swept


@pytest.mark.parametrize("item, words", [
    ("trigger.eta=0.1,-1", "0 < eta"),
    ("controller.gamma1=0.5,1.5", "0 < gamma1 < 1"),
    ("controller.gamma2=0.9", "1 < gamma2"),
    ("controller.k1=-2", "0 < k1"),
    ("trigger.sigma=0", "0 < sigma"),
    ("simulation.sample_time=0", "must be > 0"),
    ("trigger.etaa=0.1", "did you mean 'eta'"),
    ("duration=1", "dotted settings field"),
])
def test_cli_refuses_a_bad_set_value_before_reading_the_problem(item, words, tmp_path, capsys):
    out = tmp_path / "sw"
    # A problem that does not exist: the --set error must come first, so nothing was read.
    code = main(["sweep", str(tmp_path / "missing.toml"), "--set", item, "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    key = item.split("=")[0]
    assert f"--set: {key}:" in err and words in err, err
    assert "missing.toml" not in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("grid, words", [
    ({"trigger.eta": [0.1, -1.0]}, "0 < eta"),
    ({"controller.gamma1": [1.5]}, "0 < gamma1 < 1"),
    ({"trigger.mu": [0.2], "trigger.eta": [-0.5]}, "0 < eta"),
])
def test_api_refuses_a_grid_value_outside_its_condition(grid, words, tmp_path):
    problem = ftcontrol.load_problem("manipulator")
    bad = next(k for k, vals in grid.items() if k != "trigger.mu")
    with pytest.raises(InputError, match=rf"grid\['{bad}'\].*{words}"):
        ftcontrol.sweep(problem, grid, out=tmp_path / "sw")
    assert not (tmp_path / "sw").exists()


def _conditioned():
    """(dotted key, Range) of every settings field with a declared gain condition."""
    return [(s.field, s.condition.range) for cls in SECTIONS.values() for s in specs(cls) if s.condition is not None]


def _outside_inside(rng) -> tuple:
    """A value just outside each finite bound of ``rng`` and one inside it, from the declaration alone."""
    outside = []
    if rng.left is not None:
        outside.append(rng.left if rng.closed in ("neither", "right") else math.nextafter(rng.left, -math.inf))
    if rng.right is not None:
        outside.append(rng.right if rng.closed in ("neither", "left") else math.nextafter(rng.right, math.inf))
    lo = rng.left if rng.left is not None else (rng.right - 2.0)
    hi = rng.right if rng.right is not None else lo + 2.0
    return outside, (lo + hi) / 2


@pytest.mark.parametrize("key, rng", _conditioned(), ids=[k for k, _ in _conditioned()])
def test_check_swept_refuses_exactly_outside_the_declared_condition(key, rng):
    outside, inside = _outside_inside(rng)
    check_swept(key, [inside], "--set")
    for value in outside:
        with pytest.raises(InputError, match=key):
            check_swept(key, [value], "--set")


def test_every_conditioned_field_is_covered():
    # The schema declares conditions on the controller gains and the trigger's parameters at least.
    keys = {k for k, _ in _conditioned()}
    assert {"controller.gamma1", "controller.gamma2", "controller.k1", "trigger.eta", "trigger.sigma"} <= keys
