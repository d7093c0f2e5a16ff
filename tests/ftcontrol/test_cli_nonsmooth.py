"""``abs``/``sign``/``sig`` in a differentiated plant term: exit 2, the user's field named, no traceback.

Before, ``a*abs(x1)`` in ``f[0]`` failed naming the derived ``u_star`` (DiracDelta),
``sign(x1)`` naming ``alpha_2``, and ``sig(x1, 0.5)`` ran silently with a law unbounded
at ``x1 = 0``.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from ftcontrol.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "example.toml"


def problem(tmp_path, old, new):
    text = EXAMPLE.read_text()
    assert old in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("term, words", [
    ("a*abs(x1)", ["'a*abs(x1)'", "abs(x1) is not smooth at x1 = 0", "DiracDelta", "sqrt(x1**2 + eps**2)"]),
    ("sign(x1)", ["'sign(x1)'", "DiracDelta", "tanh(x1/eps)"]),
    ("sig(x1, 0.5)", ["'sig(x1, 0.5)'", "unbounded"]),
])
def test_simulate_refuses_a_non_smooth_f1(tmp_path, capsys, term, words):
    path = problem(tmp_path, '"a*x1**2"', f'"{term}"')
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: plant.f[0]: " in err and "differentiated 2 time(s)" in err
    for w in words:
        assert w in err
    assert "Traceback" not in err and "u_star" not in err and "alpha_2" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("old, new, field", [
    ('g = ["1", "1"', 'g = ["1 + abs(x1)", "1"', "plant.g[0]"),
    ('y = "0.5*sin(t)"', 'y = "abs(sin(t))"', "reference.y"),
])
def test_derive_names_gain_and_reference_fields(tmp_path, capsys, old, new, field):
    path = problem(tmp_path, old, new)
    assert main(["derive", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: {field}: " in err and "Traceback" not in err
