"""Built-in models: structure, physics, the computed-torque identities and bad input."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from symbolic.errors import InputError
from symbolic.problem.file import load_problem
from symbolic.models import (
    MODEL_PARAMETERS,
    MODELS,
    build_model,
    limit_thrust,
    quadrotor_mass,
    thrust_and_tilt,
)

PROBLEMS = Path(__file__).resolve().parents[2] / "symbolic" / "problem" / "builtin"


def _args(plant):
    # Single-channel models use the physical input as the channel input: list it once.
    return tuple(dict.fromkeys((plant.time, *plant.states, *plant.inputs, *plant.disturbances, *plant.channel_inputs)))


def _num(plant, exprs):
    args = _args(plant)
    f = sp.lambdify(args, [sp.sympify(e).subs(plant.parameters) for e in exprs], modules="numpy")
    return lambda *a: np.array(f(*a), dtype=float)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_model_builds_with_units_and_proven_gains(name):
    plant = build_model(name)
    assert len(plant.state_units) == len(plant.states) and all(plant.state_units)
    assert len(plant.input_units) == len(plant.inputs) and all(plant.input_units)
    assert plant.description
    assert {s.name for s in plant.parameters} == {p.name for p in MODEL_PARAMETERS[name]}
    for channel in plant.channels:
        assert [p.status for p in channel.gain_proofs()] == ["nonzero"] * channel.n


@pytest.mark.parametrize("name", sorted(MODELS))
def test_channel_equation_holds_along_true_dynamics(name):
    """For every channel: x_n' (true rhs, u = Phi(v)) = g_n v + f_n + D, at random points."""
    plant = build_model(name)
    to_v = {u: e for u, e in zip(plant.inputs, plant.input_map)}
    index = {s: k for k, s in enumerate(plant.states)}
    lhs, rhs = [], []
    for j, ch in enumerate(plant.channels):
        for i in range(ch.n):  # the whole chain, not only the last row
            lhs.append(plant.rhs[index[ch.states[i]]].xreplace(to_v))
            D = plant.lumped_disturbance[j].xreplace(to_v) if i == ch.n - 1 else 0
            rhs.append(ch.rhs(D=D)[i])
    f_lhs, f_rhs = _num(plant, lhs), _num(plant, rhs)
    rng = np.random.default_rng(12345)
    nargs = len(_args(plant))
    for _ in range(20):
        a = rng.normal(scale=2.0, size=nargs)
        a[0] = rng.uniform(0, 20)
        np.testing.assert_allclose(f_lhs(*a), f_rhs(*a), rtol=1e-12, atol=1e-12)


def test_pendulum_chain():
    plant = build_model("pendulum", m=2.0, l=0.5, b=0.3)
    ch = plant.channels[0]
    theta, omega = ch.states
    m, l, g, b = sorted(plant.parameters, key=lambda s: "mlgb".index(s.name))
    assert sp.simplify(ch.g[1] - 1 / (m * l**2)) == 0
    assert sp.simplify(ch.f[1] + g / l * sp.sin(theta) + b / (m * l**2) * omega) == 0
    assert plant.parameters[m] == 2.0 and plant.parameters[l] == 0.5 and plant.parameters[b] == 0.3


def test_flexible_joint_is_strict_feedback_with_spong_gains():
    plant = build_model("flexible-joint")
    ch = plant.channels[0]
    x1, x2, x3, x4 = ch.states
    P = {s.name: s for s in plant.parameters}
    assert ch.n == 4
    # Non-unit gains g_2 = k/I and g_4 = 1/J.
    assert sp.simplify(ch.g[1] - P["k_joint"] / P["I_link"]) == 0
    assert sp.simplify(ch.g[3] - 1 / P["J_motor"]) == 0
    # Strictness: f_i, g_i depend on x_1..x_i only.
    for i in range(4):
        later = set(ch.states[i + 1:])
        assert not (sp.sympify(ch.f[i]).free_symbols & later)
        assert not (sp.sympify(ch.g[i]).free_symbols & later)
    # D enters with the motor inertia: D = d/J.
    (d,) = plant.disturbances
    assert sp.simplify(plant.lumped_disturbance[0] - d / P["J_motor"]) == 0


