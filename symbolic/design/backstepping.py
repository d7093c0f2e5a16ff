"""Fixed-time backstepping for a strict-feedback channel of any order (Eqs. (18)-(25)).

With ``alpha_0 = y_r`` and ``K_i(e) = k_i1 sig(e, gamma1) + k_i2 sig(e, gamma2) + k_i3 e``:

    e_i     = x_i - alpha_{i-1}                                              (18)
    alpha_i = (-f_i + alpha_{i-1}' - K_i(e_i) - c g_{i-1} e_{i-1}) / g_i      (21), (23)
    u*      = (-f_n + alpha_{n-1}' - Dhat - K_n(e_n) - c g_{n-1} e_{n-1}) / g_n   (25)

so that along the nominal plant (``D = Dhat``)

    e_i' = -K_i(e_i) - c g_{i-1} e_{i-1} + g_i e_{i+1}    (e_0 = e_{n+1} = 0),

and with ``V = sum e_i^2 / 2``, ``V' = -sum e_i K_i(e_i) + (1 - c) sum g_i e_i e_{i+1}``:
``c = 1`` (``coupling = "standard"``) cancels the cross terms exactly; ``c = 0``
(``"paper"``) is the paper's law, whose cross terms must be dominated (errata C1).
The ``sgn`` compensation of Eq. (23) is not used (errata C6/C8); the channel has no
``Delta f_i``.

``alpha_{i-1}'`` is the exact total derivative along the known dynamics,
``sum_j d alpha/dx_j (g_j x_{j+1} + f_j) + sum_k d alpha/dr_k r_{k+1} + d alpha/dt``.
It is computed on a graph of named intermediates (``e_i``, ``alpha_i`` and their
time derivatives): each derivative is the chain rule over the *symbols* of one small
definition, so no expression is differentiated after it has been expanded. The
explicit expressions are then assembled by substitution, sharing sub-trees. This is
the structural common-subexpression elimination; ``cse=False`` differentiates the
explicit expressions instead (slow; kept as an independent reference).

See ``docs/derivation.md`` for the singularity modes and the command filter.
"""
from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Literal, Mapping, Optional, Sequence, Tuple

import sympy as sp

from ..errors import DerivationError, NonSmoothTermError
from ..problem.plant import StrictFeedbackPlant
from .rules import default_patch_smoothness, patch_plan
from ..problem.settings import ControllerSettings
from .sig import PatchedSig, sig
from ..problem.smoothness import check_law_derivatives, locate

Route = Literal["sympy"]


class SingularityWarning(UserWarning):
    """The derived law is unbounded somewhere (``singularity = "raw"``)."""


@dataclass(frozen=True)
class Intermediate:
    """One named node of the derivation graph.

    Attributes
    ----------
    symbol : sympy.Symbol
        The name used in other definitions (a `sympy.Dummy`, so it never clashes).
    definition : sympy.Expr
        The node in states, reference symbols, filter states, ``Dhat`` and earlier nodes.
    latex : str
        How `symbolic.design.latex` prints the name, e.g. ``\\dot{\\alpha}_{1}``.
    """

    symbol: sp.Symbol
    definition: sp.Expr
    latex: str


