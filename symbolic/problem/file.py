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
import os
import re
import sys
from pathlib import Path
from typing import Any, Mapping, Union

from ..errors import InputError
from ..files import atomic_write, special_file
from . import validation
from .definition import Problem
from .plant import MultiChannelPlant
from .reader import _Reader
from .settings import SECTIONS as SETTINGS_SECTIONS
from .toml_text import dump_table, toml_message, toml_nesting

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Largest problem file read, in bytes (a problem file is a few hundred bytes).
MAX_FILE_BYTES = 1_000_000
#: Deepest nesting of arrays and inline tables (a problem file uses at most 2).
MAX_TOML_NESTING = 16

_BUILTIN = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")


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
        raise InputError("toml", f"not valid TOML ({toml_message(exc, text)})", source) from None
    problem = _Reader(source).problem(raw)
    from .setup_values import check_problem

    check_problem(problem)  # a term singular where the run starts is bad input, named at its field
    return problem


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
    dump_table(raw, (), lines)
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
