"""User strings never run as code, through any route; the user's names are the user's.

A payload that *would* create a sentinel file if it reached ``sympy.sympify`` (checked
first, so the test can fail) is given through a problem file, the CLI, the Python API
and dotted overrides; the sentinel must never appear. Then: parameters named ``I``,
``E``, ``S``, ``N`` (SymPy's singletons) and ``Dhat`` (the estimate's name) work end to end.
"""
from __future__ import annotations

import pytest
import sympy as sp

import ftcontrol
from ftcontrol.cli import main
from symbolic.errors import InputError
from symbolic.problem.plant import MultiChannelPlant, StrictFeedbackPlant
from symbolic.problem.file import loads_problem

CHAIN = '[plant]\nstates = ["x1", "x2"]\ninput = "u"\nf = [{f}, "0"]\n[reference]\ny = {y}\n[simulation]\nduration = 0.2\nx0 = [0.1, 0.0]\ndisturbance = {d}\n'


@pytest.fixture
def sentinel(tmp_path):
    path = tmp_path / "SENTINEL"
    payload = f"__import__('pathlib').Path({str(path)!r}).touch()"
    try:  # the payload is live: sympify runs it (this is what must never happen to user text)
        sp.sympify(payload)
    except Exception:
        pass
    assert path.exists(), "the payload does not create the sentinel; the test would prove nothing"
    path.unlink()
    yield path, payload
    assert not path.exists(), "a user string was executed"


def _file(tmp_path, f='"x1"', y='"sin(t)"', d='"0.1*sin(t)"'):
    path = tmp_path / "p.toml"
    path.write_text(CHAIN.format(f=f, y=y, d=d))
    return path


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@pytest.mark.parametrize("where", ["f", "y", "d"])
def test_problem_file_and_cli(sentinel, tmp_path, capsys, where):
    path, payload = sentinel
    problem = _file(tmp_path, **{where: _q(payload)})
    for argv in (["check", str(problem)], ["simulate", str(problem)], ["derive", str(problem)]):
        assert main(argv) == 2
        assert "not allowed" in capsys.readouterr().err


def test_cli_sweep_values(sentinel, tmp_path, capsys):
    path, payload = sentinel
    code = main(["sweep", str(_file(tmp_path)), "--set", f"trigger.eta={payload}", "--out", str(tmp_path / "sw"), "--no-progress"])
    assert code == 2 and "is not a number" in capsys.readouterr().err


def test_python_api_plant_and_problem(sentinel):
    path, payload = sentinel
    x1, x2, u = sp.symbols("x1 x2 u", real=True)
    with pytest.raises(InputError, match=r"f\[0\]"):
        StrictFeedbackPlant(states=(x1, x2), input=u, f=(payload, 0))
    with pytest.raises(InputError, match=r"g\[1\]"):
        StrictFeedbackPlant(states=(x1, x2), input=u, f=(0, 0), g=(1, payload))
    plant = StrictFeedbackPlant(states=(x1, x2), input=u, f=("x1**2", 0))  # a string goes through the whitelist parser
    assert plant.f[0] == x1**2
    problem = ftcontrol.load_problem("examples/example.toml")
    with pytest.raises(InputError, match="reference"):
        problem.replace(references=(payload,))
    from symbolic.design.backstepping import derive

    with pytest.raises(InputError, match="reference"):
        derive(plant, payload, problem.controller)
    from symbolic.models.lagrangian import euler_lagrange_from_lagrangian

    with pytest.raises(InputError, match="strings are not evaluated here.*pass a SymPy expression"):
        euler_lagrange_from_lagrangian(payload, (x1,), (x2,), sp.Symbol("t", real=True))
    from symbolic.design.patch import patched_sig

    with pytest.raises(InputError, match="strings are not evaluated"):
        patched_sig(x1, payload, 0.1)


