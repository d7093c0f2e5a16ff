"""Built-in plant models, each a `MultiChannelPlant` with units and nominal parameters.

===========================  ========  =====================================================
name                         channels  what
===========================  ========  =====================================================
``double-integrator``        1 (n=2)   ``x1' = x2, x2' = u + d``
``pendulum``                 1 (n=2)   damped pendulum, torque input, gain ``1/(m l^2)``
``flexible-joint``           1 (n=4)   Spong's single-link flexible-joint robot, non-unit gains
``two-link-manipulator``     2 (n=2)   the paper's Section 6.1 arm, Eqs. 44-47, computed torque
``quadrotor``                3 (n=2)   Section 6.4 translational dynamics with mass ``m(t)``
===========================  ========  =====================================================

`build_model(name, **parameters)` validates the parameter names and values and
returns the plant. Expressions keep the parameters as symbols; the values go into
``plant.parameters`` (substituted when numeric code is generated). The equations,
units and the exact content of every channel's lumped disturbance ``D`` are written
out in ``docs/models.md``.
"""
from __future__ import annotations

import dataclasses
import difflib
from functools import lru_cache
from typing import Callable, Mapping

import sympy as sp
from sympy.physics import mechanics as me

from ..errors import InputError
from ..problem.plant import MultiChannelPlant, StrictFeedbackPlant
from .lagrangian import EulerLagrangeModel, computed_torque_plant, lagranges_equations
from .parameter import Parameter, _parameter_map, _positive, _real
from .quadrotor import QUADROTOR_PARAMETERS, quadrotor


# --------------------------------------------------------------------------- double integrator
DOUBLE_INTEGRATOR_PARAMETERS: tuple = ()


def double_integrator(values: Mapping[str, float]) -> MultiChannelPlant:
    """``x1' = x2``, ``x2' = u + d``: the paper's Eq. 6 with ``n = 2``, ``f = 0``; ``D = d``.

    Parameters
    ----------
    values : mapping of str to float
        Validated parameter values by name (use `build_model`, which checks them).
    """
    x1, x2, u, d = _real("x1", "x2", "u", "d")
    channel = StrictFeedbackPlant(states=(x1, x2), input=u, f=(0, 0), g=(1, 1), name="double-integrator")
    return MultiChannelPlant.from_channel(
        channel,
        disturbance=d,
        state_units=("m", "m/s"),
        input_units=("m/s^2",),
        description="Unit double integrator; the disturbance d is an acceleration and D = d.",
    )


# --------------------------------------------------------------------------- pendulum
PENDULUM_PARAMETERS = (
    Parameter("m", 1.0, "kg", "bob mass"),
    Parameter("l", 1.0, "m", "rod length"),
    Parameter("g", 9.81, "m/s^2", "gravity"),
    Parameter("b", 0.1, "N m s/rad", "viscous damping", minimum_inclusive=True),
)


def pendulum(values: Mapping[str, float]) -> MultiChannelPlant:
    """Damped pendulum ``m l^2 theta'' = -m g l sin(theta) - b theta' + u + d``.

    Chain (``x1 = theta``, ``x2 = theta'``): ``g_1 = 1``, ``f_1 = 0``,
    ``g_2 = 1/(m l^2)``, ``f_2 = -(g/l) sin(theta) - b/(m l^2) theta'``; the
    torque disturbance enters as ``D = d/(m l^2)``.

    Parameters
    ----------
    values : mapping of str to float
        Validated parameter values by name (use `build_model`, which checks them).
    """
    theta, omega, u, d = _real("theta", "omega", "u", "d")
    params = _positive("m", "l", "g")
    m, l, g = params
    b = sp.Symbol("b", nonnegative=True)
    params = (*params, b)
    inertia = m * l**2
    f2 = -(g / l) * sp.sin(theta) - b / inertia * omega
    channel = StrictFeedbackPlant(
        states=(theta, omega), input=u, f=(0, f2), g=(1, 1 / inertia),
        parameters=_parameter_map(params, values), name="pendulum",
    )
    # The physical model, written from the torque balance (not from the chain).
    accel = (-m * g * l * sp.sin(theta) - b * omega + u + d) / inertia
    return MultiChannelPlant(
        name="pendulum",
        channels=(channel,),
        states=(theta, omega),
        inputs=(u,),
        disturbances=(d,),
        rhs=(omega, accel),
        input_map=(u,),
        inverse_input_map=(u,),
        lumped_disturbance=(d / inertia,),
        parameters=channel.parameters,
        state_units=("rad", "rad/s"),
        input_units=("N m",),
        description="Damped pendulum with torque input u and torque disturbance d; D = d/(m l^2).",
    )


