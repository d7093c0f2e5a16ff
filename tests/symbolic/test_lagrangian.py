"""Euler-Lagrange derivation and computed-torque channels.

References: the paper's Eqs. 45-47 typed in by hand; an independent derivation of
Lagrange's equations by the chain rule on plain symbols (no `LagrangesMethod`); and
NumPy linear algebra at seeded random points.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symbolic.errors import DerivationError, InputError
from symbolic.models.lagrangian import (
    EulerLagrangeModel,
    christoffel_coriolis,
    computed_torque_plant,
    euler_lagrange_from_lagrangian,
)
from symbolic.models import two_link_equations

q1, q2, q1d, q2d = sp.symbols("q1 q2 q1d q2d", real=True)
m1, m2, l1, l2, g = sp.symbols("m1 m2 l1 l2 g", positive=True)


def paper_matrices():
    """Eqs. 45-47 of the paper, typed from the text."""
    M = sp.Matrix(
        [
            [(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * sp.cos(q2), m2 * l2**2 + m2 * l1 * l2 * sp.cos(q2)],
            [m2 * l2**2 + m2 * l1 * l2 * sp.cos(q2), m2 * l2**2],
        ]
    )
    h = m2 * l1 * l2 * sp.sin(q2)
    C = sp.Matrix([[-h * q2d, -h * (q1d + q2d)], [h * q1d, 0]])
    G = sp.Matrix([(m1 + m2) * g * l1 * sp.sin(q1) + m2 * g * l2 * sp.sin(q1 + q2), m2 * g * l2 * sp.sin(q1 + q2)])
    return M, C, G


def two_link_lagrangian():
    """``T - V`` of two point masses at the link tips, angles from the downward vertical."""
    x1, y1 = l1 * sp.sin(q1), -l1 * sp.cos(q1)
    x2, y2 = x1 + l2 * sp.sin(q1 + q2), y1 - l2 * sp.cos(q1 + q2)

    def rate(e):
        return e.diff(q1) * q1d + e.diff(q2) * q2d

    T = m1 * (rate(x1) ** 2 + rate(y1) ** 2) / 2 + m2 * (rate(x2) ** 2 + rate(y2) ** 2) / 2
    return T - (m1 * g * y1 + m2 * g * y2)


def _rename(expr, model):
    """Map the model's parameter symbols onto this module's (same names)."""
    ours = {s.name: s for s in (m1, m2, l1, l2, g, q1, q2, q1d, q2d)}
    return expr.xreplace({s: ours[s.name] for s in expr.free_symbols if s.name in ours})


def _zero(matrix) -> bool:
    return all(sp.simplify(e) == 0 for e in matrix)


def test_mechanics_manipulator_equals_paper_eqs_45_to_47():
    model = two_link_equations()
    M_pap, C_pap, G_pap = paper_matrices()
    assert _zero(_rename(model.M, model) - M_pap)  # Eq. 45
    assert _zero(_rename(model.G, model) - G_pap)  # Eq. 47
    qd = sp.Matrix([q1d, q2d])
    assert _zero(_rename(model.C, model) * qd - C_pap * qd)  # Eq. 46, the product C qd
    # Finding: Eq. 46's matrix is not only a valid factorisation, it *is* the Christoffel C.
    assert _zero(_rename(model.C, model) - C_pap)


def test_plain_symbol_route_agrees_with_mechanics_route():
    M, C, G = euler_lagrange_from_lagrangian(two_link_lagrangian(), (q1, q2), (q1d, q2d))
    model = two_link_equations()
    for ours, theirs in ((M, model.M), (C, model.C), (G, model.G)):
        assert _zero(ours - _rename(theirs, model))


def test_lagrange_equations_by_chain_rule_match_M_C_G():
    """d/dt(dL/dqd) - dL/dq computed by hand equals M qdd + C qd + G."""
    L = two_link_lagrangian()
    q, qd = (q1, q2), (q1d, q2d)
    qdd = sp.symbols("q1dd q2dd", real=True)
    M, C, G = euler_lagrange_from_lagrangian(L, q, qd)
    lhs = M * sp.Matrix(qdd) + C * sp.Matrix(qd) + G
    for k in range(2):
        p = L.diff(qd[k])
        ddt = sum(p.diff(q[i]) * qd[i] + p.diff(qd[i]) * qdd[i] for i in range(2))
        assert sp.simplify(ddt - L.diff(q[k]) - lhs[k]) == 0


@pytest.mark.parametrize("which", ["two-link", "rp-arm"])
def test_christoffel_coriolis_makes_Mdot_minus_2C_skew(which):
    if which == "two-link":
        model = two_link_equations()
        M, q, qd = model.M, model.q, model.qd
    else:
        # A revolute-prismatic arm: M depends on the prismatic coordinate r.
        th, r, thd, rd = sp.symbols("th r thd rd", real=True)
        m, J = sp.symbols("m J", positive=True)
        M = sp.Matrix([[J + m * r**2, 0], [0, m]])
        q, qd = (th, r), (thd, rd)
    C = christoffel_coriolis(M, q, qd)
    Mdot = sum((M.diff(qi) * vi for qi, vi in zip(q, qd)), sp.zeros(2, 2))
    S = Mdot - 2 * C
    assert _zero(S + S.T)


def test_non_natural_lagrangian_is_refused():
    th, thd = sp.symbols("th thd", real=True)
    x, xd = sp.symbols("x xd", real=True)
    # A gyroscopic term linear in the rates: no C(q, qd) qd + G(q) split.
    L = (thd**2 + xd**2) / 2 + x * thd
    with pytest.raises(DerivationError, match="not of the form"):
        euler_lagrange_from_lagrangian(L, (th, x), (thd, xd))


def test_bad_coordinate_lists_are_named():
    with pytest.raises(InputError, match="qd"):
        euler_lagrange_from_lagrangian(q1d**2, (q1, q2), (q1d,))
    with pytest.raises(InputError, match="distinct"):
        euler_lagrange_from_lagrangian(q1d**2, (q1,), (q1,))
    with pytest.raises(InputError, match="tau"):
        EulerLagrangeModel("x", (q1,), (q1d,), sp.Matrix([[1]]), sp.Matrix([[0]]), sp.Matrix([0]), tau=(), d=(sp.Symbol("d"),))


def _numeric(plant, exprs, extra=()):
    args = (plant.time, *plant.states, *plant.inputs, *plant.disturbances, *plant.channel_inputs, *extra)
    exprs = [sp.sympify(e).subs(plant.parameters) for e in exprs]
    return sp.lambdify(args, exprs, modules="numpy")


def test_computed_torque_identity_at_random_points():
    """Along the physical dynamics with tau = Phi(v): q_j'' = v_j + D_j, D = M^-1 d."""
    plant = computed_torque_plant(two_link_equations())
    assert plant.orders == (2, 2)
    assert [str(s) for s in plant.states] == ["q1", "q1d", "q2", "q2d"]
    v = plant.channel_inputs
    to_v = {u: e for u, e in zip(plant.inputs, plant.input_map)}
    accel = [plant.rhs[1].xreplace(to_v), plant.rhs[3].xreplace(to_v)]
    f_accel = _numeric(plant, accel)
    f_D = _numeric(plant, plant.lumped_disturbance)
    f_tau = _numeric(plant, plant.input_map)
    f_vback = _numeric(plant, plant.inverse_input_map)
    f_M = _numeric(plant, two_link_equations().M)
    rng = np.random.default_rng(20240601)
    for _ in range(25):
        t = rng.uniform(0, 10)
        x = rng.uniform(-np.pi, np.pi, 4) * np.array([1, 3, 1, 3])
        d = rng.normal(size=2)
        vv = rng.normal(scale=5, size=2)
        tau_dummy = np.zeros(2)  # accel/D/Phi do not read tau once it is substituted
        args = (t, *x, *tau_dummy, *d, *vv)
        qdd = np.array(f_accel(*args), dtype=float)
        D = np.array(f_D(*args), dtype=float)
        np.testing.assert_allclose(qdd, vv + D, rtol=1e-12, atol=1e-12)
        # D is M^-1 d, computed independently with NumPy's solver.
        np.testing.assert_allclose(D, np.linalg.solve(np.array(f_M(*args), dtype=float).reshape(2, 2), d), rtol=1e-12)
        # The inverse map recovers v from the torque.
        tau = np.array(f_tau(*args), dtype=float)
        vback = np.array(f_vback(t, *x, *tau, *d, *vv), dtype=float)
        np.testing.assert_allclose(vback, vv, rtol=1e-11, atol=1e-11)


def test_held_torque_adds_nothing_to_D():
    """For *any* applied torque, q'' = Phi^-1(tau) + M^-1 d: the hold error is not in D."""
    plant = computed_torque_plant(two_link_equations())
    f_acc = _numeric(plant, [plant.rhs[1], plant.rhs[3]])
    f_v = _numeric(plant, plant.inverse_input_map)
    f_D = _numeric(plant, plant.lumped_disturbance)
    rng = np.random.default_rng(7)
    for _ in range(10):
        args = (0.0, *rng.normal(size=4), *rng.normal(scale=20, size=2), *rng.normal(size=2), 0.0, 0.0)
        np.testing.assert_allclose(
            np.array(f_acc(*args), float), np.array(f_v(*args), float) + np.array(f_D(*args), float), rtol=1e-12, atol=1e-12
        )


def test_docs_pendulum_example_has_the_textbook_terms():
    """docs/models.md example: L = m l^2 thd^2/2 + m g l cos th gives M = m l^2, C = 0, G = m g l sin th."""
    th, thd = sp.symbols("th thd", real=True)
    m, l, gg = sp.symbols("m l g", positive=True)
    M, C, G = euler_lagrange_from_lagrangian(m * l**2 * thd**2 / 2 + m * gg * l * sp.cos(th), [th], [thd])
    assert M == sp.Matrix([[m * l**2]]) and C == sp.Matrix([[0]])
    assert sp.simplify(G[0] - m * gg * l * sp.sin(th)) == 0
