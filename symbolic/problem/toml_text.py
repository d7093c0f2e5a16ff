"""TOML text: the nesting guard before parsing, messages about a failed parse, and writing.

`tomllib` reads; this module writes the small subset a problem file needs (tables,
arrays of tables, strings, finite numbers, booleans, lists), so no TOML writer is a
dependency.
"""
from __future__ import annotations

import math
import re
from typing import Any, Mapping

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def toml_message(exc: Exception, text: str) -> str:
    """tomllib's message, plus the key it is about when it gives only a position ("Cannot overwrite a value").

    tomllib reports the position where the repeated value *ends*; the key is on that line
    or, for a value spanning lines, on the nearest line above that starts with ``key =``.

    Parameters
    ----------
    exc : Exception
        The ``tomllib.TOMLDecodeError``.
    text : str
        The TOML document that failed to parse.

    Returns
    -------
    str
        The message to show after "not valid TOML".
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


def dump_table(table: Mapping, path: tuple, lines: list) -> None:
    """Append the TOML lines of ``table`` to ``lines``: its values, then its subtables and arrays of tables.

    Parameters
    ----------
    table : mapping
        Tables, strings, finite numbers, booleans and lists of those.
    path : tuple
        The keys leading to ``table`` (``()`` for the document), for headers and messages.
    lines : list of str
        Where the lines go.

    Raises
    ------
    ValueError
        For a value TOML cannot hold, naming its dotted key.
    """
    simple = [(k, v) for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_array(v)]
    tables = [(k, v) for k, v in table.items() if isinstance(v, Mapping)]
    arrays = [(k, v) for k, v in table.items() if _is_table_array(v)]
    for key, value in simple:
        lines.append(f"{_key(key)} = {_value(value, '.'.join(map(str, (*path, key))))}")
    for key, value in tables:
        lines.extend(["", f"[{'.'.join(_key(p) for p in (*path, key))}]"])
        dump_table(value, (*path, key), lines)
    for key, value in arrays:
        for item in value:
            lines.extend(["", f"[[{'.'.join(_key(p) for p in (*path, key))}]]"])
            dump_table(item, (*path, key), lines)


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


__all__ = ["toml_message", "toml_nesting", "dump_table"]
