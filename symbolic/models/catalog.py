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
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Mapping

import numpy as np
import sympy as sp
from sympy.physics import mechanics as me

from ..errors import InputError
from .lagrangian import EulerLagrangeModel, computed_torque_plant, lagranges_equations
from ..problem.plant import TIME, MultiChannelPlant, StrictFeedbackPlant


@dataclass(frozen=True)
class Parameter:
    """A model parameter: nominal value, unit and admissible range.

    Attributes
    ----------
    name : str
        Keyword of `build_model` and key of ``[plant.parameters]``.
    nominal : float
        Value used when none is given.
    unit : str
        Physical unit.
    meaning : str
        One line for docs and messages.
    minimum : float
        Lower limit (exclusive unless `minimum_inclusive`).
    maximum : float
        Upper limit (exclusive).
    minimum_inclusive : bool
        Whether `minimum` itself is admissible.
    """

    name: str
    nominal: float
    unit: str
    meaning: str
    minimum: float = 0.0
    maximum: float = math.inf
    minimum_inclusive: bool = False

    def check(self, value: object, field: str) -> float:
        """Return ``value`` as a float, or raise `InputError` naming ``field``.

        Parameters
        ----------
        value : object
            The user's value (bools and strings are refused, not converted).
        field : str
            Dotted field for the message, e.g. ``"plant.parameters.m2"``.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(field, f"expected a number ({self.meaning}, {self.unit}), got {type(value).__name__}")
        x = float(value)
        if not math.isfinite(x):
            raise InputError(field, f"must be finite, got {x}")
        low_ok = x >= self.minimum if self.minimum_inclusive else x > self.minimum
        if not low_ok or not x < self.maximum:
            lo = "[" if self.minimum_inclusive else "("
            hi = f"{self.maximum:g})" if math.isfinite(self.maximum) else "inf)"
            raise InputError(field, f"= {x:g} is outside the admissible range {lo}{self.minimum:g}, {hi} ({self.meaning})")
        return x


def _real(*names: str) -> tuple:
    return tuple(sp.Symbol(n, real=True) for n in names)


def _positive(*names: str) -> tuple:
    return tuple(sp.Symbol(n, positive=True) for n in names)


def _parameter_map(symbols: tuple, values: Mapping[str, float]) -> dict:
    return {s: values[s.name] for s in symbols}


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


# --------------------------------------------------------------------------- quadrotor
QUADROTOR_PARAMETERS = (
    Parameter("m0", 1.5, "kg", "nominal mass used by the design"),
    Parameter("g", 9.81, "m/s^2", "gravity"),
    Parameter("mass_amplitude", 0.3, "1", "relative payload variation a in m(t) = m0 (1 + a sin(w t))",
              minimum_inclusive=True, maximum=1.0),
    Parameter("mass_frequency", 0.3, "rad/s", "frequency w of the payload variation", minimum_inclusive=True),
)


def quadrotor_mass(t, m0: float = 1.5, amplitude: float = 0.3, frequency: float = 0.3):
    """True mass ``m(t) = m0 (1 + a sin(w t))`` of Section 6.4.

    Parameters
    ----------
    t : sympy.Expr or array_like
        Time (s); a SymPy expression gives a SymPy result, anything else NumPy.
    m0 : float or sympy.Expr
        Nominal mass (kg).
    amplitude, frequency : float or sympy.Expr
        Relative variation ``a`` and its frequency ``w`` (rad/s).
    """
    sin = sp.sin if isinstance(t, sp.Basic) else np.sin
    return m0 * (1 + amplitude * sin(frequency * t))


def quadrotor(values: Mapping[str, float]) -> MultiChannelPlant:
    """Translational quadrotor dynamics of Section 6.4 as three double-integrator channels.

    True plant: ``m(t) p'' = u_pos + d_pos - m(t) g e_z`` with
    ``m(t) = m0 (1 + a sin(w t))``. The design uses the nominal mass: the input map is
    ``u_pos = m0 (v + g e_z)`` and its inverse ``v = u_pos/m0 - g e_z``. Then
    ``p_j'' = v_j + D_j`` exactly, with (in the physical input, as the plant contract
    asks)::

        D_j = (1/m(t) - 1/m0) u_pos_j + d_j/m(t)

    or, with ``u_pos = m0 (v + g e_z)`` substituted,
    ``D_j = d_j/m(t) - (a sin(w t)/(1 + a sin(w t))) (v_j + g e_z,j)``.
    States ``x = (px, px', py, py', pz, pz')``.

    Parameters
    ----------
    values : mapping of str to float
        Validated parameter values by name (use `build_model`, which checks them).
    """
    t = TIME
    px, pxd, py, pyd, pz, pzd = _real("px", "pxd", "py", "pyd", "pz", "pzd")
    u = _real("ux", "uy", "uz")
    d = _real("dx", "dy", "dz")
    v = _real("vx", "vy", "vz")
    m0, g = _positive("m0", "g")
    a, w = (sp.Symbol(n, nonnegative=True) for n in ("mass_amplitude", "mass_frequency"))
    params = _parameter_map((m0, g, a, w), values)
    mass = quadrotor_mass(t, m0, a, w)
    ez = (0, 0, 1)
    pos, vel = (px, py, pz), (pxd, pyd, pzd)
    channels = tuple(
        StrictFeedbackPlant(states=(pos[j], vel[j]), input=v[j], f=(0, 0), g=(1, 1),
                            parameters=params, name=f"quadrotor:{'xyz'[j]}")
        for j in range(3)
    )
    rhs = []
    for j in range(3):
        rhs += [vel[j], (u[j] + d[j]) / mass - g * ez[j]]
    return MultiChannelPlant(
        name="quadrotor",
        channels=channels,
        states=(px, pxd, py, pyd, pz, pzd),
        inputs=u,
        disturbances=d,
        rhs=tuple(rhs),
        input_map=tuple(m0 * (v[j] + g * ez[j]) for j in range(3)),
        inverse_input_map=tuple(u[j] / m0 - g * ez[j] for j in range(3)),
        lumped_disturbance=tuple((1 / mass - 1 / m0) * u[j] + d[j] / mass for j in range(3)),
        parameters=params,
        state_units=("m", "m/s") * 3,
        input_units=("N", "N", "N"),
        description=(
            "Quadrotor translational dynamics m(t) p'' = u_pos + d_pos - m(t) g e_z, m(t) = m0 (1 + a sin(w t)); "
            "design with nominal mass m0, u_pos = m0 (v + g e_z); D_j = (1/m(t) - 1/m0) u_pos_j + d_j/m(t). "
            "The thrust limit is a bound on |u_pos| (see thrust_and_tilt, limit_thrust)."
        ),
    )


def thrust_and_tilt(u_pos, yaw=0.0):
    """Thrust magnitude and roll/pitch commands realising a force vector.

    For ZYX Euler angles the body thrust axis in the inertial frame is
    ``R e_z = (cos(phi) sin(theta) cos(psi) + sin(phi) sin(psi),
    cos(phi) sin(theta) sin(psi) - sin(phi) cos(psi), cos(phi) cos(theta))``, and
    ``u_pos = T R e_z``. Solving for a given yaw ``psi``::

        T       = |u_pos|
        phi_d   = asin((u_x sin(psi) - u_y cos(psi)) / T)
        theta_d = atan2(u_x cos(psi) + u_y sin(psi), u_z)

    For ``psi = 0``: ``phi_d = asin(-u_y/T)``, ``theta_d = atan2(u_x, u_z)``.

    Parameters
    ----------
    u_pos : array_like, shape (..., 3)
        Desired force vectors in the inertial frame (N).
    yaw : float or array_like
        Yaw angle ``psi`` (rad), broadcast against ``u_pos[..., 0]``.

    Returns
    -------
    thrust, phi_d, theta_d : numpy.ndarray
        Thrust (N) and roll/pitch commands (rad). Where ``T = 0`` the attitude is
        undetermined and ``phi_d = theta_d = 0`` is returned. NaN inputs give NaN.
    """
    u = np.asarray(u_pos, dtype=float)
    if u.shape[-1:] != (3,):
        raise ValueError(f"u_pos must have shape (..., 3), got {u.shape}")
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    psi = np.asarray(yaw, dtype=float)
    thrust = np.sqrt(ux**2 + uy**2 + uz**2)
    # Test for "== 0", not "> 0": NaN must reach the outputs, never become a zero tilt.
    still = thrust == 0
    safe = np.where(still, 1.0, thrust)
    # clip only guards rounding (|ratio| <= 1 exactly); NaN passes through np.clip.
    ratio = np.clip((ux * np.sin(psi) - uy * np.cos(psi)) / safe, -1.0, 1.0)
    phi = np.where(still, 0.0, np.arcsin(ratio))
    theta = np.where(still, 0.0, np.arctan2(ux * np.cos(psi) + uy * np.sin(psi), uz))
    return thrust, phi, theta


def limit_thrust(u_pos, thrust_max: float):
    """Scale force vectors down to ``|u_pos| <= thrust_max``, keeping their direction.

    This is how the quadrotor problem's ``saturation`` (35 N) is meant: a bound on the
    thrust magnitude, not on each component. NaN stays NaN (never clipped to a bound).

    Parameters
    ----------
    u_pos : array_like, shape (..., 3)
        Force vectors (N).
    thrust_max : float
        Positive thrust limit (N).
    """
    if not (isinstance(thrust_max, (int, float)) and math.isfinite(thrust_max) and thrust_max > 0):
        raise ValueError(f"thrust_max must be a positive finite number, got {thrust_max!r}")
    u = np.asarray(u_pos, dtype=float)
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    scale = np.where(norm > thrust_max, thrust_max / np.where(norm > 0, norm, 1.0), 1.0)
    return u * scale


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


__all__ = [
    "MODELS",
    "MODEL_PARAMETERS",
    "Parameter",
    "build_model",
    "limit_thrust",
    "quadrotor_mass",
    "thrust_and_tilt",
    "two_link_equations",
]
