"""Set-up check: every expression of a problem is finite where its run starts.

A term that is singular or outside its domain where the run starts (``1/x1`` with
``x1(0) = 0``, ``log(x1)`` or ``sqrt(x1)`` at ``x1(0) <= 0``, ``atan2(0, 0)``,
``acos(2*x1)`` with ``|2 x1(0)| > 1``, a reference ``1/t``, a gain singular at ``x0``)
makes the first tick of the compiled loop non-finite. It is refused here, before
anything is derived or compiled, naming the user's field and the point:

* `check_problem`: at ``t = 0``, ``x = x0`` (SymPy, exact: ``atan2(0, 0)`` is NaN,
  ``log(-0.2)`` complex, ``1/0`` complex infinity; a value beyond the double range
  counts as not finite) every plant term ``f_i``, ``g_i`` of every channel, the
  reference ``y_r`` and its derivatives up to the channel order ``n`` (the law uses
  them, Eq. (25)), and every ``simulation.disturbance`` entry. A gain that is zero at
  ``x0`` is refused too: ``u*`` divides by it (Eq. (25)). Where the problem declares
  ``[plant.domain]``, ``f_i`` and ``g_i`` are also evaluated at ``t = 0`` on a grid
  of the box (corners included; CasADi, as the loop evaluates them) and the
  reference on a grid of ``[0, duration]``: a **sampled check, not a proof** (no
  sample non-finite does not make a term finite on the box; `verification.domain`
  proves gains nonzero by interval arithmetic).
* `check_law`: the derived law of one channel at ``t = 0``, ``x0`` with ``Dhat = 0``
  (errors ``e_i``, virtual controls ``alpha_i``, then ``u*``), after the derivation
  and before compilation, for a singularity the derivation introduced (the paper's
  ``singularity = "raw"`` law at ``e_1(0) = 0``, errata R5).

Each refusal is an `InputError` (exit code 2), e.g. ``plant.f[0]: '1/x1' is not
finite at x1 = 0 (x0, t = 0): zoo``.
"""
from __future__ import annotations

import itertools
import math
from typing import Iterable, Optional, Sequence

import numpy as np
import sympy as sp

from ..errors import InputError

#: At most this many grid points of ``[plant.domain]`` per check (the grid's
#: points per state shrink with the number of declared states to stay below it).
MAX_DOMAIN_POINTS = 4096
#: Points per axis of the domain grid at most (5 includes the midpoint of a box).
GRID_PER_AXIS = 5
#: Samples of ``[0, duration]`` for the reference.
REFERENCE_SAMPLES = 1001


def _show(expr) -> str:
    return sp.sstr(expr).replace("Abs(", "abs(")


def _value(expr: sp.Expr, subs: dict) -> Optional[str]:
    """``None`` if ``expr`` at ``subs`` is a finite real double, else what it is (``"zoo"``, ``"nan"``, ``"0.45*I"``)."""
    v = sp.N(sp.sympify(expr, strict=True).xreplace(subs))  # a SymPy tree from the parser, never text
    if v.is_extended_real and v.is_finite:
        try:
            if math.isfinite(float(v)):
                return None
        except (TypeError, ValueError, OverflowError):
            pass
        return f"{sp.sstr(v)} (beyond the double range)"
    if v is sp.zoo or v in (sp.oo, -sp.oo):
        return "infinite (a division by zero or a pole)"
    if v is sp.nan:
        return "undefined (nan)"
    return f"complex ({sp.sstr(v)}), outside the real domain of the function"


def _point(names: Sequence, values: Sequence[float]) -> str:
    return ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, values))


def _channel_field(kind: str, i: int, j: int, channels: int) -> str:
    return f"plant.{kind}[{i}]" if channels == 1 else f"plant.channel[{j}].{kind}[{i}]"


def _reference_field(j: int, channels: int) -> str:
    return "reference.y" if channels == 1 else f"reference.y[{j}]"