@dataclass(frozen=True, eq=False)
class DerivedLaw:
    """The derived fixed-time backstepping law of one channel.

    The first fifteen fields are the contract with `symbolic.codegen.laws`; every
    expression is exact and keeps the plant's parameters symbolic (``parameters``
    gives their nominal values). Expressions are in ``plant.states``, ``ref_symbols``
    (``r_k`` stands for ``y_r^(k)(t)``), ``dhat`` and ``filter_states``.

    Attributes
    ----------
    plant, settings : the inputs of `derive`.
    time : sympy.Symbol
        ``plant.time``.
    dhat : sympy.Symbol
        The observer estimate ``Dhat``, an input of ``u*``.
    reference : sympy.Expr
        ``y_r(t)``.
    ref_symbols : tuple of sympy.Symbol
        ``r_0..r_n``.
    ref_derivatives : tuple of sympy.Expr
        ``y_r^(k)(t)``, ``k = 0..n``.
    errors : tuple of sympy.Expr
        ``e_1..e_n`` (Eq. (18)).
    alphas : tuple of sympy.Expr
        ``alpha_1..alpha_{n-1}`` (Eqs. (21), (23)); in filter mode the raw virtual controls ``alpha_i^0``.
    alpha_dots : tuple of sympy.Expr
        Exact ``alpha_i'`` along the known dynamics; in filter mode the filter's
        ``(alpha_i^0 - alpha_i^c)/tau``.
    u_star : sympy.Expr
        The law, Eq. (25).
    filter_states, filter_rhs, filter_initial : tuples
        Command-filter states ``(alpha^c_1.., xi_1..)``, their derivatives and their
        values at ``t = 0`` in ``x(0), r(0)`` (empty unless ``singularity = "filter"``).
    warnings : tuple of str
        What the derivation warned about.
    intermediates : tuple of Intermediate
        The derivation graph in dependency order (for printing and code generation).
    compact : mapping of str to sympy.Expr
        ``"u_star"``, ``"e_i"``, ``"alpha_i"``, ``"alpha_dot_i"`` in terms of intermediates.
    compensated_errors : tuple of sympy.Expr
        ``v_i = e_i - xi_i`` in filter mode, else the errors.
    coupling : int
        ``c`` (1 standard, 0 paper).
    patch_smoothness : int or None
        ``m`` of the ``C^m`` patch, ``None`` unless patched.
    """

    plant: StrictFeedbackPlant
    settings: ControllerSettings
    time: sp.Symbol
    dhat: sp.Symbol
    reference: sp.Expr
    ref_symbols: Tuple[sp.Symbol, ...]
    ref_derivatives: Tuple[sp.Expr, ...]
    errors: Tuple[sp.Expr, ...]
    alphas: Tuple[sp.Expr, ...]
    alpha_dots: Tuple[sp.Expr, ...]
    u_star: sp.Expr
    filter_states: Tuple[sp.Symbol, ...] = ()
    filter_rhs: Tuple[sp.Expr, ...] = ()
    filter_initial: Tuple[sp.Expr, ...] = ()
    warnings: Tuple[str, ...] = ()
    intermediates: Tuple[Intermediate, ...] = ()
    compact: Mapping[str, sp.Expr] = field(default_factory=dict)
    compensated_errors: Tuple[sp.Expr, ...] = ()
    coupling: int = 1
    patch_smoothness: Optional[int] = None

    @property
    def parameters(self) -> Dict[sp.Symbol, float]:
        """Nominal parameter values of the plant (substituted by code generation)."""
        return dict(self.plant.parameters)

    @property
    def n(self) -> int:
        """Order of the channel."""
        return self.plant.n

    def with_reference(self, expr: sp.Expr) -> sp.Expr:
        """Substitute ``r_k -> y_r^(k)(t)`` in ``expr``.

        Parameters
        ----------
        expr : sympy.Expr
            An expression in the reference symbols ``r_0..r_n``.
        """
        from ..problem.expressions import as_sympy

        return as_sympy(expr, "expr").xreplace(dict(zip(self.ref_symbols, self.ref_derivatives)))

    def gains(self) -> Tuple[Tuple[float, ...], Tuple[float, ...], Tuple[float, ...]]:
        """``(k1, k2, k3)`` broadcast to the channel's ``n`` steps."""
        return self.settings.gains_for(self.n)

    def __repr__(self) -> str:
        return (
            f"DerivedLaw(plant={self.plant.name!r}, n={self.n}, singularity={self.settings.singularity!r}, "
            f"coupling={self.settings.coupling!r})"
        )


# ---------------------------------------------------------------------- helpers
def _fresh_symbol(name: str, taken: set) -> sp.Symbol:
    """A real Symbol named ``name`` (underscores appended until it is unused)."""
    while name in taken:
        name += "_"
    taken.add(name)
    return sp.Symbol(name, real=True)