def test_overrides(sentinel):
    path, payload = sentinel
    problem = ftcontrol.load_problem("examples/example.toml")
    with pytest.raises(InputError, match="simulation.disturbance"):
        ftcontrol.simulate(problem, **{"simulation.disturbance": payload})
    with pytest.raises(InputError):
        ftcontrol.simulate(problem, **{"trigger.eta": payload})
    with pytest.raises(InputError, match="simulation.disturbance"):
        ftcontrol.monte_carlo(problem, runs=1, radius=0.0, **{"simulation.disturbance": payload})
    with pytest.raises(InputError, match="finite numbers"):
        ftcontrol.sweep(problem, {"trigger.eta": [payload]})


NAMES = """
[plant]
states = ["x1", "x2"]
input = "u"
f = ["0", "-(S/I)*sin(x1) - E*x2 + 0.01*N*Dhat"]
g = ["1", "1/I"]

[plant.parameters]
I = 2.0
E = 0.1
S = 3.0
N = 1.5
Dhat = 0.5

[reference]
y = "0.5*sin(t)"

[simulation]
duration = 1.0
x0 = [0.3, 0.0]
disturbance = "0.1*sin(t)*N"
"""


def test_parameters_named_like_sympy_singletons_and_dhat_work_end_to_end(tmp_path, capsys):
    path = tmp_path / "names.toml"
    path.write_text(NAMES)
    problem = loads_problem(NAMES)
    assert {str(p) for p in problem.plant.parameters} == {"I", "E", "S", "N", "Dhat"}
    assert main(["derive", str(path)]) == 0
    assert main(["check", str(path)]) in (0, 1)  # a verdict, not a crash
    assert main(["simulate", str(path), "--format", "json"]) == 0
    out = capsys.readouterr()
    assert '"status": "ok"' in out.out and "Traceback" not in out.err
    # The estimate got a fresh name: the user's Dhat keeps its value in the law.
    from symbolic.design.backstepping import derive_channels

    (law,) = derive_channels(problem)
    assert str(law.dhat) != "Dhat" and sp.Symbol("Dhat", real=True) in problem.plant.parameters


def test_a_parameter_named_d_is_not_taken_for_the_disturbance():
    x1, x2, u, d = sp.symbols("x1 x2 u d", real=True)
    channel = StrictFeedbackPlant(states=(x1, x2), input=u, f=(0, -d * x2), parameters={d: 0.3})
    plant = MultiChannelPlant.from_channel(channel)
    assert plant.disturbances[0] != d and str(plant.disturbances[0]) == "d_"
    assert plant.rhs[1] == u - d * x2 + plant.disturbances[0]


INTERNAL_NAMES = """
[plant]
states = ["x1", "x2"]
input = "u"
f = ["0", "-{a}*x2 - {b}*sin(x1)"]

[plant.parameters]
{a} = 2.0
{b} = 0.7

[reference]
y = "0.5*sin(t)"

[simulation]
duration = 0.5
x0 = [0.3, 0.0]
disturbance = "0.2*sin(t)"
"""


@pytest.mark.parametrize("controller", ["smc-do", "proposed"])
def test_parameters_named_like_internal_symbols_keep_their_meaning(tmp_path, capsys, controller):
    """``dhat_smc`` (the SMC baseline's estimate once had that fixed name) and ``Dhat`` are the user's.

    The same plant with its parameters renamed to plain names must give the same run to
    the last bit: a name cannot change a law. Before the SMC estimate got a fresh
    (Dummy) symbol, ``dhat_smc`` was silently replaced by the estimate in the SMC law.
    """
    import numpy as np

    internal = loads_problem(INTERNAL_NAMES.format(a="dhat_smc", b="Dhat"))
    plain = loads_problem(INTERNAL_NAMES.format(a="c1", b="c2"))
    a = ftcontrol.simulate(internal, controller=controller)
    b = ftcontrol.simulate(plain, controller=controller)
    assert a.status == b.status == "ok"
    assert np.array_equal(a.states, b.states) and np.array_equal(a.inputs, b.inputs)
    path = tmp_path / "internal.toml"
    path.write_text(INTERNAL_NAMES.format(a="dhat_smc", b="Dhat"))
    assert main(["derive", str(path)]) == 0
    assert main(["check", str(path)]) in (0, 1)  # a verdict, not a crash
    assert main(["simulate", str(path), "--controller", controller, "--format", "json"]) == 0
    assert "Traceback" not in capsys.readouterr().err
