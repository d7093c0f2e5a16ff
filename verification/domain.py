"""Input gains on the state domain: is every ``g_i`` bounded away from zero? (rows G0, G1).

The backstepping law divides by ``g_i`` (Eqs. (21)-(25)), so a gain that vanishes
somewhere in the region the loop can visit makes ``u*`` unbounded there. The
domain is ``[plant.domain]`` when the problem declares it (one ``[lo, hi]`` per
state), else what the problem implies: every state within
``|x_i| <= simulation.divergence_bound`` (a run stops beyond it), and
``0 <= t <= simulation.duration``.

Proof by interval arithmetic (outward bounds of ``+ - * /``, integer and real
powers, ``sin cos exp log sqrt tanh atan Abs``) with bisection of the box:
a gain whose enclosure excludes 0 on every sub-box is *proven* nonzero. A gain
whose expression uses a function outside that list is only sampled, which is a
*conditional* pass. A sign change between two points (or an exact zero) is a
counterexample, located by bisection and reported with the point.

SymPy is not imported: the expression trees held by the problem are walked by
their class names, so this module stays numbers-only.
"""
from __future__ import annotations

import math
import random
from typing import Optional

from .findings import Finding, fmt

Box = dict  # name -> (lo, hi)

#: Sub-boxes examined per gain before giving up the proof (bisection budget).
MAX_BOXES = 4000


class Unsupported(Exception):
    """An expression node the interval evaluator does not know."""


def _mul(a, b):
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    p = [0.0 if math.isnan(v) else v for v in p]  # 0 * inf inside an enclosure
    return min(p), max(p)


def _sin(a):
    lo, hi = a
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= 2 * math.pi:
        return -1.0, 1.0
    vals = [math.sin(lo), math.sin(hi)]
    k = math.ceil((lo - math.pi / 2) / math.pi)
    while k * math.pi + math.pi / 2 <= hi:
        vals.append(1.0 if k % 2 == 0 else -1.0)
        k += 1
    return min(vals) - 1e-15, max(vals) + 1e-15


def _mono(f, a):
    return f(a[0]), f(a[1])


def _pow(a, e):
    lo, hi = a
    if float(e).is_integer():
        n = int(e)
        if n >= 0:
            cands = [lo ** n, hi ** n]
            if n % 2 == 0 and lo <= 0 <= hi:
                cands.append(0.0)
            return min(cands), max(cands)
        if lo <= 0 <= hi:
            return -math.inf, math.inf
        r = _pow(a, -n)
        return _mul((1.0, 1.0), (1 / r[1], 1 / r[0])) if r[0] > 0 else (1 / r[1], 1 / r[0])
    if lo < 0:
        raise Unsupported("real power of a possibly negative base")
    v = (lo ** e, hi ** e) if e > 0 else ((hi ** e if hi > 0 else math.inf), (lo ** e if lo > 0 else math.inf))
    return min(v), max(v)


_FUNCS = {
    "sin": _sin,
    "cos": lambda a: _sin((a[0] + math.pi / 2, a[1] + math.pi / 2)),
    "exp": lambda a: _mono(lambda v: math.exp(min(v, 709.0)), a),
    "tanh": lambda a: _mono(math.tanh, a),
    "atan": lambda a: _mono(math.atan, a),
    "log": lambda a: (_mono(math.log, a) if a[0] > 0 else (-math.inf, math.log(a[1]) if a[1] > 0 else -math.inf)),
    "Abs": lambda a: ((0.0 if a[0] <= 0 <= a[1] else min(abs(a[0]), abs(a[1]))), max(abs(a[0]), abs(a[1]))),
}


