"""A reference may use the plant's parameters (docs/problem-file.md): load -> derive -> simulate.

``y = "0.5*a*t**2"`` with the parameter ``a = 0.4`` has the derivatives ``(0.2 t^2, 0.4 t,
0.4)``; both derivation routes must produce exactly those, and the closed loop must be
the one of the same problem with the number written in (``y = "0.2*t**2"``).
"""
from __future__ import annotations

import numpy as np
import pytest

import ftcontrol
from ftcontrol.cli import main
from symbolic.codegen.ad import derive_ad
from symbolic.codegen.laws import law_functions
from symbolic.design.backstepping import derive_channels
from symbolic.problem.file import loads_problem

TEXT = """
[plant]
states = ["x1", "x2"]
input = "u"
f = ["0", "-a*x2"]

[plant.parameters]
a = 0.4

[reference]
y = "{y}"

[simulation]
duration = 0.5
x0 = [0.05, 0.0]
disturbance = "0.1*sin(t)"
"""


def test_both_routes_take_the_parameter_s_nominal_value_in_the_reference():
    problem = loads_problem(TEXT.format(y="0.5*a*t**2"))
    (law,) = derive_channels(problem)
    (channel,) = problem.plant.channels
    for t in (0.0, 0.7, 2.0):
        expected = [0.2 * t**2, 0.4 * t, 0.4]
        for functions in (law_functions(law), derive_ad(channel, problem.references[0], problem.controller)):
            got = np.asarray(functions.reference(t)).reshape(-1)
            assert np.allclose(got, expected, rtol=1e-14, atol=1e-15), (functions.route, t, got)


@pytest.mark.parametrize("controller", ["proposed", "smc-do"])
def test_simulate_equals_the_problem_with_the_number_written_in(controller):
    with_parameter = ftcontrol.simulate(loads_problem(TEXT.format(y="0.5*a*t**2")), controller=controller)
    with_number = ftcontrol.simulate(loads_problem(TEXT.format(y="0.2*t**2")), controller=controller)
    assert with_parameter.status == with_number.status == "ok"
    assert np.allclose(with_parameter.states, with_number.states, rtol=1e-12, atol=1e-12)
    assert np.allclose(with_parameter.inputs, with_number.inputs, rtol=1e-12, atol=1e-12)


def test_cli_derive_check_simulate(tmp_path, capsys):
    path = tmp_path / "ref.toml"
    path.write_text(TEXT.format(y="0.5*a*t**2"))
    assert main(["derive", str(path)]) == 0
    assert main(["check", str(path)]) in (0, 1)  # a verdict, not an internal error
    assert main(["simulate", str(path), "--format", "json"]) == 0
    err = capsys.readouterr().err
    assert "internal error" not in err and "Traceback" not in err
