"""The batch wire format: Problem objects to local workers, a whitelisted JSON form to Dask.

A problem built in Python (docs/how-to/define-a-plant.md, "From SymPy") used to fail in
`monte_carlo` with "was not read from a file", because the TOML text was the wire format.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

import ftcontrol
from ftcontrol.batch.plan import BatchConfig, Chunk, config_from_json, config_to_json
from ftcontrol.simulation import problem_hash
from symbolic.errors import InputError
from symbolic.problem.plant import MultiChannelPlant, StrictFeedbackPlant
from symbolic.problem import Problem
from symbolic.problem.wire import problem_from_wire, problem_to_wire


def python_built() -> Problem:
    q, w, u = sp.symbols("q w u", real=True)
    g, l, b = sp.symbols("g l b", real=True)
    channel = StrictFeedbackPlant(states=(q, w), input=u, f=(0, -(g / l) * sp.sin(q) - b * w), parameters={g: 9.81, l: 0.5, b: 0.2},
                                  name="pendulum-py")
    problem = Problem("pendulum-py", MultiChannelPlant.from_channel(channel), references=(0.5 * sp.sin(channel.time),))
    sim = problem.simulation
    return problem.replace(simulation=type(sim)(**{**sim.__dict__, "duration": 0.5, "x0": (0.3, 0.0)}))


@pytest.mark.parametrize("name", ["manipulator", "quadrotor", "examples/example.toml", "python"])
def test_wire_round_trip_is_exact(name):
    p = python_built() if name == "python" else ftcontrol.load_problem(name)
    text = problem_to_wire(p)
    back = problem_from_wire(text)
    assert problem_hash(back) == problem_hash(p)
    assert problem_to_wire(back) == text
    for a, b in zip(p.plant.rhs, back.plant.rhs):
        assert sp.srepr(a) == sp.srepr(b)


@pytest.mark.parametrize("patch, words", [
    (lambda d: d["problem"].update(dc="Popen"), "class 'Popen' is not allowed"),
    (lambda d: d["problem"]["v"]["references"]["t"][0].update(o="Function"), "operation 'Function' is not allowed"),
    (lambda d: d["problem"]["v"]["plant"]["v"]["time"]["a"].update(__class__=True), "assumption flags"),
    (lambda d: d.update(format="pickle"), "not a ftcontrol-problem-1 document"),
])
def test_the_reader_is_a_whitelist(patch, words):
    doc = json.loads(problem_to_wire(python_built()))
    patch(doc)
    with pytest.raises(InputError, match=words):
        problem_from_wire(json.dumps(doc))


def test_a_python_built_problem_runs_in_monte_carlo_and_sweep_locally_and_in_a_pool(tmp_path):
    p = python_built()
    kw = dict(runs=4, radius=0.2, seed=1, chunk_size=2)
    local = ftcontrol.monte_carlo(p, **kw, out=tmp_path / "a")
    pool = ftcontrol.monte_carlo(p, **kw, out=tmp_path / "b", scheduler="processes", workers=2)
    assert local.complete and pool.complete and len(local) == 4
    assert (tmp_path / "a" / "results.npz").read_bytes() == (tmp_path / "b" / "results.npz").read_bytes()
    assert (tmp_path / "a" / "problem.json").exists() and not (tmp_path / "a" / "problem.toml").exists()
    sw = ftcontrol.sweep(p, {"trigger.eta": [0.2, 0.4]}, runs=1)
    assert sw.complete and len(sw) == 2 and set(sw["trigger.eta"]) == {0.2, 0.4}
    one = ftcontrol.simulate(p, x0=tuple(local["x0"][0]), verify=False)
    assert local["events"][0] == one.metrics()["events"]


def test_a_task_document_round_trips():
    cfg = BatchConfig(kind="sweep", problem_wire="{}", problem_hash="h", controller="proposed", runs=3, radius=0.5, seed=2,
                      chunk_size=2, grid=(("trigger.eta", (0.1, 0.2)),), vector_math="exact")
    chunk = Chunk(3, 1, (("trigger.eta", 0.2),), 0, 2)
    assert config_from_json(config_to_json(cfg, chunk)) == (cfg, chunk)
    with pytest.raises(InputError, match="not a batch task document"):
        config_from_json('{"config": {}}')
    assert np.isfinite(cfg.radius)
