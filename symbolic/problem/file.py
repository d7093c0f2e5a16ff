"""TOML problem files: read them into a `Problem`, write them back atomically.

The schema is documented in ``docs/problem-file.md``. In short: a ``[plant]`` table
(a chain, several ``[[plant.channel]]`` chains, or a built-in ``model``), and the
optional tables ``[reference]``, ``[controller]``, ``[observer]``, ``[trigger]`` and
``[simulation]``, whose keys are the field names of the dataclasses in
`symbolic.problem.settings`.

Reading validates everything that is *structural*: key names (with a did-you-mean
hint), types (a boolean is not a number; an integer is a fine float), finiteness
(TOML accepts ``nan``, ``inf`` and ``1e400``; this loader does not), list lengths,
enumerations, and ranges without which nothing can run (``sample_time > 0``, a
delay that is a whole number of samples, ...). Ranges that are *gain conditions*
of the paper's theorems (``gamma1 < 1``, observer gain inequalities, ...) are left
to `verification`, which reports them as findings. Expression strings go through
the `symbolic.problem.expressions` whitelist parser; nothing in a file is ever executed.

Every error is an `InputError` naming the file and the dotted field
(``plant.f[1]``, ``controller.k1[2]``, ``simulation.x0``) and what is allowed.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import sympy as sp

from ..errors import InputError
from .expressions import parse_expression, validate_identifier
from ..files import atomic_write, special_file
from .plant import TIME, MultiChannelPlant, StrictFeedbackPlant
from .definition import Problem
from . import schema, validation
from .settings import SECTIONS as SETTINGS_SECTIONS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Largest problem file read, in bytes (a problem file is a few hundred bytes).
MAX_FILE_BYTES = 1_000_000
#: Deepest nesting of arrays and inline tables (a problem file uses at most 2).
MAX_TOML_NESTING = 16

SECTIONS = ("plant", "reference", *SETTINGS_SECTIONS)
PLANT_KEYS = ("name", "description", "model", "states", "input", "f", "g", "parameters", "channel", "domain")
CHANNEL_KEYS = ("name", "states", "input", "f", "g")
REFERENCE_KEYS = ("y",)

_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
_BUILTIN = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


# ---------------------------------------------------------------------- reading
def builtin_problems() -> tuple[str, ...]:
    """Names of the problem files shipped in ``symbolic/problem/builtin/``."""
    folder = Path(__file__).with_name("builtin")
    return tuple(sorted(p.stem for p in folder.glob("*.toml"))) if folder.is_dir() else ()


def load_problem(path_or_name: Union[str, os.PathLike]) -> Problem:
    """Read a problem file, or a built-in problem by name.

    Parameters
    ----------
    path_or_name : str or path-like
        A path to a ``.toml`` file, or the name of a built-in problem such as
        ``"manipulator"`` (see `builtin_problems`).

    Returns
    -------
    Problem
        The validated problem; ``source`` is the file's path.

    Raises
    ------
    InputError
        When the file cannot be read, is larger than ``MAX_FILE_BYTES``, is not
        UTF-8, or any field is invalid.
    """
    text_name = os.fspath(path_or_name)
    path = Path(text_name)
    looks_like_path = isinstance(path_or_name, os.PathLike) or path.suffix == ".toml" or os.sep in text_name or path.exists()
    if not looks_like_path:
        if not _BUILTIN.fullmatch(text_name) or text_name not in builtin_problems():
            raise InputError(
                "problem",
                f"no file {text_name!r} and no built-in problem of that name; built-in: {', '.join(builtin_problems()) or 'none'}",
            )
        path = Path(__file__).with_name("builtin") / f"{text_name}.toml"
    source = str(path)
    return loads_problem(_read_text(path, source), source=source)


def _read_text(path: Path, source: str) -> str:
    """The file's text: a regular file of at most `MAX_FILE_BYTES` bytes of UTF-8 (a BOM is dropped).

    A FIFO would block and ``/dev/zero`` never ends, so only regular files are opened,
    and never more than the limit is read (a file growing meanwhile cannot pass it).
    """
    kind = special_file(path)
    if kind:
        raise InputError("file", f"is {kind}; a problem file must be a regular file", source)
    try:
        if path.is_dir():
            raise InputError("file", "is a directory; give a .toml problem file", source)
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise InputError("file", f"is {size} bytes; a problem file may have at most {MAX_FILE_BYTES}", source)
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError("file", f"cannot be read ({exc.strerror or exc})", source) from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError("file", f"is more than {MAX_FILE_BYTES} bytes; a problem file may have at most {MAX_FILE_BYTES}", source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError("file", f"is not UTF-8 text (byte {exc.start} is {data[exc.start]:#04x}); save it as UTF-8", source) from None


def loads_problem(text: str, source: str = "<string>") -> Problem:
    """Build a `Problem` from the text of a TOML problem file.

    Parameters
    ----------
    text : str
        The TOML document.
    source : str
        Where it came from, for messages.

    Returns
    -------
    Problem
        The validated problem.

    Raises
    ------
    InputError
        Naming ``source`` and the dotted field.
    """
    if len(text) > MAX_FILE_BYTES:
        raise InputError("file", f"is {len(text)} characters; a problem file may have at most {MAX_FILE_BYTES}", source)
    text = text[1:] if text.startswith("\ufeff") else text  # a byte-order mark, as some editors write
    depth = toml_nesting(text)
    if depth > MAX_TOML_NESTING:
        raise InputError("toml", f"arrays or inline tables are nested {depth} deep; a problem file needs at most 2 and "
                                 f"{MAX_TOML_NESTING} are allowed", source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("toml", f"not valid TOML ({_toml_message(exc, text)})", source) from None
    problem = _Reader(source).problem(raw)
    from .setup_values import check_problem

    check_problem(problem)  # a term singular where the run starts is bad input, named at its field
    return problem


def _toml_message(exc: Exception, text: str) -> str:
    """tomllib's message, plus the key it is about when it gives only a position ("Cannot overwrite a value").

    tomllib reports the position where the repeated value *ends*; the key is on that line
    or, for a value spanning lines, on the nearest line above that starts with ``key =``.
    """
    msg = str(exc)
    if "overwrite a value" not in msg:
        return msg
    lines = text.splitlines()
    m = re.search(r"\(at line (\d+), column \d+\)", msg)
    k = int(m.group(1)) - 1 if m else len(lines) - 1
    for j in range(min(k, len(lines) - 1), -1, -1):
        key = re.match(r"\s*([A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*=", lines[j])
        if key:
            table = next((h.group(1).strip() for h in (re.match(r"\s*\[+([^\]]+)\]", ln) for ln in reversed(lines[:j])) if h), "")
            name = f"{table}.{key.group(1)}" if table else key.group(1)
            return f"the key {name!r} is given twice (again at line {j + 1}); {msg}"
    return msg


def toml_nesting(text: str) -> int:
    """Deepest nesting of arrays and inline tables in TOML text, by one pass over it.

    Strings and comments are skipped; a ``[table]`` or ``[[array]]`` header is not
    nesting. tomllib parses nesting recursively, so this is checked first.

    Parameters
    ----------
    text : str
        The TOML document.

    Returns
    -------
    int
        0 for a file of scalars, 1 for ``x = [1, 2]``, 2 for ``x = [[1], [2]]``.
    """
    depth = deepest = i = 0
    n = len(text)
    line_start = True
    while i < n:
        ch = text[i]
        if ch in "\"'":
            quote = text[i:i + 3] if text[i:i + 3] in ('"""', "'''") else ch
            i += len(quote)
            while i < n and text[i:i + len(quote)] != quote:
                i += 2 if (quote[0] == '"' and text[i] == "\\") else 1
            i += len(quote)
            line_start = False
            continue
        if ch == "#":
            while i < n and text[i] != "\n":
                i += 1
            continue
        if ch == "\n":
            line_start = True
        elif ch == "[" and depth == 0 and line_start:  # a table header: skip to its end
            while i < n and text[i] != "\n":
                i += 1
            continue
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
        if not ch.isspace():
            line_start = False
        i += 1
    return deepest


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


