"""A problem as plain JSON data and back, for workers on other machines (Dask).

A batch sends its problem to remote workers. Pickle would let whoever can write to the
wire run code on every worker, and the TOML file form exists only for problems read
from a file (a `Problem` built in Python has none). This form is a tree of JSON values
that `problem_from_wire` rebuilds through a whitelist, like the expression parser:

* expressions: ``{"o": "Add", "x": [...]}`` for the operations and functions of
  `OPERATIONS` only, ``{"s": name, "a": {assumption: bool}}`` for symbols (SymPy's
  assumption names only), exact numbers (``{"i": "12"}``, ``{"q": ["1", "3"]}``) and
  floats by their exact binary value (``{"f": [sign, mantissa hex, exponent, bits], "p": precision}``);
* containers: ``{"t": [...]}`` for tuples, ``{"m": [[key, value], ...]}`` for mappings;
* dataclasses: ``{"dc": name, "v": {field: value}}`` for the classes of `CLASSES` only,
  rebuilt by calling the class, so every plant and setting is validated again as if
  it were read from a file.

Nothing in a document is evaluated: no `eval`, no `sympify` of text, no pickle.
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import sympy as sp
from sympy.core.assumptions import _assume_defined

from ..errors import InputError
from .plant import MultiChannelPlant, StrictFeedbackPlant
from .definition import Problem
from .settings import ControllerSettings, ObserverSettings, SimulationSettings, TriggerSettings

#: Format tag of a document.
FORMAT = "ftcontrol-problem-1"
#: Operations and functions a document may contain, by SymPy class name.
OPERATIONS = {
    "Add": sp.Add, "Mul": sp.Mul, "Pow": sp.Pow,
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log,
    "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "asin": sp.asin, "acos": sp.acos, "atan": sp.atan,
    "atan2": sp.atan2, "Abs": sp.Abs, "sign": sp.sign, "Max": sp.Max, "Min": sp.Min,
}
#: Named constants a document may contain.
CONSTANTS = {"pi": sp.pi, "E": sp.E}
#: Dataclasses a document may contain (rebuilt by calling them: validated again).
CLASSES = {c.__name__: c for c in (Problem, MultiChannelPlant, StrictFeedbackPlant, ControllerSettings, ObserverSettings,
                                    TriggerSettings, SimulationSettings)}
#: Deepest nesting a document may have (a problem is about 30 deep).
MAX_NESTING = 400


def _patched_sig():
    from ..design.patch import PatchedSig

    return PatchedSig


# ------------------------------------------------------------------ writing
def problem_to_wire(problem: Problem) -> str:
    """The problem as JSON text (deterministic: equal problems give equal text).

    Parameters
    ----------
    problem : Problem
        Read from a file or built in Python.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        For an expression node or a value this form cannot hold (named).
    """
    doc = {"format": FORMAT, "problem": _encode(problem, "problem")}
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _encode(value: Any, where: str):
    if isinstance(value, sp.Basic):
        return _expr(value, where)
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"nf": repr(value)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        name = type(value).__name__
        if name not in CLASSES:
            raise ValueError(f"{where}: a {name} cannot be sent to a worker")
        return {"dc": name, "v": {f.name: _encode(getattr(value, f.name), f"{where}.{f.name}") for f in dataclasses.fields(value)
                                  if f.init}}
    if isinstance(value, (tuple, list)):
        return {"t": [_encode(v, f"{where}[{k}]") for k, v in enumerate(value)]}
    if isinstance(value, dict) or hasattr(value, "items"):
        return {"m": [[_encode(k, f"{where} key"), _encode(v, f"{where}[{k}]")] for k, v in value.items()]}
    raise ValueError(f"{where}: a {type(value).__name__} cannot be sent to a worker")


def _expr(e: sp.Basic, where: str):
    stack_out: list = []
    # Iterative post-order walk: deep expressions must not hit the recursion limit.
    todo = [(e, False)]
    while todo:
        node, done = todo.pop()
        if not done and node.args and not node.is_Atom:
            todo.append((node, True))
            todo.extend((a, False) for a in reversed(node.args))
            continue
        args = [stack_out.pop() for _ in node.args][::-1] if done else []
        stack_out.append(_node(node, args, where))
    return stack_out[0]


def _node(node: sp.Basic, args: list, where: str):
    if isinstance(node, sp.Symbol) and not isinstance(node, sp.Dummy):
        given = getattr(node, "_assumptions_orig", None)  # the flags it was made with (srepr shows these)
        flags = given if given is not None else node.assumptions0
        return {"s": node.name, "a": {k: bool(v) for k, v in sorted(flags.items()) if v is not None}}
    if isinstance(node, sp.Integer):
        return {"i": str(int(node))}
    if isinstance(node, sp.Rational):
        return {"q": [str(node.p), str(node.q)]}
    if isinstance(node, sp.Float):
        sign, man, exp, bc = node._mpf_
        return {"f": [int(sign), hex(int(man)), int(exp), int(bc)], "p": int(node._prec)}
    for name, const in CONSTANTS.items():
        if node == const:
            return {"c": name}
    name = type(node).__name__
    if name in OPERATIONS or name == "PatchedSig":
        return {"o": name, "x": args}
    raise ValueError(f"{where}: the expression node {name} ({str(node)[:40]}) cannot be sent to a worker")


# ------------------------------------------------------------------ reading
def problem_from_wire(text: str, source: str = "<batch problem>") -> Problem:
    """Rebuild a problem from `problem_to_wire` text, through the whitelist.

    Parameters
    ----------
    text : str
    source : str
        Named in errors.

    Returns
    -------
    Problem

    Raises
    ------
    InputError
        For text that is not such a document, a node or class outside the whitelist,
        or a plant or setting that fails validation.
    """
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError("problem", f"not a problem document ({type(exc).__name__}: {str(exc)[:80]})", source) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError("problem", f"not a {FORMAT} document", source)
    try:
        problem = _decode(doc.get("problem"), 0)
    except InputError as exc:
        raise exc.located(source) from None
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise InputError("problem", f"malformed document ({type(exc).__name__}: {str(exc)[:120]})", source) from None
    if not isinstance(problem, Problem):
        raise InputError("problem", "the document does not hold a problem", source)
    return problem


def _decode(v: Any, depth: int):
    if depth > MAX_NESTING:
        raise ValueError(f"nested more than {MAX_NESTING} deep")
    if v is None or isinstance(v, (bool, str, int, float)):
        return v
    if isinstance(v, list) or not isinstance(v, dict):
        raise ValueError(f"unexpected {type(v).__name__}")
    if "t" in v:
        return tuple(_decode(x, depth + 1) for x in v["t"])
    if "m" in v:
        return {_decode(k, depth + 1): _decode(x, depth + 1) for k, x in v["m"]}
    if "nf" in v:
        if v["nf"] not in ("inf", "-inf"):
            raise ValueError(f"bad number {v['nf']!r}")
        return float(v["nf"])
    if "dc" in v:
        cls = CLASSES.get(v["dc"])
        if cls is None:
            raise ValueError(f"class {str(v['dc'])[:40]!r} is not allowed")
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        fields = {k: _decode(x, depth + 1) for k, x in v["v"].items() if k in names}
        return cls(**fields)
    return _decode_expr(v)


def _decode_expr(tree: dict) -> sp.Expr:
    # Iterative, like the writer: a deep expression is rebuilt without recursion.
    out: list = []
    todo = [(tree, False)]
    while todo:
        node, done = todo.pop()
        if not isinstance(node, dict):
            raise ValueError("an expression node must be an object")
        if "o" in node and not done:
            todo.append((node, True))
            todo.extend((a, False) for a in reversed(node["x"]))
            continue
        if "o" in node:
            args = [out.pop() for _ in node["x"]][::-1]
            out.append(_operation(node["o"], args))
        else:
            out.append(_atom(node))
    return out[0]


def _operation(name: str, args: list) -> sp.Expr:
    if name == "PatchedSig":
        return _patched_sig()(*args)
    make = OPERATIONS.get(name)
    if make is None:
        raise ValueError(f"operation {str(name)[:40]!r} is not allowed")
    return make(*args, evaluate=False)


def _atom(node: dict) -> sp.Expr:
    if "s" in node:
        name, assumptions = node["s"], node.get("a", {})
        if not isinstance(name, str) or not all(k in _assume_defined and isinstance(b, bool) for k, b in assumptions.items()):
            raise ValueError("a symbol needs a name and SymPy assumption flags")
        return sp.Symbol(name, **assumptions)
    if "i" in node:
        return sp.Integer(int(str(node["i"]), 10))
    if "q" in node:
        p, q = node["q"]
        return sp.Rational(int(str(p), 10), int(str(q), 10))
    if "f" in node:
        sign, man, exp, bc = node["f"]
        return sp.Float._new((int(sign), int(str(man), 16), int(exp), int(bc)), int(node["p"]))
    if "c" in node:
        if node["c"] not in CONSTANTS:
            raise ValueError(f"constant {str(node['c'])[:40]!r} is not allowed")
        return CONSTANTS[node["c"]]
    raise ValueError(f"unknown node {sorted(node)[:3]}")


__all__ = ["problem_to_wire", "problem_from_wire", "FORMAT", "OPERATIONS", "CONSTANTS", "CLASSES"]