# --------------------------------------------------------------------------- flexible joint
FLEXIBLE_JOINT_PARAMETERS = (
    Parameter("I_link", 1.0, "kg m^2", "link inertia about the joint"),
    Parameter("J_motor", 0.5, "kg m^2", "motor (rotor) inertia"),
    Parameter("k_joint", 50.0, "N m/rad", "joint stiffness"),
    Parameter("m_link", 1.0, "kg", "link mass"),
    Parameter("l_com", 0.5, "m", "joint-to-centre-of-mass distance"),
    Parameter("g", 9.81, "m/s^2", "gravity"),
)


def flexible_joint(values: Mapping[str, float]) -> MultiChannelPlant:
    """Spong's single-link flexible-joint robot, 4th order, in strict-feedback form.

    Physical model (link angle ``q1``, motor angle ``q2``, motor torque ``u``, motor-side
    torque disturbance ``d``)::

        I q1'' + m g L sin(q1) + k (q1 - q2) = 0
        J q2'' - k (q1 - q2)                 = u + d

    With ``x = (q1, q1', q2, q2')`` the chain is ``x1' = x2``,
    ``x2' = (k/I) x3 - (m g L/I) sin(x1) - (k/I) x1``, ``x3' = x4``,
    ``x4' = (1/J) u + (k/J)(x1 - x3) + d/J``: gains ``(1, k/I, 1, 1/J)``, each ``f_i``
    depends on ``x_1..x_i`` only, and ``D = d/J``.

    Parameters
    ----------
    values : mapping of str to float
        Validated parameter values by name (use `build_model`, which checks them).
    """
    x1, x2, x3, x4, u, d = _real("q1", "q1d", "q2", "q2d", "u", "d")
    params = _positive("I_link", "J_motor", "k_joint", "m_link", "l_com", "g")
    I, J, k, m, L, g = params
    channel = StrictFeedbackPlant(
        states=(x1, x2, x3, x4),
        input=u,
        f=(0, -(m * g * L / I) * sp.sin(x1) - (k / I) * x1, 0, (k / J) * (x1 - x3)),
        g=(1, k / I, 1, 1 / J),
        parameters=_parameter_map(params, values),
        name="flexible-joint",
    )
    # The physical model from the two torque balances above (not from the chain).
    link_accel = -(m * g * L * sp.sin(x1) + k * (x1 - x3)) / I
    motor_accel = (k * (x1 - x3) + u + d) / J
    return MultiChannelPlant(
        name="flexible-joint",
        channels=(channel,),
        states=(x1, x2, x3, x4),
        inputs=(u,),
        disturbances=(d,),
        rhs=(x2, link_accel, x4, motor_accel),
        input_map=(u,),
        inverse_input_map=(u,),
        lumped_disturbance=(d / J,),
        parameters=channel.parameters,
        state_units=("rad", "rad/s", "rad", "rad/s"),
        input_units=("N m",),
        description="Spong's single-link flexible-joint robot; motor torque u, motor-side torque disturbance d; D = d/J.",
    )


# --------------------------------------------------------------------------- two-link manipulator
TWO_LINK_PARAMETERS = (
    Parameter("m1", 1.0, "kg", "point mass at the tip of link 1"),
    Parameter("m2", 0.8, "kg", "point mass at the tip of link 2"),
    Parameter("l1", 1.0, "m", "length of link 1"),
    Parameter("l2", 0.8, "m", "length of link 2"),
    Parameter("g", 9.81, "m/s^2", "gravity"),
)