# ---------------------------------------------------------------------- writing
def problem_to_raw(problem: Problem) -> dict:
    """The file content of ``problem``: its ``raw`` plant and reference, current settings.

    The settings tables are regenerated from the dataclasses, so a problem changed
    with `Problem.replace` (a tuned controller, say) is written as it is now.

    Parameters
    ----------
    problem : Problem
        A problem read from a file (its ``raw`` must hold a ``plant`` table).

    Returns
    -------
    dict
        ``plant`` and ``reference`` (if present) copied from ``problem.raw``, then
        one table per settings section made by `settings_to_raw`.

    Raises
    ------
    ValueError
        If ``problem.raw`` has no ``plant`` table (a problem built in Python).
    """
    if "plant" not in problem.raw:
        raise ValueError(
            f"problem {problem.name!r} was not read from a file, so its plant has no file form; "
            "write the [plant] table by hand or start from a problem file"
        )
    raw = {key: problem.raw[key] for key in ("plant", "reference") if key in problem.raw}
    for section in SETTINGS_SECTIONS:
        raw[section] = settings_to_raw(getattr(problem, section))
    return raw


def revalidate(problem: Problem, source: str = "<override>") -> Problem:
    """Check a problem's settings again, exactly as if they came from a problem file.

    For settings changed in Python (``Problem.replace``, ``simulate(**overrides)``):
    every field is type- and range-checked by the same rules as the loader, and the
    disturbance expressions are parsed again from ``simulation.disturbance`` so that
    they can never disagree with it.

    Parameters
    ----------
    problem : Problem
        The problem to check (its plant is not re-read).
    source : str
        Named in error messages in place of a file.

    Returns
    -------
    Problem
        The problem with validated settings and fresh disturbance expressions.

    Raises
    ------
    InputError
        Naming the dotted field, e.g. ``trigger.sign``, and what is allowed.
    """
    reader = _Reader(source)
    plant = problem.plant
    params = {str(s): s for s in plant.parameters}
    sections = {}
    for section, cls in SETTINGS_SECTIONS.items():
        current = getattr(problem, section)
        if not isinstance(current, cls):
            raise InputError(section, f"expected a {cls.__name__}, got {type(current).__name__}", source)
        sections[section] = validate_settings(current, plant, source)
    disturbance_exprs = reader.disturbances(settings_to_raw(sections["simulation"]), plant, params)
    return dataclasses.replace(problem, disturbance_exprs=disturbance_exprs, **sections)