def test_quadrotor_lumped_disturbance_in_v_form():
    """D_j = d_j/m(t) - a sin(wt)/(1 + a sin(wt)) (v_j + g e_z,j), the documented v-form."""
    plant = build_model("quadrotor")
    P = {s.name: s for s in plant.parameters}
    a, w, g, t = P["mass_amplitude"], P["mass_frequency"], P["g"], plant.time
    s = a * sp.sin(w * t)
    to_v = {u: e for u, e in zip(plant.inputs, plant.input_map)}
    for j, (v, d) in enumerate(zip(plant.channel_inputs, plant.disturbances)):
        ez = 1 if j == 2 else 0
        expected = d / quadrotor_mass(t, P["m0"], a, w) - s / (1 + s) * (v + g * ez)
        assert sp.simplify(plant.lumped_disturbance[j].xreplace(to_v) - expected) == 0


def test_quadrotor_mass_matches_section_6_4():
    t = np.linspace(0, 30, 7)
    np.testing.assert_allclose(quadrotor_mass(t), 1.5 * (1 + 0.3 * np.sin(0.3 * t)))


def _rotation_zyx(phi, theta, psi):
    cx, sx, cy, sy, cz, sz = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


def test_thrust_and_tilt_reconstructs_the_force():
    """T R(phi_d, theta_d, psi) e_z equals u_pos (independent rotation-matrix route)."""
    rng = np.random.default_rng(3)
    u = rng.normal(size=(50, 3)) * [3, 3, 5] + [0, 0, 15]
    for psi in (0.0, 0.7, -2.0):
        T, phi, theta = thrust_and_tilt(u, yaw=psi)
        for k in range(len(u)):
            np.testing.assert_allclose(T[k] * _rotation_zyx(phi[k], theta[k], psi)[:, 2], u[k], atol=1e-12)
    # hover: no tilt
    T, phi, theta = thrust_and_tilt([0.0, 0.0, 14.7])
    assert (float(T), float(phi), float(theta)) == (14.7, 0.0, 0.0)
    T, phi, theta = thrust_and_tilt([0.0, 0.0, 0.0])
    assert float(T) == 0.0 and float(phi) == 0.0 and float(theta) == 0.0
    assert np.isnan(thrust_and_tilt([np.nan, 0.0, 1.0])[1])
    with pytest.raises(ValueError, match="shape"):
        thrust_and_tilt([1.0, 2.0])


def test_limit_thrust_keeps_direction_and_nan():
    u = np.array([[30.0, 0.0, 40.0], [1.0, 2.0, 2.0]])
    out = limit_thrust(u, 35.0)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), [35.0, 3.0])
    np.testing.assert_allclose(out[0] / np.linalg.norm(out[0]), u[0] / 50.0)
    np.testing.assert_array_equal(out[1], u[1])
    assert np.isnan(limit_thrust([np.nan, 0.0, 100.0], 35.0)).any()
    with pytest.raises(ValueError, match="thrust_max"):
        limit_thrust(u, -1.0)
    assert load_problem("quadrotor").simulation.saturation_kind == "thrust-tilt"
    assert load_problem("manipulator").simulation.saturation_kind == "box"


# ----------------------------------------------------------------------------- bad input
def test_unknown_model_names_the_field_and_the_choices():
    with pytest.raises(InputError, match=r"plant\.model: unknown model 'pendulun' \(did you mean 'pendulum'\?\); available: double-integrator") as exc:
        build_model("pendulun")
    assert exc.value.field == "plant.model"


