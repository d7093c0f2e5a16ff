"""Controller schemes selectable by name: a law, its default observer and its default trigger.

A scheme (`ControllerScheme`) is registered once in `SCHEMES`; `build_controller`,
`check_controller_name`, `CONTROLLERS` and the engine's loop assembly
(`ftcontrol.simulation.build_loop`) all dispatch through it. Every scheme produces
one `ControllerParts`: a Function ``law(t, x, dhat, c) -> (u*, e1, e_n, c')`` over
the *physical* state ``x`` with one entry per channel, the trigger it runs with and
the observer (`ftcontrol.observers`) that feeds ``dhat``.

- ``proposed``: derived fixed-time backstepping (Eqs. (18)-(25)) + FTDO; the problem's trigger.
- ``ft-cont``: the same law and FTDO; periodic (every sample).
- ``finite-time``: the same derivation with ``k_i2 = 0`` (gamma1 and linear terms only)
  + FTDO; periodic.
- ``set-ft``: the same law as ``proposed`` + FTDO; static trigger.
- ``smc-do``: boundary-layer sliding mode + linear disturbance observer; periodic.

``set-ft`` keeps the problem's ``eta``, ``m``, dwell and scope and drops ``theta``.

Adding a controller: a module here with its law builder
``law(problem) -> (law Function, c_init or None, warnings)``, and one
`ControllerScheme` entry in `SCHEMES`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Optional

import casadi as ca

from symbolic.errors import InputError
from symbolic.problem.settings import TriggerSettings

from ..observers import build_observer
from ..observers.ftdo import ObserverGains
from .derived import fixed_time_law
from .smc import SMC_GAINS, smc_do


@dataclass(frozen=True, eq=False)
class ControllerParts:
    """What a controller contributes to the loop.

    Attributes
    ----------
    name : str
    law : casadi.Function
        ``(t, x, dhat, c) -> (u_star, e1, e_n, c_dot)``, channels stacked.
    c_init : casadi.Function or None
        ``(x0) -> c0``: initial controller-internal states (command filters) for the
        physical initial state; ``None`` when there are none.
    trigger : TriggerSettings
    observer : ObserverGains
    warnings : tuple of str
        Derivation warnings.
    """

    name: str
    law: ca.Function
    c_init: Optional[ca.Function]
    trigger: TriggerSettings
    observer: ObserverGains
    warnings: tuple = ()


@dataclass(frozen=True)
class ControllerScheme:
    """A registered controller: law builder, default observer, default trigger.

    Attributes
    ----------
    name : str
        The controller name (``simulate(problem, name)``, ``--controller``).
    law : callable
        ``law(problem) -> (law, c_init, warnings)`` (see `ControllerParts`).
    observer : str
        Name in `ftcontrol.observers.OBSERVERS`.
    observer_options : dict
        Options of that observer (``{"bandwidth": 20.0}`` for ``"linear"``).
    trigger : str or None
        ``None`` runs the problem's ``[trigger]``; a kind (``"periodic"``,
        ``"static"``) runs the problem's trigger with that kind.
    description : str
    """

    name: str
    law: Callable
    observer: str = "ftdo"
    observer_options: dict = field(default_factory=dict)
    trigger: Optional[str] = None
    description: str = ""

    def observer_for(self, problem):
        """The observer this scheme runs on ``problem`` (cheap: no derivation).

        Parameters
        ----------
        problem : symbolic.problem.Problem
        """
        return build_observer(self.observer, problem, **self.observer_options)

    def trigger_for(self, problem) -> TriggerSettings:
        """The trigger settings this scheme runs on ``problem`` (cheap: no derivation).

        Parameters
        ----------
        problem : symbolic.problem.Problem
        """
        trig = problem.trigger
        return trig if self.trigger is None else dataclasses.replace(trig, kind=self.trigger)

    def build(self, problem) -> ControllerParts:
        """Derive the law and assemble the scheme's parts for ``problem``.

        Parameters
        ----------
        problem : symbolic.problem.Problem
        """
        law, c_init, warns = self.law(problem)
        return ControllerParts(self.name, law, c_init, self.trigger_for(problem), self.observer_for(problem), tuple(warns))

    def __call__(self, problem) -> ControllerParts:
        """`build` (so a scheme is the builder the old ``REGISTRY`` held).

        Parameters
        ----------
        problem : symbolic.problem.Problem
        """
        return self.build(problem)


def _proposed(problem):
    return fixed_time_law(problem, problem.controller, "proposed")


def _finite_time(problem):
    return fixed_time_law(problem, dataclasses.replace(problem.controller, k2=(0.0,)), "finite_time")


def _named(name: str) -> Callable:
    return lambda problem: fixed_time_law(problem, problem.controller, name)


#: The registered schemes, in the order reports list them.
SCHEMES: dict[str, ControllerScheme] = {s.name: s for s in (
    ControllerScheme("proposed", _proposed, description="fixed-time backstepping + FTDO, the problem's trigger"),
    ControllerScheme("ft-cont", _named("ft_cont"), trigger="periodic", description="the same law and FTDO, every sample"),
    ControllerScheme("finite-time", _finite_time, trigger="periodic", description="the derivation with k_i2 = 0, every sample"),
    ControllerScheme("set-ft", _named("set_ft"), trigger="static", description="the proposed law with a static trigger"),
    ControllerScheme("smc-do", smc_do, observer="linear", observer_options={"bandwidth": SMC_GAINS["observer_bandwidth"]},
                     trigger="periodic", description="boundary-layer sliding mode + linear observer, every sample"),
)}

#: The registered controller names, in the order reports list them.
CONTROLLERS = tuple(SCHEMES)

#: name -> scheme (callable on a problem), for callers that want to list or extend the registry.
REGISTRY = SCHEMES


def check_controller_name(name: object) -> str:
    """Return ``name`` if it is registered, else raise `InputError` listing the allowed names.

    Parameters
    ----------
    name : object
        The requested controller name.
    """
    if not isinstance(name, str) or name not in SCHEMES:
        raise InputError("controller", f"unknown controller {name!r}; allowed: {', '.join(SCHEMES)}")
    return name


def build_controller(problem, name: str = "proposed") -> ControllerParts:
    """Build a registered controller for ``problem``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
    name : str
        One of `CONTROLLERS`.

    Raises
    ------
    InputError
        ``controller``: an unknown name (the message lists the allowed names).
    """
    return SCHEMES[check_controller_name(name)].build(problem)


__all__ = ["CONTROLLERS", "SCHEMES", "REGISTRY", "ControllerScheme", "ControllerParts", "SMC_GAINS", "build_controller",
           "check_controller_name", "smc_do"]
