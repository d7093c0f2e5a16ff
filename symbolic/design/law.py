"""The derived law (`DerivedLaw`) and what every derivation mode shares.

`symbolic.design.backstepping` (the patched and raw modes) and
`symbolic.design.filtered` (the command filter) start from the same `_setup`: checked
settings, fresh names for ``Dhat`` and ``r_0..r_n``, the reference and its derivatives,
and the shaping terms ``K_i`` of Eqs. (21)-(25).
"""
from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Mapping, Optional, Tuple

import sympy as sp

from ..errors import DerivationError
from ..problem.plant import StrictFeedbackPlant
from ..problem.settings import ControllerSettings
from ..problem.smoothness import check_law_derivatives
from .graph import Intermediate
from .rules import default_patch_smoothness, patch_plan
from .patch import PatchedSig
from .sig import sig


class SingularityWarning(UserWarning):
    """The derived law is unbounded somewhere (``singularity = "raw"``)."""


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


@dataclass(frozen=True)
class _Setup:
    """What every derivation mode shares: checked settings, fresh symbols, the reference."""

    plant: StrictFeedbackPlant
    settings: ControllerSettings
    coupling: int
    dhat: sp.Symbol
    refs: Tuple[sp.Symbol, ...]
    reference: sp.Expr
    ref_derivatives: Tuple[sp.Expr, ...]
    K: Callable[..., sp.Expr]
    taken: set
    notes: List[str]
    patch_smoothness: Optional[int]

    def law(self, **fields) -> DerivedLaw:
        """A `DerivedLaw` of this set-up with the mode's ``fields``."""
        return DerivedLaw(
            plant=self.plant,
            settings=self.settings,
            time=self.plant.time,
            dhat=self.dhat,
            reference=self.reference,
            ref_symbols=self.refs,
            ref_derivatives=self.ref_derivatives,
            warnings=tuple(self.notes),
            coupling=self.coupling,
            **fields,
        )


def _setup(plant: StrictFeedbackPlant, reference, settings: ControllerSettings, patch_smoothness: Optional[int]) -> _Setup:
    """Check the settings and the reference, name ``Dhat`` and ``r_0..r_n``, build ``K_i``.

    The order of the checks is the order of the errors a user sees; ``Dhat`` and ``r_k``
    are fresh names, never the user's (a parameter named ``Dhat`` stays theirs).
    """
    n = plant.n
    t = plant.time
    c = _coupling_constant(settings.coupling)
    mode = settings.singularity
    if mode not in ("patched", "raw", "filter"):
        raise DerivationError(f"controller.singularity: {mode!r} is not one of 'patched', 'raw', 'filter'")
    k1, k2, k3 = settings.gains_for(n)
    g1, g2 = sp.Float(settings.gamma1), sp.Float(settings.gamma2)

    taken = _plant_names(plant)
    dhat = _fresh_symbol("Dhat", taken)
    refs = tuple(_fresh_symbol(f"r_{k}", taken) for k in range(n + 1))
    yr = _reference(plant, reference)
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

    if mode == "raw" and n >= 2:
        msg = (
            f"singularity='raw' (paper-literal): for n >= 2 alpha_1' contains |e_1|^{float(g1) - 1:g}, so u* is "
            "unbounded near e_1 = 0 (errata R5); use 'patched' or 'filter' for a bounded law"
        )
        _warnings.warn(msg, SingularityWarning, stacklevel=3)  # warn in _setup, called by derive: name derive's caller
        notes.append(msg)
    return _Setup(plant, settings, c, dhat, refs, yr, ref_derivs, K, taken, notes, m)


def _reference(plant: StrictFeedbackPlant, reference) -> sp.Expr:
    """``y_r(t)`` as SymPy; it may use ``t`` and the plant's parameters (nominal in code generation)."""
    from ..problem.expressions import as_sympy

    t = plant.time
    yr = as_sympy(reference, "reference", {"t": t, **{str(p): p for p in plant.parameters}})
    bad = yr.free_symbols - {t} - set(plant.parameters)
    if bad:
        raise DerivationError(f"reference: depends on {sorted(map(str, bad))}; it may depend only on {t} and the plant's parameters")
    return yr


__all__ = ["DerivedLaw", "SingularityWarning"]
