"""Public accessors of the two Functions one sample is made of: `controller_tick` and `plant_step`.

Both take a `Problem` (with a controller name and hold mode, as `simulate`) or an
already built `LoopModel`, and return an uncompiled CasADi ``Function`` of SX
expressions: ready for ``casadi.Function.generate`` (C code generation), for
evaluation on numbers, or for composition (`ftcontrol.simulation.tick.build_step`).
"""
from __future__ import annotations

from typing import Union

import casadi as ca

from symbolic.problem import Problem

from .model import LoopModel
from .tick import build_controller_tick, build_plant_step


def _model(problem_or_model: Union[Problem, LoopModel], controller: str, hold: str, source: str) -> LoopModel:
    if isinstance(problem_or_model, LoopModel):
        return problem_or_model
    from ..controllers import check_controller_name
    from .api import build_loop, hold_mode, validate_simulation

    hold = hold_mode(hold, source)
    check_controller_name(controller)
    validate_simulation(problem_or_model)
    return build_loop(problem_or_model, controller, hold)


def controller_tick(problem_or_model: Union[Problem, LoopModel], controller: str = "proposed", hold: str = "physical",
                    runtime_gains: bool = False) -> ca.Function:
    """The controller side of one sample as a CasADi Function (`docs/timing.md`).

    One call is one controller tick at ``t_j = j * sample_time``: measure the state,
    read the observer output, evaluate ``u*`` (Eq. (25)), test the trigger (Eqs.
    (26)-(27), dwell, scope; the first tick always transmits), hold and send the
    command, compute the applied (saturated) input, then advance the observer by
    one Euler step of Eqs. (8)-(9) with that applied input, the command filters by
    one Euler step and ``theta`` by one Euler step of Eq. (28) (or its corrected
    form) with the post-reset ``eps``. All controller state is explicit: pass each
    ``*_next`` output back as the input of the same name at the next tick.

    Parameters
    ----------
    problem_or_model : Problem or LoopModel
        The loop; a `Problem` is validated and assembled by `build_loop`.
    controller : str
        A registered controller name (for a `Problem`).
    hold : {"physical", "channel"}
        What is transmitted and held (for a `Problem`; see `ftcontrol.simulation.actuator`);
        the old spellings ``"u"``/``"v"`` still work, with a `FutureWarning`.
    runtime_gains : bool
        ``False`` (default): the trigger and observer gains are compiled in and
        ``gains`` has no rows. ``True``: they are read from ``gains``, in the order
        of `ftcontrol.simulation.runtime.gain_names` (``trigger.eta, trigger.m,
        trigger.sigma, trigger.mu, trigger.mu1, trigger.mu2, observer.l1 .. l4``),
        as the engine runs it.

    Returns
    -------
    casadi.Function
        ``controller_tick`` with ``m`` channels, ``nx`` states, ``nu`` physical
        inputs, ``nc`` filter states, ``width = nu`` (hold ``"physical"``) or ``m``
        (hold ``"channel"``). Inputs, in order:

        - ``j`` (1): tick index (real-valued; ``t_j = j * sample_time``);
        - ``x`` (nx): measured plant state ``x(t_j)``;
        - ``xi`` (m), ``dhat`` (m): observer state; at ``j = 0`` ``xi = x_n(0)``, ``dhat = 0``;
        - ``theta`` (m): dynamic-trigger state (``trigger.theta0`` at ``j = 0``; unused otherwise);
        - ``v_held`` (m): channel commands held since the last event (0 at ``j = 0``);
        - ``u_cmd`` (nu): physical command held (0 at ``j = 0``; used with hold ``"physical"``);
        - ``k_last`` (m): tick of each channel's last event (``-1e9`` at ``j = 0``);
        - ``c`` (nc): command-filter states (`LoopModel.c_init` at ``j = 0``);
        - ``started`` (1): 0 at the first tick, 1 after (forces the first transmission);
        - ``arrived`` (width, only with ``simulation.delay > 0``; else 0 rows): the
          command arriving at the actuator now, sent ``delay`` ticks earlier (the
          plant side's FIFO head; zeros until the first command has arrived);
        - ``gains`` (10 with ``runtime_gains``, else 0): the runtime gains
          (`ftcontrol.simulation.runtime.gain_values` of the model).

        Outputs, in order: ``xi_next``, ``dhat_next``, ``theta_next``,
        ``v_held_next``, ``u_cmd_next``, ``k_last_next``, ``c_next``,
        ``started_next`` (the state at ``j + 1``, shapes as the inputs);
        ``sent`` (width): the command transmitted at this tick (unchanged without
        an event); ``u_applied`` (nu): the saturated physical input applied at
        ``t_j``; ``u_star`` (m); ``e1`` (m): tracking errors; ``event`` (m): 1 where a
        channel transmits; ``clipped`` (m): 1 where ``theta`` was projected onto 0;
        ``fault`` (1): 2 for a non-finite ``u*``, 5 for a non-finite observer,
        trigger or filter state, else 0.
    """
    return build_controller_tick(_model(problem_or_model, controller, hold, "controller_tick() argument"), runtime_gains)


def plant_step(problem_or_model: Union[Problem, LoopModel], controller: str = "proposed", hold: str = "physical") -> ca.Function:
    """The plant side of one sample as a CasADi Function (delay, actuator, integration).

    Parameters
    ----------
    problem_or_model : Problem or LoopModel
        The loop; a `Problem` is validated and assembled by `build_loop`.
    controller : str
        A registered controller name (for a `Problem`).
    hold : {"physical", "channel"}
        What is transmitted and held (for a `Problem`; old spellings ``"u"``/``"v"`` warn).

    Returns
    -------
    casadi.Function
        ``plant_step(j, x, fifo, sent, p) -> (x_next, fifo_next, u_applied, D, fault)``
        as described in `ftcontrol.simulation.tick.build_plant_step`.
    """
    return build_plant_step(_model(problem_or_model, controller, hold, "plant_step() argument"))


__all__ = ["controller_tick", "plant_step"]