def validate_settings(settings, plant: MultiChannelPlant, source: str = "<override>"):
    """Check one settings object built in Python exactly as if it came from a problem file.

    Parameters
    ----------
    settings : ControllerSettings, ObserverSettings, TriggerSettings or SimulationSettings
        The object to check.
    plant : MultiChannelPlant
        The plant that lengths (gains per step, ``x0`` per state, ...) are checked against.
    source : str
        Named in error messages in place of a file.

    Returns
    -------
    settings dataclass
        A validated copy with plain Python values.

    Raises
    ------
    InputError
        Naming ``source``, the dotted field and what is allowed.
    """
    for section, cls in SETTINGS_SECTIONS.items():
        if isinstance(settings, cls):
            return _Reader(source).settings(section, cls, settings_to_raw(settings), plant)
    raise InputError("settings", f"expected one of {', '.join(c.__name__ for c in SETTINGS_SECTIONS.values())}, got {type(settings).__name__}", source)


def settings_to_raw(settings) -> dict:
    """A settings dataclass as a TOML table (``None`` fields are left out).

    Empty tuples are left out too; a one-element ``k1``, ``k2``, ``k3`` or
    ``disturbance`` is written as a scalar, other tuples as lists.

    Parameters
    ----------
    settings : dataclass instance
        One of the dataclasses of `symbolic.problem.settings`.

    Returns
    -------
    dict
        Field name to TOML-ready value.
    """
    out = {}
    for f in dataclasses.fields(settings):
        value = validation.plain(getattr(settings, f.name))
        if value is None or (isinstance(value, tuple) and not value):
            continue
        if isinstance(value, tuple):
            per = f.metadata.get("schema", {}).get("per")
            value = value[0] if len(value) == 1 and per in ("steps", "disturbances") else list(value)
        out[f.name] = value
    return out