def _start(problem) -> tuple:
    plant = problem.plant
    x0 = problem.simulation.x0 or (0.0,) * len(plant.states)
    params = {p: sp.Float(float(v)) for p, v in dict(plant.parameters).items()}
    subs = {plant.time: sp.Float(0.0), **params, **{s: sp.Float(float(v)) for s, v in zip(plant.states, x0)}}
    return plant, tuple(float(v) for v in x0), subs


def _terms(problem) -> Iterable[tuple]:
    """``(field, kind, expr)`` of every plant term, channel by channel."""
    plant = problem.plant
    m = len(plant.channels)
    for j, ch in enumerate(plant.channels):
        for kind in ("f", "g"):
            for i, expr in enumerate(getattr(ch, kind)):
                yield _channel_field(kind, i, j, m), kind, expr


def check_problem(problem) -> None:
    """Refuse a plant term, reference or disturbance that is not finite where the run starts.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        At ``t = 0``, ``x = simulation.x0`` (zeros when absent), nominal parameters;
        on ``[plant.domain]`` grid points too when it is declared.

    Raises
    ------
    InputError
        Naming the field (``plant.f[0]``, ``plant.channel[1].g[0]``, ``reference.y``,
        ``simulation.disturbance[0]``), the term, the point and the value.
    """
    plant, x0, subs = _start(problem)
    src = problem.source
    at = f"{_point(plant.states, x0)} (x0, t = 0)"
    for fld, kind, expr in _terms(problem):
        bad = _value(expr, subs)
        if bad is not None:
            raise InputError(fld, f"'{_show(expr)}' is not finite at {at}: {bad}. Allowed: terms finite at the initial "
                                  "state; change simulation.x0 or the term", src)
        if kind == "g" and sp.N(sp.sympify(expr, strict=True).xreplace(subs)) == 0:
            raise InputError(fld, f"'{_show(expr)}' is 0 at {at}: u* divides by the input gain (Eq. (25)). Allowed: "
                                  "a gain nonzero at the initial state; change simulation.x0 or the term", src)
    for j, (ch, ref) in enumerate(zip(plant.channels, problem.references)):
        for order in range(ch.n + 1):
            expr = sp.diff(ref, plant.time, order) if order else ref
            bad = _value(expr, subs)
            if bad is not None:
                what = f"its derivative of order {order} ('{_show(expr)}', used by u*, Eq. (25))" if order else "it"
                raise InputError(_reference_field(j, len(plant.channels)), f"'{_show(ref)}': {what} is not finite at t = 0: "
                                 f"{bad}. Allowed: a reference with {ch.n} finite derivative(s) at t = 0", src)
    for k, expr in enumerate(problem.disturbance_exprs):
        bad = _value(expr, subs)
        if bad is not None:
            raise InputError(f"simulation.disturbance[{k}]", f"'{_show(expr)}' is not finite at {at}: {bad}", src)
    _check_domain(problem)
    _check_reference_horizon(problem)


def _domain_points(problem) -> tuple:
    """``(names of the declared states, grid points (rows of all states))`` of ``[plant.domain]``, or ``((), None)``."""
    plant, x0, _ = _start(problem)
    raw = (getattr(problem, "raw", None) or {}).get("plant", {})
    dom = raw.get("domain") if isinstance(raw, dict) else None
    if not dom:
        return (), None
    names = [str(s) for s in plant.states]
    axes = [k for k in names if k in dom]
    per = GRID_PER_AXIS
    while per > 2 and per ** len(axes) > MAX_DOMAIN_POINTS:
        per -= 1
    grids = [np.linspace(float(dom[k][0]), float(dom[k][1]), per) for k in axes]
    points = []
    for combo in itertools.islice(itertools.product(*grids), MAX_DOMAIN_POINTS):
        row = list(x0)
        for k, v in zip(axes, combo):
            row[names.index(k)] = float(v)
        points.append(row)
    return tuple(axes), np.asarray(points, dtype=float)


