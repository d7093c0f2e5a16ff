"""Named CasADi Functions of a derived law (`LawFunctions`), and of any SymPy expressions.

* `law_functions` converts a SymPy `DerivedLaw` (`symbolic.design.backstepping`) with the
  tree-walking converter of `symbolic.codegen.convert`; `symbolic.codegen.ad.derive_ad`
  builds the same `LawFunctions` independently (CasADi AD), and
  `symbolic.codegen.emit.emit_c` writes either as standalone C;
* `expr_function` is the general tool for plant dynamics, input maps and disturbances;
  `stacked_u_star` composes the channels' laws with the input map.

Every Function of a channel of order ``n`` has the inputs ``t`` (1x1), ``x`` (nx1),
``dhat`` (1x1) and, in ``"filter"`` mode, ``z`` (the filter states). The ``*_r``
variants take the reference derivatives ``r = (y_r, y_r', ..., y_r^(n))`` as an
input instead of computing them from ``t``, so that time-only signals can be
evaluated once per batch; ``t`` remains an input for plants with explicit time
dependence.
"""
from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence, Union

import casadi as ca
import sympy as sp

from .convert import SympyToCasadi
from ..errors import DerivationError, InputError
from ..problem.plant import MultiChannelPlant, StrictFeedbackPlant

#: What CasADi may be given as a Function or IO name: it does not escape IO names
#: in generated C (reliability-anchors section 2.3), so only plain identifiers pass.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "casadi_real casadi_int".split()
)


def check_identifier(name: str, what: str = "name") -> str:
    """Return ``name`` if it is a safe C/CasADi identifier, else raise `InputError`.

    Allowed: ``^[A-Za-z][A-Za-z0-9_]{0,31}$`` (`IDENTIFIER`), not a C or Python
    keyword, no ``__`` anywhere.

    Parameters
    ----------
    name : str
        The candidate Function, input or output name.
    what : str
        The field named in the error, e.g. ``"function name"``.

    Returns
    -------
    str
        ``name`` unchanged.

    Raises
    ------
    InputError
        If ``name`` is not a string, does not match, contains ``__`` or is a keyword.
    """
    if not isinstance(name, str) or not IDENTIFIER.fullmatch(name) or "__" in name:
        raise InputError(what, f"{name!r} is not allowed; use a letter followed by up to 31 letters, digits or '_' (no '__')")
    if name in _C_KEYWORDS or keyword.iskeyword(name):
        raise InputError(what, f"{name!r} is a C or Python keyword")
    return name


# ---------------------------------------------------------------------------- data
@dataclass(frozen=True)
class LawFunctions:
    """The named CasADi Functions of one channel's control law.

    Attributes
    ----------
    n : int
        Channel order.
    route : {"sympy", "ad"}
        How ``alpha_{i-1}'`` was obtained.
    alphas : tuple of casadi.Function
        ``alpha_1 .. alpha_{n-1}``: ``(t, x, dhat[, z]) -> alpha``, Eqs. (21)-(23).
    u_star : casadi.Function
        ``(t, x, dhat[, z]) -> u``, Eq. (25).
    u_star_r : casadi.Function
        ``(t, r, x, dhat[, z]) -> u`` with the reference derivatives as an input.
    alphas_r : tuple of casadi.Function
        ``(t, r, x, dhat[, z]) -> alpha`` variants.
    errors : casadi.Function
        ``(t, x, dhat[, z]) -> e``: tracking errors ``e_1..e_n``, Eq. (18).
    errors_r : casadi.Function
        ``(t, r, x, dhat[, z]) -> e``.
    reference : casadi.Function
        ``(t) -> r``, ``r_k = y_r^(k)(t)`` for ``k = 0..n``.
    filter_rhs : casadi.Function or None
        ``(t, x, dhat, z) -> z_dot`` of the command filter (``"filter"`` mode only).
    filter_initial : casadi.Function or None
        ``(t, x) -> z0``: the filter states at time ``t`` for the plant state ``x``
        (evaluate at ``t = 0``, ``x(0)``).
    n_filter : int
        Number of filter states (0 without a filter).
    """

    n: int
    route: str
    alphas: tuple
    u_star: ca.Function
    u_star_r: ca.Function
    alphas_r: tuple
    errors: ca.Function
    errors_r: ca.Function
    reference: ca.Function
    filter_rhs: Optional[ca.Function] = None
    filter_initial: Optional[ca.Function] = None
    n_filter: int = 0

    @property
    def has_filter(self) -> bool:
        """True when the law carries command-filter states ``z``."""
        return self.filter_rhs is not None

    def alpha(self, i: int) -> ca.Function:
        """The virtual control ``alpha_i`` (1-based, ``1 <= i <= n - 1``).

        Parameters
        ----------
        i : int
            Step index, ``1 <= i <= n - 1``.

        Returns
        -------
        casadi.Function
            ``(t, x, dhat[, z]) -> alpha``, the same object as ``alphas[i - 1]``.

        Raises
        ------
        IndexError
            If ``i`` is out of range.
        """
        if not 1 <= i <= len(self.alphas):
            raise IndexError(f"alpha_{i} does not exist; a channel of order {self.n} has alpha_1..alpha_{self.n - 1}")
        return self.alphas[i - 1]