def test_unknown_parameter_lists_the_allowed_names():
    with pytest.raises(InputError, match=r"plant\.parameters\.mass: unknown parameter of model 'pendulum'; allowed: m, l, g, b") as exc:
        build_model("pendulum", mass=1.0)
    assert exc.value.field == "plant.parameters.mass"
    with pytest.raises(InputError, match="allowed: none"):
        build_model("double-integrator", k=1.0)


@pytest.mark.parametrize(
    "value, message",
    [(math.nan, "finite"), (math.inf, "finite"), (-1.0, "admissible range"), (0.0, "admissible range"), ("1.0", "expected a number"), (True, "expected a number")],
)
def test_bad_parameter_values(value, message):
    with pytest.raises(InputError, match=message) as exc:
        build_model("two-link-manipulator", m2=value)
    assert exc.value.field == "plant.parameters.m2"


def test_parameter_ranges():
    build_model("pendulum", b=0.0)  # zero damping is allowed
    build_model("quadrotor", mass_amplitude=0.0)
    with pytest.raises(InputError, match="mass_amplitude"):
        build_model("quadrotor", mass_amplitude=1.0)  # m(t) would reach zero


# ----------------------------------------------------------------------------- built-in problems
@pytest.mark.parametrize("stem, model", [("manipulator", "two-link-manipulator"), ("quadrotor", "quadrotor")])
def test_builtin_problem_files_match_their_model(stem, model):
    raw = tomllib.loads((PROBLEMS / f"{stem}.toml").read_text())
    assert raw["plant"]["model"] == model
    plant = build_model(model, **raw["plant"].get("parameters", {}))
    sim = raw["simulation"]
    assert len(sim["x0"]) == len(plant.states)
    assert len(raw["reference"]["y"]) == len(plant.channels)
    assert len(sim["disturbance"]) == len(plant.disturbances)
    assert sim["duration"] == 10.0 and sim["sample_time"] == 0.001


def test_manipulator_problem_is_table_3():
    raw = tomllib.loads((PROBLEMS / "manipulator.toml").read_text())
    c, o, tr, sim = raw["controller"], raw["observer"], raw["trigger"], raw["simulation"]
    assert (c["k1"], c["k2"], c["k3"], c["gamma1"], c["gamma2"]) == (5.0, 3.0, 4.0, 0.6, 1.4)
    assert (o["l1"], o["l2"], o["l3"], o["l4"], o["alpha2"], o["beta2"]) == (8.0, 5.0, 10.0, 6.0, 0.6, 1.4)
    assert (tr["eta"], tr["sigma"], tr["mu"], tr["theta0"], tr["kind"], tr["sign"]) == (0.3, 0.1, 2.0, 1.0, "dynamic", "girard")
    plant = build_model("two-link-manipulator")
    x0 = dict(zip(map(str, plant.states), sim["x0"]))
    assert x0 == {"q1": -1.5, "q1d": 0.0, "q2": 2.0, "q2d": 0.0}
    assert sim["saturation"] == 30.0


def test_quadrotor_problem_is_section_6_4():
    raw = tomllib.loads((PROBLEMS / "quadrotor.toml").read_text())
    c, tr, sim = raw["controller"], raw["trigger"], raw["simulation"]
    assert (c["k1"], c["k2"], c["k3"], c["gamma1"], c["gamma2"]) == (3.0, 1.8, 2.5, 0.6, 1.4)
    assert (tr["sigma"], tr["eta"], tr["mu"]) == (1.5, 3.0, 2.0)
    plant = build_model("quadrotor")
    x0 = dict(zip(map(str, plant.states), sim["x0"]))
    assert x0 == {"px": 2.0, "pxd": 0.0, "py": 0.0, "pyd": 0.0, "pz": 1.0, "pzd": 0.0}
    assert sim["saturation"] == 35.0


@pytest.mark.parametrize("stem", ["manipulator", "quadrotor"])
def test_builtin_problem_files_load(stem):
    import symbolic.problem.file as problem_file
    problem = problem_file.load_problem(str(PROBLEMS / f"{stem}.toml"))
    assert problem.n_channels == len(problem.references)