def _plant_names(plant: StrictFeedbackPlant) -> set:
    names = {str(s) for s in plant.states} | {str(plant.input), str(plant.time)}
    names |= {str(p) for p in plant.parameters}
    for e in (*plant.f, *plant.g):
        names |= {str(s) for s in e.free_symbols}
    return names


def _coupling_constant(coupling: str) -> int:
    if coupling == "standard":
        return 1
    if coupling == "paper":
        return 0
    raise DerivationError(f"controller.coupling: {coupling!r} is not one of 'standard', 'paper'")


class _Graph:
    """Named intermediates with their exact total time derivatives (forward chain rule)."""

    def __init__(self, base_rates: Mapping[sp.Symbol, sp.Expr], forbidden: Mapping[sp.Symbol, str]):
        self.base_rates = dict(base_rates)
        self.forbidden = dict(forbidden)
        self.nodes: Dict[sp.Symbol, Intermediate] = {}
        self.rates: Dict[sp.Symbol, sp.Expr] = {}
        self._explicit: Dict[sp.Symbol, sp.Expr] = {}
        self._meta: Dict[sp.Symbol, Tuple[str, int, int]] = {}
        self._by_value: Dict[sp.Expr, sp.Symbol] = {}
        #: partial derivatives with at most this many operations stay inline
        self.inline_ops = 6

    def add(self, letter: str, index: int, definition: sp.Expr, order: int = 0) -> sp.Symbol:
        name = f"{letter.lstrip(chr(92))}_{index}" + (f"_d{order}" if order else "")
        sym = sp.Dummy(name, real=True)
        self.nodes[sym] = Intermediate(sym, definition, _derivative_latex(letter, index, order))
        self._meta[sym] = (letter, index, order)
        return sym

    def rate(self, sym: sp.Symbol) -> sp.Expr:
        """``d sym / dt`` as an expression (a new named node for non-trivial intermediates)."""
        if sym in self.base_rates:
            return self.base_rates[sym]
        if sym in self.forbidden:
            raise DerivationError(self.forbidden[sym])
        if sym not in self.nodes:
            return sp.S.Zero  # parameters
        if sym not in self.rates:
            node = self.nodes[sym]
            d = self.total_derivative(node.definition)
            if not (d.is_Atom or d.is_number):
                letter, index, order = self._meta[sym]
                d = self.add(letter, index, d, order + 1)
            self.rates[sym] = d
        return self.rates[sym]

    def total_derivative(self, expr: sp.Expr) -> sp.Expr:
        """Chain rule over the free symbols of one (small) definition.

        Non-trivial partial derivatives become named nodes themselves (interned by
        value), so that differentiating a derivative again never re-expands it: every
        definition in the graph stays small however often it is differentiated.
        """
        terms = []
        for s in sorted(expr.free_symbols, key=sp.default_sort_key):
            r = self.rate(s)
            if r != 0:
                terms.append(self._intern(sp.diff(expr, s)) * r)
        return sp.Add(*terms)

    def _intern(self, expr: sp.Expr) -> sp.Expr:
        if expr.is_Atom or expr.is_number or sp.count_ops(expr) <= self.inline_ops:
            return expr
        sym = self._by_value.get(expr)
        if sym is None:
            sym = self.add("w", len(self._by_value) + 1, expr)
            self._by_value[expr] = sym
        return sym

    def explicit(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` with every intermediate replaced by its explicit form (shared sub-trees)."""
        subs = {s: self._explicit_node(s) for s in expr.free_symbols if s in self.nodes}
        return expr.xreplace(subs) if subs else expr

    def _explicit_node(self, sym: sp.Symbol) -> sp.Expr:
        out = self._explicit.get(sym)
        if out is None:
            # iterative post-order walk: the graph can be deep for large n
            stack = [sym]
            while stack:
                top = stack[-1]
                if top in self._explicit:
                    stack.pop()
                    continue
                deps = [s for s in self.nodes[top].definition.free_symbols if s in self.nodes and s not in self._explicit]
                if deps:
                    stack.extend(deps)
                    continue
                d = self.nodes[top].definition
                subs = {s: self._explicit[s] for s in d.free_symbols if s in self.nodes}
                self._explicit[top] = d.xreplace(subs) if subs else d
                stack.pop()
            out = self._explicit[sym]
        return out

    def dependencies(self, expr: sp.Expr) -> set:
        """Free symbols of the explicit form of ``expr``, computed on the graph (no expansion)."""
        seen: Dict[sp.Symbol, set] = {}

        def deps(e: sp.Expr) -> set:
            out = set()
            for s in e.free_symbols:
                if s in self.nodes:
                    if s not in seen:
                        seen[s] = set()
                        seen[s] = deps(self.nodes[s].definition)
                    out |= seen[s]
                else:
                    out.add(s)
            return out

        return deps(expr)

    def ordered(self) -> Tuple[Intermediate, ...]:
        """Nodes in dependency order."""
        order: List[Intermediate] = []
        done: set = set()
        for sym in self.nodes:
            stack = [(sym, False)]
            while stack:
                s, expanded = stack.pop()
                if s in done:
                    continue
                if expanded:
                    done.add(s)
                    order.append(self.nodes[s])
                    continue
                stack.append((s, True))
                for d in sorted(self.nodes[s].definition.free_symbols, key=sp.default_sort_key):
                    if d in self.nodes and d not in done:
                        stack.append((d, False))
        return tuple(order)


def _derivative_latex(letter: str, index: int, order: int) -> str:
    """``\\dot{\\alpha}_{1}``, ``\\ddot{e}_{2}``, ``\\alpha_{1}^{(3)}``."""
    if order == 0:
        return rf"{letter}_{{{index}}}"
    if order <= 2:
        accent = r"\dot" if order == 1 else r"\ddot"
        return rf"{accent}{{{letter}}}_{{{index}}}"
    return rf"{letter}_{{{index}}}^{{({order})}}"


# ---------------------------------------------------------------------- derivation
def derive(
    plant: StrictFeedbackPlant,
    reference,
    settings: ControllerSettings,
    *,
    route: str = "sympy",
    cse: bool = True,
    patch_smoothness: Optional[int] = None,
) -> DerivedLaw:
    """Derive the fixed-time backstepping law of one channel (Eqs. (18)-(25)).

    Parameters
    ----------
    plant : StrictFeedbackPlant
        The channel.
    reference : sympy.Expr or number
        ``y_r(t)`` in ``plant.time``; its derivatives up to order ``n`` are derived.
    settings : ControllerSettings
        Gains, exponents, coupling and singularity mode.
    route : {"sympy"}
        Derivative route. (The CasADi-AD route is `symbolic.codegen.laws.derive_ad`.)
    cse : bool
        ``True``: derive on the graph of named intermediates (fast, shared sub-trees);
        ``False``: differentiate the explicit expressions (a slow reference).
    patch_smoothness : int, optional
        ``m`` of the ``C^m`` patch; default `default_patch_smoothness`.

    Returns
    -------
    DerivedLaw

    Raises
    ------
    ValueError
        For an unknown ``route``.
    DerivationError
        For unknown modes, or exponents the
        patch cannot handle.
    NonSmoothTermError
        For a term of ``f``, ``g`` or the reference whose derivatives the law needs
        but which lacks one (``abs``, ``sign``, ``sig(x, p)`` with ``p`` below the
        order; `symbolic.problem.smoothness`).

    Warns
    -----
    SingularityWarning
        With ``singularity = "raw"``: ``u*`` is unbounded near ``e_1 = 0``.
    """
    if route != "sympy":
        raise ValueError(
            f"route: {route!r} is not available here; derive() supports 'sympy' "
            "(the CasADi-AD route is symbolic.codegen.laws.derive_ad)"
        )
    n = plant.n
    t = plant.time
    c = _coupling_constant(settings.coupling)
    mode = settings.singularity
    if mode not in ("patched", "raw", "filter"):
        raise DerivationError(f"controller.singularity: {mode!r} is not one of 'patched', 'raw', 'filter'")
    k1, k2, k3 = settings.gains_for(n)
    g1, g2 = sp.Float(settings.gamma1), sp.Float(settings.gamma2)

    taken = _plant_names(plant)
    dhat = _fresh_symbol("Dhat", taken)  # never the user's: a parameter named Dhat stays theirs
    refs = tuple(_fresh_symbol(f"r_{k}", taken) for k in range(n + 1))
    from ..problem.expressions import as_sympy

    yr = as_sympy(reference, "reference", {"t": t, **{str(p): p for p in plant.parameters}})
    bad = yr.free_symbols - {t}
    if bad:
        raise DerivationError(f"reference: depends on {sorted(map(str, bad))}; it may depend only on {t}")
    # before any derivative: a missing one is reported at the user's field, not in u*
    check_law_derivatives(plant, yr, mode)
    ref_derivs = tuple(sp.diff(yr, t, k) for k in range(n + 1))

    notes: List[str] = []
    m = None
    if mode == "patched":
        m = int(patch_smoothness) if patch_smoothness is not None else default_patch_smoothness(n)
    shapers = _shapers(n, g1, g2, mode, settings.patch_width, m, notes)

    def K(i: int, e: sp.Expr, lin: Optional[sp.Expr] = None) -> sp.Expr:
        s1, s2 = shapers[i]
        return k1[i] * s1(e) + k2[i] * s2(e) + k3[i] * (e if lin is None else lin)

    if mode == "raw":
        msg = (
            f"singularity='raw' (paper-literal): for n >= 2 alpha_1' contains |e_1|^{float(g1) - 1:g}, so u* is "
            "unbounded near e_1 = 0 (errata R5); use 'patched' or 'filter' for a bounded law"
        )
        if n >= 2:
            _warnings.warn(msg, SingularityWarning, stacklevel=2)
            notes.append(msg)

    if mode == "filter":
        return _derive_filtered(plant, yr, settings, refs, ref_derivs, dhat, c, K, taken, notes)

    x, f, g = plant.states, plant.f, plant.g
    base_rates = {x[j]: plant.known_rates()[j] for j in range(n - 1)}
    base_rates.update({refs[k]: refs[k + 1] for k in range(n)})
    base_rates[t] = sp.S.One
    forbidden = {
        x[n - 1]: f"internal: a virtual control depends on {x[n - 1]}, whose rate contains the unknown D",
        refs[n]: f"internal: a virtual control needs y_r^({n + 1}), beyond the derived order",
        dhat: "internal: a virtual control depends on Dhat",
    }
    if cse:
        graph = _Graph(base_rates, forbidden)
        E: List[sp.Expr] = []
        A: List[sp.Expr] = []
        Adot: List[sp.Expr] = []
        prev_alpha, prev_rate = refs[0], refs[1]
        for i in range(n):
            e_i = graph.add("e", i + 1, x[i] - prev_alpha)
            cross = c * g[i - 1] * E[i - 1] if i > 0 else sp.S.Zero
            E.append(e_i)
            if i == n - 1:
                law = (-f[i] + prev_rate - dhat - K(i, e_i) - cross) / g[i]
                break
            a_i = graph.add(r"\alpha", i + 1, (-f[i] + prev_rate - K(i, e_i) - cross) / g[i])
            A.append(a_i)
            adot = graph.rate(a_i)
            Adot.append(adot)
            prev_alpha, prev_rate = a_i, adot
        for i, a_i in enumerate(A):
            extra = graph.dependencies(a_i) & (set(x[i + 1 :]) | {dhat})
            if extra:
                raise DerivationError(f"internal: alpha_{i + 1} depends on {sorted(map(str, extra))}")
        errors = tuple(graph.explicit(e) for e in E)
        alphas = tuple(graph.explicit(a) for a in A)
        alpha_dots = tuple(graph.explicit(a) for a in Adot)
        u_star = graph.explicit(law)
        compact = {"u_star": law}
        compact.update({f"e_{i + 1}": s for i, s in enumerate(E)})
        compact.update({f"alpha_{i + 1}": s for i, s in enumerate(A)})
        compact.update({f"alpha_dot_{i + 1}": s for i, s in enumerate(Adot)})
        inter = graph.ordered()
    else:
        errors_l, alphas_l, adots_l = [], [], []
        prev_alpha, prev_rate = refs[0], refs[1]
        for i in range(n):
            e_i = x[i] - prev_alpha
            cross = c * g[i - 1] * errors_l[i - 1] if i > 0 else sp.S.Zero
            errors_l.append(e_i)
            if i == n - 1:
                u_star = (-f[i] + prev_rate - dhat - K(i, e_i) - cross) / g[i]
                break
            a_i = (-f[i] + prev_rate - K(i, e_i) - cross) / g[i]
            adot = sum((sp.diff(a_i, s) * r for s, r in base_rates.items()), sp.S.Zero)
            if a_i.free_symbols & set(forbidden):
                raise DerivationError(f"internal: alpha_{i + 1} depends on {sorted(map(str, a_i.free_symbols & set(forbidden)))}")
            alphas_l.append(a_i)
            adots_l.append(adot)
            prev_alpha, prev_rate = a_i, adot
        errors, alphas, alpha_dots = tuple(errors_l), tuple(alphas_l), tuple(adots_l)
        compact, inter = {}, ()

    return DerivedLaw(
        plant=plant,
        settings=settings,
        time=t,
        dhat=dhat,
        reference=yr,
        ref_symbols=refs,
        ref_derivatives=ref_derivs,
        errors=errors,
        alphas=alphas,
        alpha_dots=alpha_dots,
        u_star=u_star,
        warnings=tuple(notes),
        intermediates=inter,
        compact=compact,
        compensated_errors=errors,
        coupling=c,
        patch_smoothness=m,
    )


def _shapers(n: int, g1, g2, mode: str, width: float, m: Optional[int], notes: List[str]):
    """Per step ``i`` the two maps replacing ``sig(., gamma1)`` and ``sig(., gamma2)``.

    ``"patched"``: the terms `symbolic.design.patch_plan` patches, with smoothness ``m``.
    """
    raw = lambda a: (lambda e: sig(e, a))  # noqa: E731
    if mode != "patched":
        return [(raw(g1), raw(g2))] * n
    w = sp.Float(width)
    if not w > 0:
        raise DerivationError(f"controller.patch_width: must be positive, got {width}")
    patch = lambda a, mi: (lambda e: PatchedSig(e, a, w, sp.Integer(mi), sp.S.Zero))  # noqa: E731
    out = [(patch(g1, m1) if m1 is not None else raw(g1), patch(g2, m2) if m2 is not None else raw(g2))
           for m1, m2 in patch_plan(n, float(g1), float(g2), m)]
    if g1 >= 1:
        notes.append(f"gamma1 = {float(g1):g} >= 1: sig^gamma1 is not patched (it is not the fixed-time form)")
    return out


def _derive_filtered(plant, yr, settings, refs, ref_derivs, dhat, c, K, taken, notes) -> DerivedLaw:
    """Command-filtered backstepping (Farrell, Polycarpou, Sharma, Dong 2009), ``n`` steps.

    Filters ``tau alpha^c_i' = alpha^0_i - alpha^c_i`` replace ``alpha_{i-1}'`` by
    ``(alpha^0_{i-1} - alpha^c_{i-1})/tau``; compensation ``xi_i' = -k_i3 xi_i + g_i xi_{i+1}
    + g_i (alpha^c_i - alpha^0_i)`` (``xi_n = 0``), ``v_i = e_i - xi_i``. With the
    nonlinear terms on ``v_i`` and the linear one on ``e_i``,
    ``alpha^0_i = (-f_i + alpha^c_{i-1}' - k_i1 sig(v_i) - k_i2 sig(v_i) - k_i3 e_i - c g_{i-1} v_{i-1}) / g_i``
    gives exactly ``v_i' = -K_i(v_i) - c g_{i-1} v_{i-1} + g_i v_{i+1}`` (docs/derivation.md).
    """
    n, x, f, g, t = plant.n, plant.states, plant.f, plant.g, plant.time
    k1, k2, k3 = settings.gains_for(n)
    tau = sp.Float(settings.filter_time_constant)
    if not tau > 0:
        raise DerivationError(f"controller.filter_time_constant: must be positive, got {settings.filter_time_constant}")
    ac = tuple(_fresh_symbol(f"alpha_c_{i + 1}", taken) for i in range(n - 1))
    xi = tuple(_fresh_symbol(f"xi_{i + 1}", taken) for i in range(n - 1))
    errors, v, a0, acdot = [], [], [], []
    prev_alpha, prev_rate = refs[0], refs[1]
    for i in range(n):
        e_i = x[i] - prev_alpha
        v_i = e_i - xi[i] if i < n - 1 else e_i
        errors.append(e_i)
        v.append(v_i)
        cross = c * g[i - 1] * v[i - 1] if i > 0 else sp.S.Zero
        if i == n - 1:
            u_star = (-f[i] + prev_rate - dhat - K(i, v_i, lin=e_i) - cross) / g[i]
            break
        a_i = (-f[i] + prev_rate - K(i, v_i, lin=e_i) - cross) / g[i]
        a0.append(a_i)
        rate = (a_i - ac[i]) / tau
        acdot.append(rate)
        prev_alpha, prev_rate = ac[i], rate
    rhs_ac = tuple(acdot)
    rhs_xi = tuple(
        -k3[i] * xi[i] + (g[i] * xi[i + 1] if i + 1 < n - 1 else 0) + g[i] * (ac[i] - a0[i]) for i in range(n - 1)
    )
    # t = 0: xi = 0 and each filter starts on its command, so alpha^c_{i-1}'(0) = 0.
    init: Dict[sp.Symbol, sp.Expr] = {s: sp.S.Zero for s in xi}
    init[t] = sp.S.Zero
    ac0 = []
    for i in range(n - 1):
        val = a0[i].xreplace(init)
        init[ac[i]] = val
        ac0.append(val)
    notes.append(
        f"singularity='filter': alpha_i' is replaced by the command filter (tau = {float(tau):g}); the tracking "
        "error carries an O(tau sup|alpha_i^0'|) residual (errata R5, remedy 2)"
    )
    return DerivedLaw(
        plant=plant,
        settings=settings,
        time=t,
        dhat=dhat,
        reference=yr,
        ref_symbols=refs,
        ref_derivatives=ref_derivs,
        errors=tuple(errors),
        alphas=tuple(a0),
        alpha_dots=tuple(acdot),
        u_star=u_star,
        filter_states=ac + xi,
        filter_rhs=rhs_ac + rhs_xi,
        filter_initial=tuple(ac0) + (sp.S.Zero,) * (n - 1),
        warnings=tuple(notes),
        compensated_errors=tuple(v),
        coupling=c,
    )


def derive_channels(problem, **kwargs) -> Tuple[DerivedLaw, ...]:
    """Derive one law per channel of ``problem.plant`` with ``problem.references[j]``.

    Parameters
    ----------
    problem : Problem
        The problem (its ``controller`` settings apply to every channel).
    **kwargs
        Passed to `derive` (``cse``, ``patch_smoothness``).
    """
    channels = problem.plant.channels
    refs = problem.references
    if len(refs) != len(channels):
        raise DerivationError(f"reference: {len(refs)} references for {len(channels)} channels")
    laws = []
    for j, (ch, r) in enumerate(zip(channels, refs)):
        try:
            laws.append(derive(ch, r, problem.controller, **kwargs))
        except NonSmoothTermError as exc:
            raise locate(exc, j, len(channels), getattr(problem, "source", None)) from None
    return tuple(laws)


__all__ = ["DerivedLaw", "Intermediate", "SingularityWarning", "derive", "derive_channels", "default_patch_smoothness"]