def _assemble(
    route: str,
    t: ca.SX,
    r: ca.SX,
    x: ca.SX,
    dhat: ca.SX,
    z: Optional[ca.SX],
    r_of_t: ca.SX,
    alphas: Sequence[ca.SX],
    u: ca.SX,
    errors: ca.SX,
    z_dot: Optional[ca.SX] = None,
    z0: Optional[ca.SX] = None,
) -> LawFunctions:
    """Build every named Function from SX expressions in ``(t, r, x, dhat, z)``."""
    n = x.numel()
    extra, extra_names = ([z], ["z"]) if z is not None else ([], [])
    ins_r = [t, r, x, dhat, *extra]
    names_r = ["t", "r", "x", "dhat", *extra_names]
    ins_t = [t, x, dhat, *extra]
    names_t = ["t", "x", "dhat", *extra_names]
    # A constant reference has structurally zero derivatives; substitute needs dense.
    r_of_t = ca.densify(r_of_t)
    reference = ca.Function("reference", [t], [r_of_t], ["t"], ["r"])

    def pair(name: str, expr: ca.SX, out: str) -> tuple:
        f_r = ca.Function(f"{name}_r", ins_r, [expr], names_r, [out])
        # Substitute r = r(t) symbolically (an SX call inlines), so the t-variant
        # depends on t only through y_r^(k)(t) and explicit time terms of the plant.
        f_t = ca.Function(name, ins_t, [ca.substitute(expr, r, r_of_t)], names_t, [out])
        return f_t, f_r

    alpha_pairs = [pair(f"alpha_{i + 1}", a, "alpha") for i, a in enumerate(alphas)]
    u_t, u_r = pair("u_star", u, "u")
    e_t, e_r = pair("errors", errors, "e")
    f_rhs = f_init = None
    if z is not None and z_dot is not None:
        f_rhs = ca.Function("filter_rhs", ins_t, [ca.substitute(z_dot, r, r_of_t)], names_t, ["z_dot"])
        f_init = ca.Function("filter_initial", [t, x], [ca.substitute(z0, r, r_of_t)], ["t", "x"], ["z0"])
    return LawFunctions(
        n=n,
        route=route,
        alphas=tuple(p[0] for p in alpha_pairs),
        u_star=u_t,
        u_star_r=u_r,
        alphas_r=tuple(p[1] for p in alpha_pairs),
        errors=e_t,
        errors_r=e_r,
        reference=reference,
        filter_rhs=f_rhs,
        filter_initial=f_init,
        n_filter=0 if z is None else z.numel(),
    )


def _parameter_values(plant: StrictFeedbackPlant) -> dict:
    out = {}
    for sym, value in plant.parameters.items():
        key = sym if isinstance(sym, sp.Symbol) else sp.Symbol(str(sym), real=True)
        out[key] = float(value)
    return out


