"""Runtime gains: trigger and observer gains as inputs of the compiled step, not literals.

A sweep over ``trigger.eta`` (or ``sigma``, ``mu``, ``m``, ``mu1``, ``mu2``, the
observer's ``l1 .. l4``) then reuses one compiled loop: the gains travel in the
engine state (block ``gains`` of `ftcontrol.simulation.layout.StateLayout`, constant
like the plant parameters) and reach the controller tick as its ``gains`` input.

`gain_names` lists them; `gain_values` reads them from a `LoopModel`;
`symbolic_model` returns the model whose trigger and observer read CasADi symbols
instead (the trigger rules read ``spec.settings.<field>``, the observer its own
attributes, so neither needs to know); `structure_payload` drops these fields (and
``trigger.theta0``, which only sets the initial state) from the settings that key
the process cache of engines, so one compiled engine serves every value;
``simulation.x0`` is dropped too (`INITIAL`), as ``theta0`` is: it is only the
initial state the engine starts from.
Exponents, kinds, signs, projection, dwell and scope shape the expression graph
and stay compiled in.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

#: The ``[trigger]`` fields that are runtime gains (whichever rule reads them).
TRIGGER_RUNTIME = ("eta", "m", "sigma", "mu", "mu1", "mu2")

#: The ``[observer]`` fields of the problem that reach the loop only as runtime gains.
OBSERVER_RUNTIME = ("l1", "l2", "l3", "l4")

#: The ``[simulation]`` fields that only set the engine's initial state (`Engine.run` takes it).
INITIAL = ("x0",)


class RuntimeSettings:
    """A settings object whose runtime fields are replaced (by CasADi symbols), the rest delegated.

    Parameters
    ----------
    base : TriggerSettings
        The numeric settings.
    values : dict
        Field name -> replacement value.
    """

    def __init__(self, base, values: dict) -> None:
        object.__setattr__(self, "_base", base)
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, name: str):
        values = object.__getattribute__(self, "_values")
        if name in values:
            return values[name]
        return getattr(object.__getattribute__(self, "_base"), name)

    def __setattr__(self, name: str, value) -> None:
        raise AttributeError("RuntimeSettings is read-only")


def gain_names(model) -> tuple:
    """Dotted names of the runtime gains of ``model``, in their order in ``gains``.

    Parameters
    ----------
    model : LoopModel
    """
    return tuple(f"trigger.{n}" for n in TRIGGER_RUNTIME) + tuple(f"observer.{n}" for n in model.observer.RUNTIME)


def gain_values(model) -> np.ndarray:
    """The numeric runtime gains of ``model`` (``gain_names`` order).

    Parameters
    ----------
    model : LoopModel
    """
    s = model.trigger.settings
    return np.array([float(getattr(s, n)) for n in TRIGGER_RUNTIME] + list(model.observer.runtime_values()), dtype=float)


def symbolic_model(model, gains: ca.SX):
    """``model`` with its trigger and observer gains read from the symbol vector ``gains``.

    Parameters
    ----------
    model : LoopModel
    gains : casadi.SX
        ``len(gain_names(model))`` entries.

    Returns
    -------
    LoopModel
    """
    k = len(TRIGGER_RUNTIME)
    settings = RuntimeSettings(model.trigger.settings, {n: gains[i] for i, n in enumerate(TRIGGER_RUNTIME)})
    trigger = dataclasses.replace(model.trigger, settings=settings)
    observer = model.observer.with_runtime([gains[k + i] for i in range(len(model.observer.RUNTIME))])
    return dataclasses.replace(model, trigger=trigger, observer=observer)


def structure_payload(sections: dict) -> dict:
    """Settings sections (``name -> dict``) without the runtime fields.

    Parameters
    ----------
    sections : dict
        ``{"trigger": {...}, "observer": {...}, ...}`` as `dataclasses.asdict` gives them.
    """
    out = dict(sections)
    out["trigger"] = {k: v for k, v in sections["trigger"].items() if k not in TRIGGER_RUNTIME + ("theta0",)}
    out["observer"] = {k: v for k, v in sections["observer"].items() if k not in OBSERVER_RUNTIME}
    out["simulation"] = {k: v for k, v in sections["simulation"].items() if k not in INITIAL}
    return out


__all__ = ["TRIGGER_RUNTIME", "OBSERVER_RUNTIME", "INITIAL", "RuntimeSettings", "gain_names", "gain_values", "symbolic_model",
           "structure_payload"]
