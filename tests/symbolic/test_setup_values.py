"""Set-up check: a term singular or outside its domain where the run starts is refused at its field
(`symbolic.problem.setup_values`), before anything is derived or compiled; nothing shipped is refused."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from symbolic.errors import InputError
from symbolic.problem.file import builtin_problems, load_problem, loads_problem
from symbolic.problem.setup_values import check_problem

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = (ROOT / "examples" / "example.toml").read_text()
X0 = "x0 = [0.8, -0.5, 0.3]"


def edit(*pairs: tuple) -> str:
    text = EXAMPLE
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


F0 = 'f = ["a*x1**2", '
CASES = [
    # (edits, field, what the message says)
    (((F0, 'f = ["1/x1", '), (X0, "x0 = [0.0, -0.5, 0.3]")), r"plant\.f\[0\]", r"'1/x1' is not finite at x1 = 0, .*\(x0, t = 0\): infinite"),
    (((F0, 'f = ["log(x1)", '), (X0, "x0 = [-0.2, -0.5, 0.3]")), r"plant\.f\[0\]", r"'log\(x1\)' is not finite at x1 = -0\.2.*complex"),
    (((F0, 'f = ["log(x1)", '), (X0, "x0 = [0.0, -0.5, 0.3]")), r"plant\.f\[0\]", r"'log\(x1\)' is not finite at x1 = 0,.*infinite"),
    ((('"x1*x2 - sin(x1)"', '"atan2(x1, x2)"'), (X0, "x0 = [0.0, 0.0, 0.3]")), r"plant\.f\[1\]", r"'atan2\(x1, x2\)' .*x1 = 0, x2 = 0.*undefined \(nan\)"),
    (((F0, 'f = ["acos(2*x1)", '),), r"plant\.f\[0\]", r"'acos\(2\*x1\)' is not finite at x1 = 0\.8.*complex"),
    ((('y = "0.5*sin(t)"', 'y = "1/t"'),), r"reference\.y", r"'1/t': it is not finite at t = 0: infinite"),
    ((('y = "0.5*sin(t)"', 'y = "t*log(t)"'),), r"reference\.y", r"'t\*log\(t\)': it is not finite at t = 0"),
    ((('y = "0.5*sin(t)"', 'y = "1/(t - 5)"'),), r"reference\.y", r"not finite at t = 5 s .*sampled check, not a proof"),
    ((('g = ["1", "1", ', 'g = ["1", "1/x1", '), (X0, "x0 = [0.0, -0.5, 0.3]")), r"plant\.g\[1\]", r"'1/x1' is not finite"),
    ((('"2 + sin(x2)"', '"x3"'), (X0, "x0 = [0.8, -0.5, 0.0]")), r"plant\.g\[2\]", r"'x3' is 0 at .*x3 = 0 .*u\* divides"),
    ((('disturbance = "0.4*sin(2*t)"', 'disturbance = "log(t)"'),), r"simulation\.disturbance\[0\]", r"'log\(t\)' is not finite"),
    (((F0, 'f = ["1/(x1 - 0.5)", '), ("[plant.parameters]", "[plant.domain]\nx1 = [-1.0, 1.0]\n[plant.parameters]")),
     r"plant\.f\[0\]", r"x1 = 0\.5, .*a grid point of \[plant\.domain\].*sampled check of 5 points, not a proof"),
]


@pytest.mark.parametrize("edits, field, reason", CASES, ids=[f"case{k}" for k in range(len(CASES))])
def test_singular_at_the_start_is_refused_at_its_field(edits, field, reason):
    with pytest.raises(InputError, match=rf"^bad\.toml: {field}: .*{reason}"):
        loads_problem(edit(*edits), source="bad.toml")


def test_the_same_terms_away_from_the_singularity_load():
    # no false refusals: each term is fine where the run starts
    loads_problem(edit((F0, 'f = ["1/x1", ')))  # x1(0) = 0.8
    loads_problem(edit((F0, 'f = ["log(x1)", ')))
    loads_problem(edit((F0, 'f = ["acos(0.5*x1)", ')))
    loads_problem(edit(('y = "0.5*sin(t)"', 'y = "1/(t + 1)"')))
    loads_problem(edit((F0, 'f = ["1/(x1 - 2)", '), ("[plant.parameters]", "[plant.domain]\nx1 = [-1.0, 1.0]\n[plant.parameters]")))


@pytest.mark.parametrize("name", [*builtin_problems(), *sorted(str(p) for p in (ROOT / "examples").glob("*.toml"))])
def test_nothing_shipped_is_refused(name):
    check_problem(load_problem(name))


def test_python_api_problems_are_checked_before_the_loop_is_built():
    import ftcontrol

    ok = loads_problem(edit((F0, 'f = ["1/x1", ')), source="api.toml")
    moved = ok.replace(simulation=dataclasses.replace(ok.simulation, x0=(0.0, -0.5, 0.3)))  # no loader involved
    with pytest.raises(InputError, match=r"plant\.f\[0\]: '1/x1' is not finite at x1 = 0"):
        ftcontrol.simulate(moved)
    with pytest.raises(InputError, match=r"plant\.f\[0\]: '1/x1' is not finite at x1 = 0"):
        ftcontrol.simulate(ok, x0=[0.0, -0.5, 0.3])
    with pytest.raises(InputError, match=r"plant\.f\[0\]"):
        ftcontrol.check(moved)


def test_a_singularity_the_derivation_introduces_is_named_at_u_star():
    # singularity = "raw" (paper-literal): alpha_1 contains sig(e_1, gamma1), so alpha_1' and with it
    # alpha_2 contain |e_1|^(gamma1 - 1), infinite at e_1 = 0 (errata R5). y_r(0) = 0.5 sin(0) = 0,
    # so x1(0) = 0 starts there; every plant term and the reference are finite at that x0.
    import warnings

    import ftcontrol

    text = edit(('singularity = "patched"', 'singularity = "raw"'), (X0, "x0 = [0.0, -0.5, 0.3]"))
    problem = loads_problem(text, source="raw.toml")  # the set-up values are finite: loads
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the derivation's SingularityWarning
        with pytest.raises(InputError, match=r"^raw\.toml: u_star: the derived law of channel 'example' is not finite at x1 = 0, "
                                             r".*its term alpha_2 is inf"):
            ftcontrol.check(problem)
        away = loads_problem(edit(('singularity = "patched"', 'singularity = "raw"')))  # e_1(0) = 0.8: finite
        assert ftcontrol.check(away, run=False).verdict in ("certified", "conditional", "failed")


def test_cli_check_exit_2_naming_the_field(tmp_path, capsys):
    from ftcontrol.cli import main

    path = tmp_path / "inv.toml"
    path.write_text(edit((F0, 'f = ["1/x1", '), (X0, "x0 = [0.0, -0.5, 0.3]")))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: plant.f[0]: '1/x1' is not finite at x1 = 0" in err and "Traceback" not in err