# ---------------------------------------------------------------------------- SymPy route
def law_functions(law: Any) -> LawFunctions:
    """Convert a SymPy `DerivedLaw` into named CasADi Functions.

    Parameters
    ----------
    law : symbolic.design.backstepping.DerivedLaw
        Uses ``plant, time, dhat, ref_symbols, ref_derivatives, errors, alphas,
        u_star, filter_states, filter_rhs, filter_initial``. Parameters are replaced
        by their nominal values (``law.plant.parameters``).

    Returns
    -------
    LawFunctions
        ``route = "sympy"``.

    Raises
    ------
    DerivationError
        If the law does not have ``n + 1`` reference symbols.
    ConversionError
        If an expression has no safe CasADi counterpart.
    """
    plant = law.plant
    n = plant.n
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    r = ca.SX.sym("r", n + 1)
    dhat = ca.SX.sym("dhat")
    zsyms = tuple(getattr(law, "filter_states", ()) or ())
    z = ca.SX.sym("z", len(zsyms)) if zsyms else None
    refs = tuple(law.ref_symbols)
    if len(refs) != n + 1:
        raise DerivationError(f"law has {len(refs)} reference symbols; order {n} needs {n + 1}")
    mapping: dict = {law.time: t, law.dhat: dhat}
    mapping.update(_parameter_values(plant))
    mapping.update({s: x[k] for k, s in enumerate(plant.states)})
    mapping.update({s: r[k] for k, s in enumerate(refs)})
    if zsyms:
        mapping.update({s: z[k] for k, s in enumerate(zsyms)})
    conv = SympyToCasadi(mapping)
    alphas = [conv(a, f"alpha_{i + 1}") for i, a in enumerate(law.alphas)]
    u = conv(law.u_star, "u_star")
    errors = ca.vertcat(*[conv(e, f"errors[{i}]") for i, e in enumerate(law.errors)])
    z_dot = ca.vertcat(*[conv(e, f"filter_rhs[{i}]") for i, e in enumerate(law.filter_rhs)]) if zsyms else None
    ref_conv = SympyToCasadi({law.time: t, **_parameter_values(plant)}, "reference")
    r_of_t = ca.vertcat(*[ref_conv(d) for d in law.ref_derivatives])
    z0 = ca.vertcat(*[conv(e, f"filter_initial[{i}]") for i, e in enumerate(law.filter_initial)]) if zsyms else None
    return _assemble("sympy", t, r, x, dhat, z, r_of_t, alphas, u, errors, z_dot, z0)


