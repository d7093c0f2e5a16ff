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

The graph lives in `symbolic.design.graph`, the shared set-up and `DerivedLaw` in
`symbolic.design.law`, the command filter in `symbolic.design.filtered`. See
``docs/derivation.md`` for the singularity modes and the command filter.
"""
from __future__ import annotations

from typing import List, Literal, Optional, Tuple

import sympy as sp

from ..errors import DerivationError, NonSmoothTermError
from ..problem.plant import StrictFeedbackPlant
from ..problem.settings import ControllerSettings
from ..problem.smoothness import locate
from .filtered import derive_filtered
from .graph import Intermediate, _Graph
from .law import DerivedLaw, SingularityWarning, _Setup, _setup
from .rules import default_patch_smoothness

Route = Literal["sympy"]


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
        Derivative route. (The CasADi-AD route is `symbolic.codegen.ad.derive_ad`.)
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
            "(the CasADi-AD route is symbolic.codegen.ad.derive_ad)"
        )
    s = _setup(plant, reference, settings, patch_smoothness)
    if settings.singularity == "filter":
        return derive_filtered(s)
    base_rates, forbidden = _known_rates(plant, s.refs, s.dhat)
    if cse:
        return _on_graph(s, base_rates, forbidden)
    return _explicit(s, base_rates, forbidden)


def _known_rates(plant: StrictFeedbackPlant, refs: tuple, dhat: sp.Symbol) -> tuple:
    """The rates a virtual control may be differentiated along, and the symbols it must not contain.

    ``x_j' = g_j x_{j+1} + f_j`` for ``j < n``, ``r_k' = r_{k+1}``, ``t' = 1``; ``x_n``
    (its rate holds the unknown ``D``), ``r_n`` (beyond the derived order) and ``Dhat``
    are forbidden.
    """
    n, x, t = plant.n, plant.states, plant.time
    base_rates = {x[j]: plant.known_rates()[j] for j in range(n - 1)}
    base_rates.update({refs[k]: refs[k + 1] for k in range(n)})
    base_rates[t] = sp.S.One
    forbidden = {
        x[n - 1]: f"internal: a virtual control depends on {x[n - 1]}, whose rate contains the unknown D",
        refs[n]: f"internal: a virtual control needs y_r^({n + 1}), beyond the derived order",
        dhat: "internal: a virtual control depends on Dhat",
    }
    return base_rates, forbidden


def _on_graph(s: _Setup, base_rates: dict, forbidden: dict) -> DerivedLaw:
    """Eqs. (18)-(25) on the graph of named intermediates (`symbolic.design.graph`)."""
    plant, c, dhat, K = s.plant, s.coupling, s.dhat, s.K
    n, x, f, g = plant.n, plant.states, plant.f, plant.g
    graph = _Graph(base_rates, forbidden)
    E: List[sp.Expr] = []
    A: List[sp.Expr] = []
    Adot: List[sp.Expr] = []
    prev_alpha, prev_rate = s.refs[0], s.refs[1]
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
    compact = {"u_star": law}
    compact.update({f"e_{i + 1}": sym for i, sym in enumerate(E)})
    compact.update({f"alpha_{i + 1}": sym for i, sym in enumerate(A)})
    compact.update({f"alpha_dot_{i + 1}": sym for i, sym in enumerate(Adot)})
    return s.law(
        errors=errors,
        alphas=tuple(graph.explicit(a) for a in A),
        alpha_dots=tuple(graph.explicit(a) for a in Adot),
        u_star=graph.explicit(law),
        intermediates=graph.ordered(),
        compact=compact,
        compensated_errors=errors,
        patch_smoothness=s.patch_smoothness,
    )


def _explicit(s: _Setup, base_rates: dict, forbidden: dict) -> DerivedLaw:
    """Eqs. (18)-(25) by differentiating the explicit expressions (``cse=False``: the slow reference)."""
    plant, c, dhat, K = s.plant, s.coupling, s.dhat, s.K
    n, x, f, g = plant.n, plant.states, plant.f, plant.g
    errors_l, alphas_l, adots_l = [], [], []
    prev_alpha, prev_rate = s.refs[0], s.refs[1]
    for i in range(n):
        e_i = x[i] - prev_alpha
        cross = c * g[i - 1] * errors_l[i - 1] if i > 0 else sp.S.Zero
        errors_l.append(e_i)
        if i == n - 1:
            u_star = (-f[i] + prev_rate - dhat - K(i, e_i) - cross) / g[i]
            break
        a_i = (-f[i] + prev_rate - K(i, e_i) - cross) / g[i]
        adot = sum((sp.diff(a_i, sym) * r for sym, r in base_rates.items()), sp.S.Zero)
        if a_i.free_symbols & set(forbidden):
            raise DerivationError(f"internal: alpha_{i + 1} depends on {sorted(map(str, a_i.free_symbols & set(forbidden)))}")
        alphas_l.append(a_i)
        adots_l.append(adot)
        prev_alpha, prev_rate = a_i, adot
    errors = tuple(errors_l)
    return s.law(
        errors=errors,
        alphas=tuple(alphas_l),
        alpha_dots=tuple(adots_l),
        u_star=u_star,
        compensated_errors=errors,
        patch_smoothness=s.patch_smoothness,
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
