"""Validating conversion of a parsed problem file (a dict of TOML values) into a `Problem`.

`symbolic.problem.file` reads the text and hands the dict to `_Reader`; `Problem` and
`symbolic.problem.file.revalidate` use it again for settings built in Python, so every
value is checked by one set of rules whatever its origin. Every error is an
`InputError` naming the file and the dotted field.
"""
from __future__ import annotations

import dataclasses
import re
from typing import Any, Mapping, Optional, Union

import sympy as sp

from ..errors import InputError
from . import schema, validation
from .definition import Problem
from .expressions import parse_expression, validate_identifier
from .plant import TIME, MultiChannelPlant, StrictFeedbackPlant
from .settings import SECTIONS as SETTINGS_SECTIONS

#: The tables of a problem file.
SECTIONS = ("plant", "reference", *SETTINGS_SECTIONS)
PLANT_KEYS = ("name", "description", "model", "states", "input", "f", "g", "parameters", "channel", "domain")
CHANNEL_KEYS = ("name", "states", "input", "f", "g")
REFERENCE_KEYS = ("y",)

_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


class _Reader:
    """Validating conversion of a parsed TOML dict into a `Problem`."""

    def __init__(self, source: str):
        self.source = source

    def error(self, field: str, message: str) -> InputError:
        return InputError(field, message, self.source)

    # ----------------------------------------------------------- primitives
    def table(self, value: Any, field: str) -> dict:
        if not isinstance(value, dict):
            raise self.error(field, f"expected a table ([{field}]), got {_kind(value)}")
        return value

    def keys(self, table: Mapping, allowed, field: str) -> None:
        for key in table:
            if key not in allowed:
                where = f"{field}.{key}" if field else str(key)
                raise self.error(where, f"unknown key{_hint(key, allowed)}; allowed: {', '.join(allowed)}")

    # The value rules are those of the settings schema, so a file and Python agree.
    def number(self, value: Any, field: str) -> float:
        return validation.as_number(value, field, self.source)

    def string(self, value: Any, field: str) -> str:
        return validation.as_string(value, field, self.source)

    def expression_list(self, value: Any, field: str) -> list:
        if not isinstance(value, list):
            raise self.error(field, f"expected a list of expression strings, got {_kind(value)}")
        return value

    def names(self, value: Any, field: str, taken: dict) -> list[str]:
        if not isinstance(value, list) or not value:
            raise self.error(field, f"expected a non-empty list of names, got {_kind(value)}")
        out = []
        for k, name in enumerate(value):
            out.append(validate_identifier(name, f"{field}[{k}]", self.source, taken))
            taken[name] = f"{field}[{k}]"
        return out

    # ----------------------------------------------------------- the problem
    def problem(self, raw: dict) -> Problem:
        self.keys(raw, SECTIONS, "")
        if "plant" not in raw:
            raise self.error("plant", "the [plant] table is required (states, input, f, or a built-in model)")
        plant, label = self.plant(self.table(raw["plant"], "plant"))
        self.domain(raw["plant"].get("domain"), plant)
        params = {str(s): s for s in plant.parameters}
        references = self.references(raw.get("reference", {}), plant, params)
        settings = {}
        for section, cls in SETTINGS_SECTIONS.items():
            settings[section] = self.settings(section, cls, raw.get(section, {}), plant)
        disturbance_exprs = self.disturbances(raw.get("simulation", {}), plant, params)
        return Problem(
            name=label,
            plant=plant,
            references=references,
            source=self.source,
            raw=raw,
            disturbance_exprs=disturbance_exprs,
            **settings,
        )

    # ----------------------------------------------------------- [plant]
    def plant(self, table: dict) -> tuple[MultiChannelPlant, str]:
        self.keys(table, PLANT_KEYS, "plant")
        label = self.label(table.get("name"), "plant.name")
        description = self.string(table.get("description", ""), "plant.description")
        if "model" in table:
            for key in ("states", "input", "f", "g", "channel"):
                if key in table:
                    raise self.error(f"plant.{key}", "is not allowed together with plant.model (a built-in model defines its own equations)")
            return self.model(table, label, description)
        taken: dict = {}  # name -> the field that declared it
        has_chain = any(k in table for k in ("states", "input", "f", "g"))
        if "channel" in table and has_chain:
            key = next(k for k in ("states", "input", "f", "g") if k in table)
            raise self.error(f"plant.{key}", "give either one chain (plant.states, input, f, g) or [[plant.channel]] tables, not both")
        specs: list[tuple[dict, str]]
        if "channel" in table:
            channels = table["channel"]
            if not isinstance(channels, list) or not channels or not all(isinstance(c, dict) for c in channels):
                raise self.error("plant.channel", "expected one or more [[plant.channel]] tables")
            specs = [(c, f"plant.channel[{j}]") for j, c in enumerate(channels)]
        else:
            specs = [(table, "plant")]
        # Names first: states and inputs of every channel, then parameters, all distinct.
        declared = []
        for spec, where in specs:
            if where != "plant":
                self.keys(spec, CHANNEL_KEYS, where)
            for key in ("states", "input", "f"):
                if key not in spec:
                    raise self.error(f"{where}.{key}", "is required")
            states = self.names(spec["states"], f"{where}.states", taken)
            inp = validate_identifier(spec["input"], f"{where}.input", self.source, taken)
            taken[inp] = f"{where}.input"
            declared.append((states, inp))
        params = self.parameters(table.get("parameters", {}), taken)
        channels = []
        for (spec, where), (states, inp) in zip(specs, declared):
            label_j = self.label(spec.get("name"), f"{where}.name") if where != "plant" else None
            channels.append(self.channel(spec, where, states, inp, params, label_j or label or "plant"))
        return self.assemble(channels, params, label or "plant", description, taken), label or (channels[0].name if len(channels) == 1 else "plant")

    def domain(self, value: Any, plant: MultiChannelPlant) -> None:
        # [plant.domain]: x = [lo, hi] per state, the region the verdict's domain checks cover.
        if value is None:
            return
        table = self.table(value, "plant.domain")
        states = [str(s) for s in plant.states]
        for name, interval in table.items():
            field = f"plant.domain.{name}"
            if name not in states:
                raise self.error(field, f"is not a state{_hint(name, states)}; states: {', '.join(states)}")
            if not isinstance(interval, list) or len(interval) != 2:
                raise self.error(field, f"expected [lo, hi] with lo < hi, got {interval!r}")
            lo_hi = [self.number(v, f"{field}[{k}]") for k, v in enumerate(interval)]
            if not lo_hi[0] < lo_hi[1]:
                raise self.error(field, f"expected [lo, hi] with lo < hi, got {interval!r}")

    def label(self, value: Any, field: str) -> Optional[str]:
        if value is None:
            return None
        value = self.string(value, field)
        if not _LABEL.fullmatch(value):
            raise self.error(field, f"{value[:40]!r} is not allowed; a label is 1-64 letters, digits, '_', '.' or '-', starting with a letter or digit")
        return value

    def parameters(self, value: Any, taken: dict) -> dict:
        table = self.table(value, "plant.parameters")
        out = {}
        for name, val in table.items():
            field = f"plant.parameters.{name}"
            validate_identifier(name, field, self.source, taken)
            taken[name] = field
            out[sp.Symbol(name, real=True)] = self.number(val, field)
        return out

    def channel(self, spec: dict, where: str, states: list, inp: str, params: dict, label: str) -> StrictFeedbackPlant:
        n = len(states)
        x = [sp.Symbol(s, real=True) for s in states]
        u = sp.Symbol(inp, real=True)
        names = {s: sym for s, sym in zip(states, x)}
        names[inp] = u
        names.update({str(p): p for p in params})
        names["t"] = TIME
        exprs = {}
        for key in ("f", "g"):
            if key not in spec:
                continue
            items = self.expression_list(spec[key], f"{where}.{key}")
            if len(items) != n:
                raise self.error(f"{where}.{key}", f"has {len(items)} entries; {where}.states has {n}, so {key} needs {n}")
            exprs[key] = [parse_expression(e, names, field=f"{where}.{key}[{i}]", source=self.source) for i, e in enumerate(items)]
        try:
            plant = StrictFeedbackPlant(states=x, input=u, f=exprs["f"], g=exprs.get("g", ()), parameters=params, name=label)
        except InputError as exc:
            raise exc.located(self.source, prefix=f"{where}.") from None
        for i, gi in enumerate(plant.g):
            if sp.simplify(gi.subs(params)) == 0:
                raise self.error(f"{where}.g[{i}]", f"is identically zero with the nominal parameters ({gi} = 0), so the chain is not controllable through this step")
        return plant

    def assemble(self, channels: list, params: dict, label: str, description: str, taken: dict) -> MultiChannelPlant:
        m = len(channels)
        d = []
        for j in range(m):
            name = "d" if m == 1 else f"d{j + 1}"
            while name in taken:  # the disturbance symbol must not clash with a declared name
                name += "_"
            d.append(sp.Symbol(name, real=True))
        if m == 1:
            return MultiChannelPlant.from_channel(channels[0], disturbance=d[0], name=label, description=description)
        states = tuple(s for ch in channels for s in ch.states)
        inputs = tuple(ch.input for ch in channels)
        rhs = tuple(r for ch, dj in zip(channels, d) for r in ch.rhs(D=dj))
        # The physical model *is* the channels: identity input map, D_j = d_j.
        return MultiChannelPlant(
            name=label,
            channels=tuple(channels),
            states=states,
            inputs=inputs,
            disturbances=tuple(d),
            rhs=rhs,
            input_map=inputs,
            inverse_input_map=inputs,
            lumped_disturbance=tuple(d),
            parameters=params,
            time=TIME,
            description=description,
        )

    def model(self, table: dict, label: Optional[str], description: str) -> tuple[MultiChannelPlant, str]:
        name = self.string(table["model"], "plant.model")
        try:
            from ..models import MODELS, build_model
        except ImportError:
            raise self.error("plant.model", "built-in models are not available in this installation") from None
        if name not in MODELS:
            raise self.error("plant.model", f"unknown model {name[:40]!r}{_hint(name, MODELS)}; available: {', '.join(sorted(MODELS))}")
        overrides = {}
        for key, val in self.table(table.get("parameters", {}), "plant.parameters").items():
            overrides[key] = self.number(val, f"plant.parameters.{key}")
        try:
            plant = build_model(name, **overrides)
        except InputError as exc:  # build_model names the field (plant.parameters.<name>)
            raise exc.located(self.source) from None
        except TypeError as exc:
            raise self.error("plant.parameters", f"model {name!r} does not accept these parameters ({exc})") from None
        known = {str(s) for s in plant.parameters}
        for key in overrides:
            if key not in known:
                raise self.error(f"plant.parameters.{key}", f"model {name!r} has no such parameter{_hint(key, known)}; parameters: {', '.join(sorted(known))}")
        if label is not None or description:
            plant = dataclasses.replace(plant, name=label or plant.name, description=description or plant.description)
        return plant, label or plant.name

    # ----------------------------------------------------------- [reference]
    def references(self, value: Any, plant: MultiChannelPlant, params: dict) -> tuple:
        table = self.table(value, "reference")
        self.keys(table, REFERENCE_KEYS, "reference")
        m = len(plant.channels)
        y = table.get("y", "0")
        items = y if isinstance(y, list) else [y] * m
        field = "reference.y"
        if isinstance(y, list) and len(y) != m:
            raise self.error(field, f"has {len(y)} entries; the plant has {m} channel(s), so y needs 1 string or {m}")
        names = dict(params, t=TIME)
        return tuple(
            parse_expression(self.expression(e, f"{field}[{j}]" if isinstance(y, list) else field), names,
                             field=f"{field}[{j}]" if isinstance(y, list) else field, source=self.source)
            for j, e in enumerate(items)
        )

    def expression(self, value: Any, field: str):
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise self.error(field, f"expected an expression string, got {_kind(value)}")
        return value

    # ----------------------------------------------------------- settings tables
    def settings(self, section: str, cls: type, value: Any, plant: MultiChannelPlant):
        """A settings table checked against its declaration (`symbolic.problem.schema`) and the plant."""
        table = self.table(value, section)
        declared = {s.name: s for s in schema.specs(cls)}
        self.keys(table, list(declared), section)
        table = validation.upgrade(cls, table, self.source)  # old spellings, with a FutureWarning
        values = {}
        for key, val in table.items():
            spec = declared[key]
            if spec.per == "disturbances":  # the strings are kept; `disturbances` parses them
                values[key] = self.disturbance_texts(spec.field, val, plant)
                continue
            values[key] = validation.convert(spec, val, self.source)
            if spec.per is not None:
                values[key] = self.plant_length(spec, values[key], plant, isinstance(validation.plain(val), (list, tuple)))
        check = getattr(cls, "cross_check", None)
        broken = check(values) if check is not None else None
        if broken is not None:
            raise self.error(*broken)
        return cls(**values)

    def plant_length(self, spec, value: tuple, plant: MultiChannelPlant, is_list: bool) -> tuple:
        """Lengths that follow the plant (``spec.per``): gains per step, x0 per state, limits per input."""
        field = spec.field
        if spec.per == "steps":
            n = max(plant.orders)
            if len(value) not in (1, n):
                raise self.error(field, f"has {len(value)} entries; give one number or a list of {n} (one per backstepping step)")
            return value
        if spec.per == "states":
            if not is_list or len(value) != len(plant.states):
                raise self.error(field, f"needs a list of {len(plant.states)} numbers, one per physical state ({', '.join(map(str, plant.states))})")
            return value
        m = len(plant.inputs)  # per input
        if len(value) not in (1, m):
            raise self.error(field, f"has {len(value)} entries; give one number or a list of {m} (one per input)")
        return value * m if len(value) == 1 else value

    def disturbance_texts(self, field: str, value: Any, plant: MultiChannelPlant) -> tuple:
        """``simulation.disturbance``: one expression string per disturbance input (parsed by `disturbances`)."""
        m = len(plant.disturbances)
        items = value if isinstance(value, list) else [value] * m
        if isinstance(value, list) and len(value) != m:
            raise self.error(field, f"has {len(value)} entries; the plant has {m} disturbance input(s), so give 1 string or {m}")
        return tuple(_expression_text(self.expression(v, f"{field}[{k}]" if isinstance(value, list) else field)) for k, v in enumerate(items))

    def disturbances(self, value: Any, plant: MultiChannelPlant, params: dict) -> tuple:
        texts = self.table(value, "simulation").get("disturbance")
        m = len(plant.disturbances)
        if texts is None:
            return (sp.S.Zero,) * m
        names = {str(s): s for s in plant.states}
        names.update(params)
        names["t"] = TIME
        items = texts if isinstance(texts, list) else [texts] * m
        fields_ = [f"simulation.disturbance[{k}]" if isinstance(texts, list) else "simulation.disturbance" for k in range(m)]
        return tuple(parse_expression(e, names, field=f, source=self.source) for e, f in zip(items, fields_))


def _expression_text(value: Union[str, int, float]) -> str:
    return value if isinstance(value, str) else repr(value)


_hint = validation.did_you_mean
_kind = validation.kind_of


__all__ = ["SECTIONS", "PLANT_KEYS", "CHANNEL_KEYS", "REFERENCE_KEYS"]