def enclose(expr, box: Box, values: dict) -> tuple:
    """An interval ``[lo, hi]`` containing ``expr`` for every point of ``box``.

    Parameters
    ----------
    expr : sympy.Expr
        The expression (walked by class name; SymPy is not imported).
    box : dict
        Symbol name -> ``(lo, hi)`` for the variables.
    values : dict
        Symbol name -> number for the fixed parameters.

    Returns
    -------
    tuple of float
        ``(lo, hi)``; may be infinite.

    Raises
    ------
    Unsupported
        For a node outside the supported set.
    """
    if getattr(expr, "is_Symbol", False):
        name = str(expr)
        if name in box:
            return box[name]
        if name in values:
            v = float(values[name])
            return v, v
        raise Unsupported(f"free symbol {name}")
    if getattr(expr, "is_number", False):
        v = complex(expr)
        if v.imag != 0:
            raise Unsupported("complex constant")
        return v.real, v.real
    kind = type(expr).__name__
    args = expr.args
    if kind == "Add":
        lo = hi = 0.0
        for a in args:
            al, ah = enclose(a, box, values)
            lo, hi = lo + al, hi + ah
        return lo, hi
    if kind == "Mul":
        acc = (1.0, 1.0)
        for a in args:
            acc = _mul(acc, enclose(a, box, values))
        return acc
    if kind == "Pow":
        base, ex = args
        if not getattr(ex, "is_number", False):
            raise Unsupported("symbolic exponent")
        return _pow(enclose(base, box, values), float(ex))
    if kind in _FUNCS and len(args) == 1:
        return _FUNCS[kind](enclose(args[0], box, values))
    raise Unsupported(kind)


def _value(expr, point: dict, values: dict) -> float:
    try:
        lo, hi = enclose(expr, {k: (v, v) for k, v in point.items()}, values)
        return 0.5 * (lo + hi)
    except Unsupported:
        subs = {s: point.get(str(s), values.get(str(s))) for s in expr.free_symbols}
        return float(expr.subs(subs))


def _split(box: Box) -> tuple:
    name = max(box, key=lambda k: box[k][1] - box[k][0])
    lo, hi = box[name]
    mid = 0.5 * (lo + hi)
    return {**box, name: (lo, mid)}, {**box, name: (mid, hi)}


def _zero_between(expr, a: dict, b: dict, values: dict) -> dict:
    fa = _value(expr, a, values)
    for _ in range(80):
        m = {k: 0.5 * (a[k] + b[k]) for k in a}
        fm = _value(expr, m, values)
        if fm == 0:
            return m
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return {k: 0.5 * (a[k] + b[k]) for k in a}


def _search_zero(expr, box: Box, center: dict, values: dict, seed: int = 0) -> Optional[dict]:
    """A point of ``box`` where ``expr`` vanishes: sign changes along the axes through ``center``, then random pairs."""
    names = list(box)
    if not names:
        return None
    f0 = _value(expr, center, values)
    if f0 == 0:
        return dict(center)
    for name in names:
        lo, hi = box[name]
        for direction in (1.0, -1.0):
            end = hi if direction > 0 else lo
            span = abs(end - center[name])
            if span <= 0:
                continue
            prev = dict(center)
            for s in [span * 10 ** (-k / 4) for k in range(48, -1, -1)]:
                cur = {**center, name: center[name] + direction * s}
                fc = _value(expr, cur, values)
                if fc == 0 or (fc > 0) != (f0 > 0):
                    return cur if fc == 0 else _zero_between(expr, prev, cur, values)
                prev = cur
    rng = random.Random(seed)
    for _ in range(500):
        cur = {k: rng.uniform(*box[k]) for k in names}
        fc = _value(expr, cur, values)
        if fc == 0 or (fc > 0) != (f0 > 0):
            return cur if fc == 0 else _zero_between(expr, center, cur, values)
    return None


def nonzero(expr, box: Box, center: dict, values: dict) -> tuple:
    """Decide whether ``expr`` is nonzero on ``box``.

    Parameters
    ----------
    expr : sympy.Expr
        The input gain.
    box : dict
        Variable name -> ``(lo, hi)`` (only variables of ``expr`` matter).
    center : dict
        A point of the box (the initial state) where the search starts.
    values : dict
        Fixed parameter values.

    Returns
    -------
    tuple
        ``("proven", (lo, hi))`` with an enclosure of ``|expr|`` bounded away from
        zero, ``("vanishes", point)``, or ``("sampled", None)`` when neither a
        proof nor a zero was found.
    """
    names = {str(s) for s in expr.free_symbols} - set(values)
    sub = {k: box[k] for k in box if k in names}
    pt = {k: min(max(center.get(k, 0.5 * sum(sub[k])), sub[k][0]), sub[k][1]) for k in sub}
    zero = _search_zero(expr, sub, pt, values)
    if zero is not None:
        return "vanishes", zero
    try:
        stack, done, low = [sub], 0, math.inf
        while stack:
            b = stack.pop()
            lo, hi = enclose(expr, b, values)
            done += 1
            if lo > 0 or hi < 0:
                low = min(low, lo if lo > 0 else -hi)
                continue
            if done > MAX_BOXES:
                return "sampled", None
            stack.extend(_split(b))
        return "proven", low
    except (Unsupported, OverflowError, ZeroDivisionError, ValueError):
        return "sampled", None