def _check_domain(problem) -> None:
    axes, points = _domain_points(problem)
    if points is None:
        return
    from ..codegen.laws import expr_function
    from ..codegen.convert import ConversionError

    plant = problem.plant
    for fld, _kind, expr in _terms(problem):
        try:
            fn = expr_function("term", [expr], {"t": [plant.time], "x": list(plant.states)}, plant.parameters)
        except ConversionError:
            continue  # reported where the law is converted, with its own message
        vals = np.asarray(fn.map(points.shape[0])(np.zeros((1, points.shape[0])), points.T), dtype=float).ravel()
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            pt = points[bad[0]]
            raise InputError(fld, f"'{_show(expr)}' is not finite at {_point(plant.states, pt)} (t = 0), a grid point of "
                                  f"[plant.domain] ({vals[bad[0]]}); this is a sampled check of {points.shape[0]} points, not a "
                                  "proof. Allowed: terms finite on the declared domain; shrink [plant.domain] or change the term",
                             problem.source)


def _check_reference_horizon(problem) -> None:
    """The reference at `REFERENCE_SAMPLES` times of ``[0, duration]`` (sampled, not a proof)."""
    from ..codegen.laws import expr_function
    from ..codegen.convert import ConversionError

    plant = problem.plant
    ts = np.linspace(0.0, float(problem.simulation.duration), REFERENCE_SAMPLES)
    for j, ref in enumerate(problem.references):
        if not (ref.free_symbols & {plant.time}):
            continue
        try:
            fn = expr_function("ref", [ref], {"t": [plant.time]}, plant.parameters)
        except ConversionError:
            continue
        vals = np.asarray(fn.map(ts.size)(ts[None, :]), dtype=float).ravel()
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            raise InputError(_reference_field(j, len(plant.channels)), f"'{_show(ref)}' is not finite at t = {ts[bad[0]]:.6g} s "
                             f"({vals[bad[0]]}), a sample of [0, simulation.duration] ({ts.size} samples; a sampled check, not "
                             "a proof). Allowed: a reference finite over the run", problem.source)


def check_law(functions, x0: Sequence[float], channel: str, source: Optional[str] = None, states: Sequence = ()) -> None:
    """Refuse a derived law of one channel that is not finite at ``t = 0``, ``x0``, ``Dhat = 0``.

    Parameters
    ----------
    functions : symbolic.codegen.laws.LawFunctions
        The channel's law (errors, virtual controls, ``u*``).
    x0 : sequence of float
        The channel's states at ``t = 0``.
    channel : str
        The channel's name, for the message.
    source : str, optional
        The problem file.
    states : sequence, optional
        The channel's state names, for the message.

    Raises
    ------
    InputError
        Field ``u_star``, naming the first term that is not finite (``e_i``,
        ``alpha_i``, then ``u*``) and the point.
    """
    x = np.asarray(x0, dtype=float)
    args = [0.0, x, 0.0]
    if int(functions.n_filter):
        args.append(functions.filter_initial(0.0, x))
    errors = np.asarray(functions.errors(*args), dtype=float).ravel()
    alphas = [float(np.asarray(a(*args), dtype=float).ravel()[0]) for a in functions.alphas]
    terms = [("e_1", errors[0])]  # in the order of the recursion: e_1, alpha_1, e_2, alpha_2, ..., u*
    for i, a in enumerate(alphas):
        terms += [(f"alpha_{i + 1}", a), (f"e_{i + 2}", errors[i + 1])]
    terms.append(("u*", float(np.asarray(functions.u_star(*args), dtype=float).ravel()[0])))
    for name, value in terms:
        if not math.isfinite(value):
            at = _point(states or [f"x{k + 1}" for k in range(x.size)], x)
            raise InputError("u_star", f"the derived law of channel '{channel}' is not finite at {at} (x0, t = 0, Dhat = 0): its "
                                       f"term {name} is {value}, while every plant term and the reference are finite there, so the "
                                       "derivation introduced the singularity (e.g. controller.singularity = 'raw' at e_1(0) = 0, "
                                       "errata R5). Allowed: singularity = 'patched' or 'filter', or an x0 away from it", source)


__all__ = ["check_problem", "check_law", "MAX_DOMAIN_POINTS", "GRID_PER_AXIS", "REFERENCE_SAMPLES"]