@lru_cache(maxsize=1)
def two_link_equations() -> EulerLagrangeModel:
    """The two-link arm of Section 6.1 derived with `sympy.physics.mechanics`.

    Two point masses ``m1, m2`` at the link tips; ``q1`` is measured from the downward
    vertical, ``q2`` relative to link 1. Lagrange's method on ``L = T - V`` yields the
    paper's Eqs. 45-47 (tested in ``tests/symbolic/test_lagrangian.py``). Cached: the
    derivation does not depend on the parameter values.
    """
    m1, m2, l1, l2, g = _positive("m1", "m2", "l1", "l2", "g")
    c1, c2 = me.dynamicsymbols("q1 q2")
    world = me.ReferenceFrame("N")
    link1 = world.orientnew("A", "Axis", (c1, world.z))
    link2 = link1.orientnew("B", "Axis", (c2, link1.z))
    base = me.Point("O")
    base.set_vel(world, 0)
    tip1 = base.locatenew("P1", -l1 * link1.y)
    tip2 = tip1.locatenew("P2", -l2 * link2.y)
    tip1.v2pt_theory(base, world, link1)
    tip2.v2pt_theory(tip1, world, link2)
    mass1, mass2 = me.Particle("mass1", tip1, m1), me.Particle("mass2", tip2, m2)
    mass1.potential_energy = m1 * g * tip1.pos_from(base).dot(world.y)
    mass2.potential_energy = m2 * g * tip2.pos_from(base).dot(world.y)
    lagrangian = me.Lagrangian(world, mass1, mass2)
    q = _real("q1", "q2")
    qd = _real("q1d", "q2d")
    M, C, G, q, qd = lagranges_equations(lagrangian, (c1, c2), q=q, qd=qd)
    return EulerLagrangeModel(
        name="two-link-manipulator",
        q=q, qd=qd, M=M, C=C, G=G,
        tau=_real("tau1", "tau2"),
        d=_real("d1", "d2"),
        parameters={s: p.nominal for s, p in zip((m1, m2, l1, l2, g), TWO_LINK_PARAMETERS)},
        position_units=("rad", "rad"),
        velocity_units=("rad/s", "rad/s"),
        force_units=("N m", "N m"),
        description=(
            "Two-link planar arm with point masses at the link tips (paper Eqs. 44-47), split into "
            "two double-integrator channels by computed torque; D = M(q)^-1 d."
        ),
    )


def two_link_manipulator(values: Mapping[str, float]) -> MultiChannelPlant:
    """The paper's two-link manipulator (Eqs. 44-47) as two computed-torque channels.

    ``x = (q1, q1', q2, q2')``; channel ``j`` is ``q_j'' = v_j + D_j`` with
    ``D = M(q)^{-1} d`` (errata F8). See `computed_torque_plant`.

    Parameters
    ----------
    values : mapping of str to float
        Validated parameter values by name (use `build_model`, which checks them).
    """
    model = two_link_equations()
    symbols = {s.name: s for s in model.parameters}
    model = dataclasses.replace(model, parameters={symbols[k]: v for k, v in values.items()})
    return computed_torque_plant(model)


# --------------------------------------------------------------------------- registry
#: Model name -> builder taking the validated parameter values.
MODELS: dict[str, Callable[[Mapping[str, float]], MultiChannelPlant]] = {
    "double-integrator": double_integrator,
    "pendulum": pendulum,
    "flexible-joint": flexible_joint,
    "two-link-manipulator": two_link_manipulator,
    "quadrotor": quadrotor,
}

#: Model name -> its parameters (nominal values, units, ranges).
MODEL_PARAMETERS: dict[str, tuple] = {
    "double-integrator": DOUBLE_INTEGRATOR_PARAMETERS,
    "pendulum": PENDULUM_PARAMETERS,
    "flexible-joint": FLEXIBLE_JOINT_PARAMETERS,
    "two-link-manipulator": TWO_LINK_PARAMETERS,
    "quadrotor": QUADROTOR_PARAMETERS,
}



def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def build_model(name: str, **parameters: float) -> MultiChannelPlant:
    """Build a built-in model, with nominal parameters unless overridden.

    Parameters
    ----------
    name : str
        One of `MODELS`.
    **parameters : float
        Parameter overrides, by name (see `MODEL_PARAMETERS`).

    Raises
    ------
    InputError
        ``plant.model`` for an unknown model, ``plant.parameters.<name>`` for an unknown
        parameter or a value that is not a finite number in its admissible range.
    """
    if not isinstance(name, str) or name not in MODELS:
        raise InputError(
            "plant.model",
            f"unknown model {name!r}{_did_you_mean(str(name), MODELS)}; available: {', '.join(MODELS)}",
        )
    specs = {p.name: p for p in MODEL_PARAMETERS[name]}
    for key in parameters:
        if key not in specs:
            allowed = ", ".join(specs) if specs else "none"
            raise InputError(
                f"plant.parameters.{key}",
                f"unknown parameter of model '{name}'{_did_you_mean(key, specs)}; allowed: {allowed}",
            )
    values = {k: p.check(parameters[k], f"plant.parameters.{k}") if k in parameters else p.nominal
              for k, p in specs.items()}
    return MODELS[name](values)


__all__ = ["MODELS", "MODEL_PARAMETERS", "build_model", "two_link_equations"]