def dump_problem(problem_or_raw: Union[Problem, Mapping[str, Any]]) -> str:
    """Serialise a problem (or a raw problem dict) as TOML text.

    Only tables, strings, finite numbers, booleans and lists of those are
    written; anything else raises `ValueError`.

    Parameters
    ----------
    problem_or_raw : Problem or mapping
        A `Problem` (converted with `problem_to_raw`) or an already raw dict.

    Returns
    -------
    str
        The TOML document, ending in a newline. It is not validated here
        (`write_problem` does that).

    Raises
    ------
    ValueError
        For a value TOML cannot hold, a non-finite float, or an argument that is
        neither a `Problem` nor a mapping.
    """
    raw = problem_to_raw(problem_or_raw) if isinstance(problem_or_raw, Problem) else problem_or_raw
    if not isinstance(raw, Mapping):
        raise ValueError(f"expected a Problem or a mapping, got {type(problem_or_raw).__name__}")
    lines: list[str] = []
    _dump_table(raw, (), lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def write_problem(path: Union[str, os.PathLike], problem_or_raw: Union[Problem, Mapping[str, Any]]) -> Path:
    """Write a problem file atomically (temporary file, then `os.replace`).

    The text is read back through `loads_problem` first, so an invalid problem
    is never written, and a crash leaves either the old file or the new one.

    Parameters
    ----------
    path : str or path-like
        Destination file; its directory is created if missing. An existing file is replaced.
    problem_or_raw : Problem or mapping
        What to write, as for `dump_problem`.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        If the text does not read back as a valid problem (nothing is written).
    ValueError
        As for `dump_problem`.
    """
    path = Path(path)
    text = dump_problem(problem_or_raw)
    loads_problem(text, source=str(path))
    atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))
    return path


def _dump_table(table: Mapping, path: tuple, lines: list) -> None:
    simple = [(k, v) for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_array(v)]
    tables = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
    arrays = [(k, v) for k, v in table.items() if _is_table_array(v)]
    for key, value in simple:
        lines.append(f"{_key(key)} = {_value(value, '.'.join(map(str, (*path, key))))}")
    for key, value in tables:
        lines.extend(["", f"[{'.'.join(_key(p) for p in (*path, key))}]"])
        _dump_table(value, (*path, key), lines)
    for key, value in arrays:
        for item in value:
            lines.extend(["", f"[[{'.'.join(_key(p) for p in (*path, key))}]]"])
            _dump_table(item, (*path, key), lines)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _key(key: Any) -> str:
    key = str(key)
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{where}: {value!r} is not finite and cannot be written")
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        if any(isinstance(v, Mapping) for v in value):
            raise ValueError(f"{where}: a list mixing tables and values cannot be written")
        return "[" + ", ".join(_value(v, f"{where}[{k}]") for k, v in enumerate(value)) + "]"
    raise ValueError(f"{where}: cannot write a {type(value).__name__} to TOML")


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


__all__ = [
    "load_problem",
    "loads_problem",
    "dump_problem",
    "write_problem",
    "problem_to_raw",
    "settings_to_raw",
    "revalidate",
    "validate_settings",
    "builtin_problems",
]
