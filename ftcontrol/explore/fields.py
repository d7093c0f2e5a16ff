"""The settings the explorer exposes: one `Field` per widget, and text <-> value.

A field's text is read as a TOML value (``5``, ``0.6``, ``[5, 3]``, ``"dynamic"``),
so what a student types is exactly what the same key would hold in a problem file,
and a bad value gets the loader's own message (`ftcontrol.explore.state`). Text that
is not a TOML value (``abc``) is kept as a string, which the loader then refuses
with "expected a number, got a string 'abc'", as it would in a file.
"""
from __future__ import annotations

import math
import sys
import typing
from dataclasses import dataclass
from typing import Any, Optional

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


@dataclass(frozen=True)
class Field:
    """One exposed setting: its dotted problem-file key and its slider.

    Attributes
    ----------
    key : str
        Dotted problem-file key, e.g. ``"controller.k1"`` (section, then field).
    label : str
        What the widget shows (a symbol of the paper and the key).
    low, high, step : float or None
        Slider range and step; None for a field typed only (``simulation.x0[i]``).
    group : str
        Which panel of controls the field belongs to.
    """

    key: str
    label: str
    low: Optional[float] = None
    high: Optional[float] = None
    step: Optional[float] = None
    group: str = "controller"

    @property
    def section(self) -> str:
        """The problem-file table, e.g. ``"controller"``."""
        return self.key.split(".", 1)[0]

    @property
    def name(self) -> str:
        """The key inside its table, e.g. ``"k1"``."""
        return self.key.split(".", 1)[1]

    @property
    def has_slider(self) -> bool:
        """True when the field has a slider (a scalar with a range)."""
        return self.low is not None and self.high is not None


#: The exposed settings, in display order. Slider ranges are for exploring; any
#: value can be typed (out-of-range gains are the point of a verdict that fails).
FIELDS: tuple[Field, ...] = (
    Field("controller.k1", "k1 (finite-time gain, Eq. 21)", 0.1, 20.0, 0.1, "controller"),
    Field("controller.k2", "k2 (fast gain)", 0.1, 20.0, 0.1, "controller"),
    Field("controller.k3", "k3 (linear gain)", 0.1, 20.0, 0.1, "controller"),
    Field("controller.gamma1", "gamma1 (0 < gamma1 < 1)", 0.05, 0.99, 0.01, "controller"),
    Field("controller.gamma2", "gamma2 (> 1)", 1.01, 3.0, 0.01, "controller"),
    Field("observer.l1", "l1 (observer, Eq. 8)", 0.1, 30.0, 0.1, "observer"),
    Field("observer.l2", "l2", 0.1, 30.0, 0.1, "observer"),
    Field("observer.l3", "l3 (Eq. 9)", 0.1, 30.0, 0.1, "observer"),
    Field("observer.l4", "l4", 0.1, 30.0, 0.1, "observer"),
    Field("observer.alpha2", "alpha2 (< 1)", 0.05, 0.99, 0.01, "observer"),
    Field("observer.beta2", "beta2 (> 1)", 1.01, 3.0, 0.01, "observer"),
    Field("trigger.eta", "eta (static gain, Eq. 26)", 0.0, 1.0, 0.01, "trigger"),
    Field("trigger.sigma", "sigma (dynamic gain)", 0.0, 1.0, 0.01, "trigger"),
    Field("trigger.mu", "mu (theta decay)", 0.1, 10.0, 0.1, "trigger"),
    Field("trigger.theta0", "theta0 (initial theta)", 0.0, 5.0, 0.1, "trigger"),
    Field("trigger.m", "m (absolute threshold)", 0.0, 0.1, 0.001, "trigger"),
    Field("simulation.sample_time", "sample time [s]", 0.0002, 0.02, 0.0001, "simulation"),
    Field("simulation.saturation", "saturation (input limit)", 1.0, 100.0, 0.5, "simulation"),
    Field("simulation.duration", "duration [s]", 1.0, 20.0, 0.5, "simulation"),
)

#: The prefix of the initial-state fields, one per state: ``simulation.x0[0]``, ...
X0 = "simulation.x0"