def expr_function(
    name: str,
    exprs: Union[Sequence[sp.Expr], Mapping[str, Sequence[sp.Expr]]],
    inputs: Mapping[str, Sequence[sp.Symbol]],
    parameters: Optional[Mapping[sp.Symbol, float]] = None,
    output: str = "out",
) -> ca.Function:
    """Build a named CasADi Function from SymPy expressions.

    The general tool for plant dynamics, input maps and disturbances.

    Parameters
    ----------
    name : str
        Function name (a plain identifier).
    exprs : sequence of sympy.Expr, or mapping of output name to sequence
        One output (named ``output``) or several named outputs, each a column.
    inputs : mapping of str to sequence of sympy.Symbol
        Input name -> the symbols stacked in that input, in order
        (e.g. ``{"t": [t], "x": states, "u": inputs}``).
    parameters : mapping of sympy.Symbol to float, optional
        Substituted as constants.
    output : str
        Output name when ``exprs`` is a sequence.

    Returns
    -------
    casadi.Function
        Inputs in the order of ``inputs``, outputs in the order of ``exprs``; an
        empty output column is ``0x1``.

    Raises
    ------
    InputError
        If a name is not a plain identifier (`check_identifier`), an input and an
        output share a name, or a symbol appears in two inputs. A symbol that is
        both a parameter and an input is silently taken as the input.
    ConversionError
        If an expression cannot be converted.

    Examples
    --------
    >>> import sympy as sp
    >>> x, a = sp.symbols("x a")
    >>> f = expr_function("f", [a * x**2], {"x": [x]}, {a: 3.0})
    >>> float(f(2.0))
    12.0
    """
    check_identifier(name, "function name")
    outputs = dict(exprs) if isinstance(exprs, Mapping) else {output: list(exprs)}
    for key in (*inputs, *outputs):
        check_identifier(key, f"{name}: input/output name")
    if len(set(inputs) | set(outputs)) != len(inputs) + len(outputs):
        raise InputError(f"{name}", "input and output names must be distinct")
    mapping: dict = {sym: float(v) for sym, v in (parameters or {}).items()}
    sx_in = []
    for key, syms in inputs.items():
        syms = list(syms)
        var = ca.SX.sym(key, len(syms))
        for k, s in enumerate(syms):
            if s in mapping and not isinstance(mapping[s], float):
                raise InputError(f"{name}.{key}", f"symbol {s} appears in two inputs")
            mapping[s] = var[k]
        sx_in.append(var)
    conv = SympyToCasadi(mapping, name)
    sx_out = []
    for key, column in outputs.items():
        column = [column] if isinstance(column, sp.Basic) else list(column)
        sx_out.append(ca.vertcat(*[conv(e, f"{name}.{key}[{k}]") for k, e in enumerate(column)]) if column else ca.SX(0, 1))
    return ca.Function(name, sx_in, sx_out, list(inputs), list(outputs))


# ---------------------------------------------------------------------------- multi-channel
def stacked_u_star(plant: MultiChannelPlant, laws: Sequence[LawFunctions], name: str = "u_star") -> ca.Function:
    """One Function for all channels: ``(t, x, dhat) -> u``, the physical input.

    ``x`` is the physical state (``plant.states``), ``dhat`` has one entry per channel,
    and ``u = Phi(t, x, v)`` (`MultiChannelPlant.input_map`) with ``v_j`` the output
    of channel ``j``'s ``u_star`` on its own states. Filter states, if any, are
    stacked channel by channel into an input ``z``.

    Parameters
    ----------
    plant : MultiChannelPlant
        The plant; its ``input_map`` is converted with nominal parameters.
    laws : sequence of LawFunctions
        One law per channel, in channel order.
    name : str
        Name of the Function (a plain identifier).

    Returns
    -------
    casadi.Function
        ``(t, x, dhat[, z]) -> u``.

    Raises
    ------
    InputError
        If ``name`` is not a plain identifier.
    DerivationError
        If the number of laws differs from the number of channels.
    """
    check_identifier(name, "function name")
    if len(laws) != len(plant.channels):
        raise DerivationError(f"{len(laws)} laws for {len(plant.channels)} channels")
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", len(plant.states))
    m = len(plant.channels)
    dhat = ca.SX.sym("dhat", m)
    nz = sum(law.n_filter for law in laws)
    z = ca.SX.sym("z", nz) if nz else None
    v, offset = [], 0
    for j, (law, idx) in enumerate(zip(laws, plant.channel_state_index)):
        xs = ca.vertcat(*[x[k] for k in idx])
        args = [t, xs, dhat[j]]
        if law.has_filter:
            nzj = law.n_filter
            args.append(z[offset : offset + nzj])
            offset += nzj
        v.append(law.u_star(*args))
    phi = expr_function(
        "input_map",
        list(plant.input_map),
        {"t": [plant.time], "x": list(plant.states), "v": list(plant.channel_inputs)},
        plant.parameters,
        output="u",
    )
    u = phi(t, x, ca.vertcat(*v))
    ins, names = [t, x, dhat], ["t", "x", "dhat"]
    if z is not None:
        ins.append(z)
        names.append("z")
    return ca.Function(name, ins, [u], names, ["u"])


__all__ = [
    "IDENTIFIER",
    "check_identifier",
    "LawFunctions",
    "law_functions",
    "expr_function",
    "stacked_u_star",
]