def domain_box(problem) -> tuple:
    """The state domain and where it comes from.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        Reads ``raw["plant"]["domain"]`` (validated by the loader),
        ``simulation.divergence_bound`` and ``simulation.duration``.

    Returns
    -------
    box : dict
        State name (and ``t``) -> ``(lo, hi)``.
    declared : bool
        Whether ``[plant.domain]`` gave it.
    """
    sim = problem.simulation
    r = float(sim.divergence_bound)
    names = [str(s) for s in problem.plant.states]
    raw = (getattr(problem, "raw", None) or {}).get("plant", {})
    dom = raw.get("domain") if isinstance(raw, dict) else None
    box = {n: (-r, r) for n in names}
    box["t"] = (0.0, float(sim.duration))
    if dom:
        for k, (lo, hi) in dom.items():
            box[k] = (float(lo), float(hi))
    return box, bool(dom)


def gain_findings(problem) -> list:
    """G0 (the domain used) and G1 (every ``g_i`` nonzero on it), necessary.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem; channel ``j``'s gain ``i`` is named ``plant.g[i]`` for one
        channel, ``plant.channel[j].g[i]`` for several.

    Returns
    -------
    list of Finding
        G0 (info), then one G1 row per non-constant gain (constant gains are
        checked by the loader) and one summary G1 row when all are constant.
    """
    box, declared = domain_box(problem)
    states = [str(s) for s in problem.plant.states]
    x0 = problem.simulation.x0 or (0.0,) * len(states)
    center = dict(zip(states, map(float, x0)))
    center["t"] = 0.0
    r = problem.simulation.divergence_bound
    where = ("[plant.domain]: " + ", ".join(f"{k} in [{fmt(box[k][0])}, {fmt(box[k][1])}]" for k in states)) if declared else \
        f"implied: |x_i| <= simulation.divergence_bound = {fmt(r)} for every state (no [plant.domain] given)"
    out = [Finding("G0", "info", None, where, None, "(21)-(25)", "report-only", f"state domain {where}")]
    chans = problem.plant.channels
    constant = True
    for j, ch in enumerate(chans):
        values = {str(k): float(v) for k, v in (ch.parameters or {}).items()}
        for i, g in enumerate(ch.g):
            if getattr(g.subs(ch.parameters) if ch.parameters else g, "is_number", False):
                continue
            constant = False
            fld = f"plant.g[{i}]" if len(chans) == 1 else f"plant.channel[{j}].g[{i}]"
            status, info = nonzero(g, box, center, values)
            if status == "vanishes":
                pt = ", ".join(f"{k} = {fmt(v)}" for k, v in info.items())
                out.append(Finding(f"G1.{fld}", "fail", 0.0, f"{fld} = {g} != 0 on the domain", None, "(21)-(25)", "necessary",
                                   f"{fld} = {g} vanishes at {pt}, inside the domain: u* divides by it there; restrict [plant.domain] or change the model"))
            elif status == "proven":
                out.append(Finding(f"G1.{fld}", "pass", info, f"|{fld}| >= {fmt(info)} on the domain", info, "(21)-(25)", "necessary",
                                   f"{fld} = {g} is proven nonzero on the domain (interval arithmetic: |g| >= {fmt(info)})"))
            else:
                out.append(Finding(f"G1.{fld}", "conditional", None, f"{fld} = {g} != 0 on the domain", None, "(21)-(25)", "necessary",
                                   f"{fld} = {g} is nonzero at every point sampled but not proven (no interval enclosure); declare a smaller [plant.domain]"))
    if constant:
        out.append(Finding("G1", "pass", None, "g_i constant and nonzero", None, "(21)-(25)", "necessary", "every input gain g_i is a nonzero constant"))
    return out


__all__ = ["enclose", "nonzero", "domain_box", "gain_findings", "Unsupported", "MAX_BOXES"]
