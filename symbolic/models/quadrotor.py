"""The quadrotor of Section 6.4: translational dynamics with a varying mass, thrust and tilt.

`quadrotor` is the built-in model (three double-integrator channels through the input
map ``u = m0 v + m0 g e_z``); `thrust_and_tilt` and `limit_thrust` turn the position
command into what the airframe can do; `quadrotor_mass` is the true mass ``m(t)``.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
import sympy as sp

from ..problem.plant import TIME, MultiChannelPlant, StrictFeedbackPlant
from .parameter import Parameter, _parameter_map, _positive, _real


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


__all__ = ["QUADROTOR_PARAMETERS", "quadrotor", "quadrotor_mass", "thrust_and_tilt", "limit_thrust"]
