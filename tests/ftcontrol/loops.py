"""Hand-written test loops: a double integrator with a smooth fixed-time-like law.

Written directly in CasADi (for the engine) and in NumPy (for the reference
stepper), so the two implementations share no code. The law is a stand-in, not
the derived one: ``alpha_1 = -k3 e1 - k2 sig(e1, g2) + r'`` (smooth because
``g2 > 1``) and ``u* = -k1 sig(e2, g1) - k2 sig(e2, g2) - k3 e2 - e1 + alpha_1' - Dhat``.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ftcontrol.observers import ObserverGains
from ftcontrol.simulation.actuator import ActuatorSettings
from ftcontrol.simulation.model import LoopModel
from ftcontrol.simulation.reference_stepper import NumericLoop
from ftcontrol.triggers import TriggerSpec
from symbolic.problem.settings import ObserverSettings, TriggerSettings

K1, K2, K3, G1, G2 = 5.0, 3.0, 4.0, 0.6, 1.4


def _sig_ca(x, a):
    return ca.sign(x) * ca.fabs(x) ** a


def casadi_parts(D: float = 0.5, dist_freq: float = 0.0):
    t = ca.SX.sym("t"); x = ca.SX.sym("x", 2); u = ca.SX.sym("u", 1); d = ca.SX.sym("d", 1)
    p = ca.SX.sym("p", 0); v = ca.SX.sym("v", 1); dh = ca.SX.sym("dh", 1); c = ca.SX.sym("c", 0)
    rhs = ca.Function("rhs", [t, x, u, d, p], [ca.vertcat(x[1], u + d)])
    dist = ca.Function("dist", [t, x], [D * ca.cos(dist_freq * t)])
    ident = ca.Function("phi", [t, x, v], [v])
    r, rd, rdd = ca.sin(t), ca.cos(t), -ca.sin(t)
    e1 = x[0] - r
    e1d = x[1] - rd
    a1 = -K3 * e1 - K2 * _sig_ca(e1, G2) + rd
    a1d = -(K3 + K2 * G2 * ca.fabs(e1) ** (G2 - 1)) * e1d + rdd
    e2 = x[1] - a1
    ustar = -K1 * _sig_ca(e2, G1) - K2 * _sig_ca(e2, G2) - K3 * e2 - e1 + a1d - dh
    law = ca.Function("law", [t, x, dh, c], [ustar, e1, e2, ca.SX.zeros(0)])
    obs_terms = ca.Function("obs", [t, x], [x[1], ca.SX(0), ca.SX(1)])
    lumped = ca.Function("lumped", [t, x, u, d, p], [d])
    return rhs, dist, ident, law, obs_terms, lumped


def numpy_parts(D: float = 0.5, dist_freq: float = 0.0):
    sig = lambda x, a: np.sign(x) * np.abs(x) ** a
    rhs = lambda t, x, u, d, p: np.array([x[1], u[0] + d[0]])
    dist = lambda t, x: np.array([D * np.cos(dist_freq * t)])
    ident = lambda t, x, v: np.asarray(v, dtype=float).copy()

    def law(t, x, dh, c):
        e1 = x[0] - np.sin(t)
        e1d = x[1] - np.cos(t)
        a1 = -K3 * e1 - K2 * sig(e1, G2) + np.cos(t)
        a1d = -(K3 + K2 * G2 * abs(e1) ** (G2 - 1)) * e1d - np.sin(t)
        e2 = x[1] - a1
        us = -K1 * sig(e2, G1) - K2 * sig(e2, G2) - K3 * e2 - e1 + a1d - dh[0]
        return np.array([us]), np.array([e1]), np.array([e2]), np.zeros(0)

    obs = lambda t, x: (np.array([x[1]]), np.array([0.0]), np.array([1.0]))
    return rhs, dist, ident, law, obs


def double_integrator_loop(trigger: TriggerSettings = TriggerSettings(), dt: float = 1e-3, delay: int = 0,
                           saturation=None, D: float = 0.5, dist_freq: float = 0.0, x0=(-1.5, 0.0),
                           substeps: int = 4, observer: ObserverSettings = ObserverSettings(), bound: float = 1e6):
    rhs, dist, ident, law, obs_terms, lumped = casadi_parts(D, dist_freq)
    return LoopModel(
        name="double-integrator-test", rhs=rhs, disturbance=dist, input_map=ident, inverse_input_map=ident,
        law=law, observer_terms=obs_terms, lumped=lumped, observer=ObserverGains.from_settings(observer),
        trigger=TriggerSpec.resolve(trigger, dt, G1, G2), actuator=ActuatorSettings("physical", delay, saturation),
        sample_time=dt, substeps=substeps, divergence_bound=bound, x0=tuple(x0), identity_map=True,
    )


def double_integrator_numeric(model: LoopModel, D: float = 0.5, dist_freq: float = 0.0) -> NumericLoop:
    rhs, dist, ident, law, obs = numpy_parts(D, dist_freq)
    return NumericLoop(rhs, dist, ident, ident, law, obs, model.observer, model.trigger.settings,
                       model.trigger.dwell_samples, model.actuator, model.sample_time, model.substeps,
                       model.trigger.p, model.trigger.q)


#: A problem file of the built-in double integrator tracking sin(t) (``{duration}``, ``{disturbance}``).
DI_PROBLEM = """
[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[simulation]
duration = {duration}
metrics_from = 0.5
x0 = [-1.0, 0.0]
disturbance = "{disturbance}"
"""


def di_problem(duration: float = 1.0, disturbance: str = "0.5*sin(3*t)"):
    from symbolic.problem.file import loads_problem

    return loads_problem(DI_PROBLEM.format(duration=duration, disturbance=disturbance), "di.toml")
