"""Refuse plant and reference terms whose derivatives the backstepping law needs but lacks.

Backstepping (Eqs. (18)-(25)) differentiates ``alpha_i`` along the dynamics, so with
chain order ``n`` the law contains the derivatives of ``f_i`` and ``g_i`` up to order
``n - i`` (1-based ``i``; ``f_n`` and ``g_n`` are only evaluated) and those of ``y_r``
up to order ``n``. The command filter (``singularity = "filter"``) replaces
``alpha_i'`` and differentiates no plant term.

A term built from ``abs``, ``sign``, ``|x|^p`` or ``sig(x, p)`` of an argument that
can vanish is smooth except at that zero, where one derivative order is missing:

* ``sign(x)`` (``sig(x, 0)``): its derivative is ``2 DiracDelta(x)``;
* integer ``p >= 1`` of the wrong parity (``abs(x)``, ``sig(x, 2)``): the derivative of
  order ``p`` jumps at 0 and the next is a ``DiracDelta`` (SymPy returns ``sign`` and
  then ``DiracDelta``; the `symbolic.design.sig` rules return the jump and then silently 0);
* non-integer ``p`` (``sig(x, 0.5)``, ``abs(x)**0.6``): the derivative of order
  ``ceil(p)`` grows like ``|x|^(p - ceil(p))``, unbounded at 0.

(Even ``p`` for ``|x|^p`` and odd ``p`` for ``sig`` are polynomials and smooth.) Such a
term is refused when the law needs that order, naming the user's field; without this
check the fault surfaces later as a conversion error in ``u_star`` or ``alpha_i``, or
as a law that is unbounded at the zero. The check is structural and conservative:
``x**2*abs(x)`` (``C^2``) is refused when differentiated once, because only the
``abs`` factor is inspected; an argument SymPy proves nonzero (``abs(2 + x**2)``) is
accepted.
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping, Optional, Tuple

import sympy as sp

from ..errors import NonSmoothTermError
from ..design.sig import abspow, sig


def _show(expr: sp.Expr) -> str:
    """``expr`` as the problem file spells it (``abs``, not SymPy's ``Abs``)."""
    return sp.sstr(expr).replace("Abs(", "abs(")


def _candidates(node: sp.Expr) -> Optional[Tuple[sp.Expr, sp.Expr, str]]:
    """``(argument, exponent, family)`` of a non-smooth node, or ``None``.

    ``family`` is ``"abs"`` for ``|x|^p`` (smooth for even ``p``) and ``"sig"`` for
    ``|x|^p sgn(x)`` (smooth for odd ``p``).
    """
    if isinstance(node, sp.Abs):
        return node.args[0], sp.S.One, "abs"
    if isinstance(node, sp.Pow) and isinstance(node.base, sp.Abs):
        return node.base.args[0], node.exp, "abs"
    if isinstance(node, abspow):
        return node.args[0], node.args[1], "abs"
    if isinstance(node, sig):
        return node.args[0], node.args[1], "sig"
    if isinstance(node, sp.sign):
        return node.args[0], sp.S.Zero, "sig"
    return None


def _defect_order(p: float, family: str) -> Optional[int]:
    """The lowest derivative order missing at the zero of the argument, ``None`` if smooth."""
    if float(p).is_integer() and p >= 0:
        k = int(p)
        if (family == "abs" and k % 2 == 0) or (family == "sig" and k % 2 == 1):
            return None
        return max(k, 1)
    return max(math.ceil(p), 1)


def _what(p: float, order: int) -> str:
    if float(p).is_integer() and p >= 0:
        if order == int(p):
            return f"its derivative of order {order} jumps there and order {order + 1} contains DiracDelta"
        return f"its derivative of order {order} contains DiracDelta"
    return f"its derivative of order {order} is unbounded there (like |.|^{p - order:g})"


def _smooth_version(arg: str, p: float, family: str) -> str:
    a = arg if arg.isidentifier() else f"({arg})"
    if family == "sig" and p == 0:
        return f"tanh({a}/eps) for sign({arg})"
    if family == "abs" and p == 1:
        return f"sqrt({a}**2 + eps**2) for abs({arg})"
    if family == "abs":
        return f"({a}**2 + eps**2)**{p / 2:g} for abs({arg})**{p:g}"
    return f"{a}*({a}**2 + eps**2)**{(p - 1) / 2:g} for sig({arg}, {p:g})"


def first_defect(expr: sp.Expr, times: int, variables: Iterable[sp.Symbol],
                 parameters: Optional[Mapping[sp.Symbol, float]] = None) -> Optional[Tuple[str, str]]:
    """Why ``expr`` lacks one of its first ``times`` derivatives in ``variables``, or ``None``.

    Parameters
    ----------
    expr : sympy.Expr
        A plant or reference term.
    times : int
        How many times the derivation differentiates it.
    variables : iterable of sympy.Symbol
        The symbols it is differentiated in (states and time); others are constants.
    parameters : mapping, optional
        Nominal values, substituted into symbolic exponents.

    Returns
    -------
    (str, str) or None
        What is wrong (the sub-term and its missing derivative) and a smooth
        replacement; ``None`` when no derivative up to order ``times`` is missing.
    """
    if times < 1:
        return None
    variables = set(variables)
    values = dict(parameters or {})
    stack = [expr]
    while stack:  # iterative: expressions may be up to the accepted depth
        node = stack.pop()
        if not isinstance(node, sp.Basic) or not (node.free_symbols & variables):
            continue
        found = _candidates(node)
        if found is not None:
            arg, p, family = found
            stack.append(arg)
            p = p.xreplace(values)  # a SymPy number or parameter (node args), never a string
            if not p.is_number or arg.is_positive or arg.is_negative:
                continue
            p = float(p)
            order = _defect_order(p, family)
            if order is not None and order <= times:
                return (
                    f"{_show(node)} is not smooth at {_show(arg)} = 0: {_what(p, order)}",
                    f"a smooth approximation such as {_smooth_version(_show(arg), p, family)} (eps a small positive parameter)",
                )
            continue
        stack.extend(node.args)
    return None


def check_law_derivatives(plant, reference: sp.Expr, singularity: str, reference_field: str = "reference.y",
                          field_prefix: str = "plant.", source: Optional[str] = None) -> None:
    """Refuse terms of ``plant`` or ``reference`` the derived law would differentiate too often.

    Parameters
    ----------
    plant : StrictFeedbackPlant
        The channel.
    reference : sympy.Expr
        ``y_r(t)``, differentiated ``n`` times.
    singularity : str
        ``"filter"`` differentiates no plant term.
    reference_field, field_prefix : str
        How the fields are named in the message (``reference.y``, ``plant.f[0]``).
    source : str, optional
        The problem file.

    Raises
    ------
    NonSmoothTermError
        Naming the field, the term, the derivative order and a smooth replacement.
    """
    n = plant.n
    variables = set(plant.states) | {plant.time}
    params = dict(plant.parameters)
    if singularity != "filter":
        for kind, exprs in (("f", plant.f), ("g", plant.g)):
            for i, expr in enumerate(exprs):
                times = n - 1 - i
                why = first_defect(expr, times, variables, params)
                if why:
                    raise NonSmoothTermError(
                        f"{field_prefix}{kind}[{i}]",
                        f"'{_show(expr)}' is differentiated {times} time(s) by the derivation ({kind}_{i + 1} of a "
                        f"chain of order {n}), but {why[0]}. Allowed: terms with {times} continuous derivative(s) in "
                        f"the states and t, e.g. {why[1]}; non-smooth terms only in f[{n - 1}] and g[{n - 1}], which are "
                        "not differentiated, or singularity = \"filter\", which differentiates no plant term",
                        source,
                    )
    why = first_defect(reference, n, {plant.time}, params)
    if why:
        raise NonSmoothTermError(
            reference_field,
            f"'{_show(reference)}' is differentiated {n} time(s) by the derivation (y_r^({n}) enters u* of a chain of "
            f"order {n}), but {why[0]}. Allowed: a reference with {n} continuous derivative(s) in t, e.g. {why[1]}",
            source,
        )


def locate(err: NonSmoothTermError, channel: int, channels: int, source: Optional[str]) -> NonSmoothTermError:
    """``err`` of channel ``channel`` named as the problem file names it.

    Parameters
    ----------
    err : NonSmoothTermError
        Raised by `check_law_derivatives` for one channel (fields ``plant.f[i]``, ``reference.y``).
    channel, channels : int
        The 0-based channel index and the number of channels.
    source : str, optional
        The problem file.

    Returns
    -------
    NonSmoothTermError
        With ``plant.channel[j].f[i]`` and ``reference.y[j]`` when there are several channels.
    """
    field = err.field
    if channels > 1:
        field = field.replace("plant.", f"plant.channel[{channel}].", 1)
        if field == "reference.y":
            field = f"reference.y[{channel}]"
    return NonSmoothTermError(field, err.message, source or err.source)


__all__ = ["check_law_derivatives", "first_defect", "locate"]
