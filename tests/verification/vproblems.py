"""Hand-built problems for the verification tests (no problem files needed)."""
from __future__ import annotations

import sympy as sp

from symbolic.problem.plant import TIME, MultiChannelPlant, StrictFeedbackPlant
from symbolic.problem import Problem
from symbolic.problem.settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings


def double_integrators(n_channels: int = 2, order: int = 2) -> MultiChannelPlant:
    """``n_channels`` independent chains ``x_1' = x_2, ..., x_n' = v + d``."""
    chans, states, inputs, dists, rhs = [], [], [], [], []
    for j in range(n_channels):
        xs = sp.symbols(f"x{j}_1:{order + 1}", real=True)
        v, d = sp.Symbol(f"v{j}", real=True), sp.Symbol(f"d{j}", real=True)
        chans.append(StrictFeedbackPlant(states=xs, input=v, f=(0,) * order, name=f"ch{j}"))
        states += xs
        inputs.append(v)
        dists.append(d)
        rhs += [*xs[1:], v + d]
    return MultiChannelPlant(name="chains", channels=chans, states=states, inputs=inputs, disturbances=dists, rhs=rhs,
                             input_map=inputs, inverse_input_map=inputs, lumped_disturbance=dists)


def make_problem(n_channels: int = 2, order: int = 2, controller=None, observer=None, trigger=None, simulation=None) -> Problem:
    return Problem("test", double_integrators(n_channels, order), (sp.sin(TIME),),
                   controller=controller or ControllerSettings(k1=(5.0,), k2=(3.0,), k3=(4.0,), coupling="paper"),
                   observer=observer or ObserverSettings(), trigger=trigger or TriggerSettings(),
                   simulation=simulation or SimulationSettings())


def table3(**trigger) -> Problem:
    """Table 3 of the paper on two double-integrator channels (n = 2, m = 2)."""
    return make_problem(trigger=TriggerSettings(**trigger))


def quadrotor(coupling: str = "paper", rho=1.0) -> Problem:
    """Section 6.4's gains on three double-integrator axes."""
    return make_problem(3, 2, controller=ControllerSettings(k1=(3.0,), k2=(1.8,), k3=(2.5,), coupling=coupling),
                        trigger=TriggerSettings(sigma=1.5, eta=3.0, mu=2.0, rho=rho))