def initial_state_fields(states, units=None) -> tuple[Field, ...]:
    """One typed field per state of the plant for ``simulation.x0``.

    Parameters
    ----------
    states : sequence
        The plant's states (their names label the fields).
    units : sequence of str, optional
        Their units (``plant.state_units``), shown in brackets.

    Returns
    -------
    tuple of Field
        Keys ``simulation.x0[0]``, ``simulation.x0[1]``, ... (the dotted names the
        problem-file loader uses in its messages about one element).
    """
    units = list(units or [])
    return tuple(Field(f"{X0}[{i}]", f"{name}(0)" + (f" [{units[i]}]" if i < len(units) and units[i] else ""), group="simulation")
                 for i, name in enumerate(states))


def element(key: str) -> Optional[tuple[str, int]]:
    """``("simulation.x0", 2)`` for ``"simulation.x0[2]"``; None for a key without an index.

    Parameters
    ----------
    key : str
    """
    head, bracket, tail = key.partition("[")
    if not bracket or not tail.endswith("]") or not tail[:-1].isdigit():
        return None
    return head, int(tail[:-1])


#: The trigger-kind selector's key.
TRIGGER_KIND = "trigger.kind"


def field(key: str) -> Field:
    """The `Field` of a dotted key.

    Parameters
    ----------
    key : str
        E.g. ``"controller.k1"``.

    Returns
    -------
    Field

    Raises
    ------
    KeyError
        If the key is not exposed.
    """
    for f in FIELDS:
        if f.key == key:
            return f
    raise KeyError(key)


def trigger_kinds() -> tuple[str, ...]:
    """The trigger kinds the settings schema allows (read from it, not repeated here).

    Returns
    -------
    tuple of str
        E.g. ``("periodic", "static", "dynamic")``.
    """
    import symbolic.problem.settings as settings

    registry = getattr(settings, "TRIGGER_KINDS", None)  # the registry of trigger kinds, where there is one
    if registry:
        return tuple(registry)
    hint = typing.get_type_hints(settings.TriggerSettings).get("kind")
    kinds = typing.get_args(hint) if typing.get_origin(hint) is typing.Literal else ()
    return tuple(str(k) for k in kinds) or (settings.TriggerSettings().kind,)


def parse_text(text: str) -> Any:
    """Read a field's text as the TOML value it would be in a problem file.

    Parameters
    ----------
    text : str
        What the user typed, e.g. ``"5"``, ``"[-1.5, 0, 2, 0]"``, ``"1e-3"``.

    Returns
    -------
    object
        An int, float, bool, str or list, as ``tomllib`` reads ``key = <text>``;
        text that is not a TOML value is returned as the stripped string itself.
    """
    stripped = text.strip()
    if not stripped or "\n" in stripped:
        return stripped
    try:
        return tomllib.loads(f"v = {stripped}")["v"]
    except tomllib.TOMLDecodeError:
        return stripped


def format_value(value: Any) -> str:
    """The text a field shows for a settings value (the inverse of `parse_text`).

    Parameters
    ----------
    value : object
        A settings value: number, tuple of numbers, string or None.

    Returns
    -------
    str
        ``"5"``, ``"0.6"``, ``"[-1.5, 0, 2, 0]"``; a one-element tuple as its number;
        ``""`` for None.
    """
    if value is None:
        return ""
    if isinstance(value, (tuple, list)):
        items = [format_value(v) for v in value]
        return items[0] if len(items) == 1 else "[" + ", ".join(items) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
            return str(int(value))
        return repr(value)
    if isinstance(value, str):
        return value
    return str(value)


def slider_value(value: Any) -> Optional[float]:
    """The number a slider shows for a value, or None when it is not one number.

    Parameters
    ----------
    value : object
        A parsed field value (see `parse_text`).

    Returns
    -------
    float or None
        The number, the single element of a one-element list, or None (a list of
        several, a string, a non-finite number).
    """
    if isinstance(value, (list, tuple)) and len(value) == 1:
        value = value[0]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


__all__ = ["Field", "FIELDS", "TRIGGER_KIND", "X0", "initial_state_fields", "element", "field", "trigger_kinds", "parse_text", "format_value", "slider_value"]
