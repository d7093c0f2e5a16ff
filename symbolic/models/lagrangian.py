"""Euler-Lagrange plants from a Lagrangian, and their computed-torque channels.

A fully actuated mechanical system

    M(q) q'' + C(q, q') q' + G(q) = tau + d                      (paper Eq. 44)

is derived here from its Lagrangian ``L = 1/2 q'^T M(q) q' - V(q)`` with
`sympy.physics.mechanics.LagrangesMethod`. ``C`` is returned in *Christoffel form*,
the factorisation for which ``M' - 2C`` is skew-symmetric; the Lagrangian itself
only fixes the product ``C q'``, which is checked against Lagrange's equations.

`computed_torque_plant` then splits the system into one double-integrator channel
per joint by computed-torque pre-compensation ``tau = M v + C q' + G``, so that
``q_j'' = v_j + D_j`` with the lumped disturbance ``D = M^{-1}(q) d``
(errata F8). See ``docs/models.md`` for why a held or saturated torque adds
nothing to ``D``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

import sympy as sp
from sympy.physics import mechanics as me

from ..errors import DerivationError, InputError
from ..problem.plant import TIME, MultiChannelPlant, StrictFeedbackPlant

#: Largest system for which the inverse inertia is formed as adjugate/determinant;
#: beyond this, symbolic LU keeps the expressions smaller.
_ADJUGATE_MAX_DOF = 3


@dataclass(frozen=True, eq=False)
class EulerLagrangeModel:
    """A fully actuated Euler-Lagrange system ``M q'' + C q' + G = tau + d`` (Eq. 44).

    Parameters
    ----------
    name : str
        Label for reports.
    q, qd : sequence of sympy.Symbol
        Generalised coordinates and their rates (plain real symbols).
    M : sympy.Matrix
        Inertia matrix ``M(q)``, symmetric positive definite.
    C : sympy.Matrix
        Coriolis/centrifugal matrix ``C(q, qd)`` in Christoffel form.
    G : sympy.Matrix
        Gravity (potential) forces ``G(q) = dV/dq`` as a column.
    tau, d : sequence of sympy.Symbol
        Actuator forces/torques and external disturbance forces/torques.
    parameters : mapping of sympy.Symbol to float
        Nominal parameter values.
    position_units, velocity_units, force_units : sequence of str
        One unit per coordinate, e.g. ``"rad"``, ``"rad/s"``, ``"N m"``.
    description : str
        One paragraph for reports and ``docs/models.md``.
    time : sympy.Symbol
        The time symbol.
    """

    name: str
    q: tuple
    qd: tuple
    M: sp.ImmutableMatrix
    C: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    tau: tuple
    d: tuple
    parameters: Mapping = field(default_factory=dict)
    position_units: tuple = ()
    velocity_units: tuple = ()
    force_units: tuple = ()
    description: str = ""
    time: sp.Symbol = TIME

    def __post_init__(self) -> None:
        for name in ("q", "qd", "tau", "d", "position_units", "velocity_units", "force_units"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "M", sp.ImmutableMatrix(self.M))
        object.__setattr__(self, "C", sp.ImmutableMatrix(self.C))
        object.__setattr__(self, "G", sp.ImmutableMatrix(self.G).reshape(len(self.q), 1))
        object.__setattr__(self, "parameters", dict(self.parameters))
        n = len(self.q)
        for label, seq in (("qd", self.qd), ("tau", self.tau), ("d", self.d)):
            if len(seq) != n:
                raise InputError(label, f"has {len(seq)} entries; the model has {n} coordinates")
        for label, mat in (("M", self.M), ("C", self.C)):
            if mat.shape != (n, n):
                raise InputError(label, f"has shape {mat.shape}; expected ({n}, {n})")
        for label, default in (("position_units", ""), ("velocity_units", ""), ("force_units", "")):
            if not getattr(self, label):
                object.__setattr__(self, label, (default,) * n)

    @property
    def dof(self) -> int:
        """Number of degrees of freedom."""
        return len(self.q)

    def inertia_rate(self) -> sp.Matrix:
        """``dM/dt = sum_i (dM/dq_i) qd_i`` along the motion."""
        return sum((self.M.diff(qi) * vi for qi, vi in zip(self.q, self.qd)), sp.zeros(self.dof, self.dof))

    def acceleration(self, tau: Optional[Sequence] = None, d: Optional[Sequence] = None) -> sp.Matrix:
        """``q'' = M^{-1} (tau + d - C qd - G)`` (Eq. 44 solved for ``q''``).

        Parameters
        ----------
        tau, d : sequence of sympy.Expr, optional
            Applied torques and disturbances; default the model's symbols.
        """
        tau = sp.Matrix(self.tau if tau is None else tau)
        d = sp.Matrix(self.d if d is None else d)
        return inverse_inertia(self.M) * (tau + d - self.C * sp.Matrix(self.qd) - self.G)


def inverse_inertia(M: sp.Matrix) -> sp.Matrix:
    """Return ``M^{-1}`` in a compact symbolic form.

    Up to three degrees of freedom the adjugate over a simplified determinant is
    used (for the two-link arm ``det M = m2 l1^2 l2^2 (m1 + m2 sin^2 q2)``); larger
    systems use symbolic LU.

    Parameters
    ----------
    M : sympy.Matrix
        A square, symbolically invertible inertia matrix.
    """
    M = sp.Matrix(M)
    n = M.shape[0]
    if n <= _ADJUGATE_MAX_DOF:
        det = sp.factor(sp.trigsimp(M.det()))
        return M.adjugate() / det
    return M.inv(method="LU")


def christoffel_coriolis(M: sp.Matrix, q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol]) -> sp.Matrix:
    """Coriolis matrix from the Christoffel symbols of the first kind.

    ``C_kj = sum_i c_ijk qd_i`` with
    ``c_ijk = (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) / 2``. This is the factorisation of
    the velocity terms for which ``dM/dt - 2C`` is skew-symmetric (passivity).

    Parameters
    ----------
    M : sympy.Matrix
        Inertia matrix ``M(q)``.
    q, qd : sequence of sympy.Symbol
        Coordinates and their rates.
    """
    n = len(q)
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sum(
                sp.Rational(1, 2) * (M[k, j].diff(q[i]) + M[k, i].diff(q[j]) - M[i, j].diff(q[k])) * qd[i]
                for i in range(n)
            )
    return C.applyfunc(sp.simplify)


def lagranges_equations(
    lagrangian: sp.Expr,
    coordinates: Sequence[sp.Function],
    q: Optional[Sequence[sp.Symbol]] = None,
    qd: Optional[Sequence[sp.Symbol]] = None,
    time: sp.Symbol = TIME,
) -> tuple:
    """Derive ``M, C, G`` from a Lagrangian written with `dynamicsymbols`.

    Runs `sympy.physics.mechanics.LagrangesMethod`, whose result is
    ``M(q) q'' = F(q, qd)``, and splits ``F = -(C qd + G)`` with
    ``G = -F(q, 0)``; ``C`` is the Christoffel matrix of ``M``, and the identity
    ``C qd = -F - G`` is verified symbolically.

    Parameters
    ----------
    lagrangian : sympy.Expr
        ``L(q(t), q'(t))`` built from `dynamicsymbols` (e.g. with
        `sympy.physics.mechanics.Lagrangian`).
    coordinates : sequence of dynamicsymbols
        The generalised coordinates ``q_i(t)``.
    q, qd : sequence of sympy.Symbol, optional
        Plain symbols that replace ``q_i(t)`` and ``q_i'(t)``; default real symbols
        named ``q1`` and ``q1d`` after each coordinate.
    time : sympy.Symbol
        Our time symbol; it replaces mechanics' own ``t`` wherever ``L`` uses time
        explicitly.

    Returns
    -------
    M, C, G : sympy.Matrix
        Inertia, Christoffel Coriolis matrix and gravity column in ``q, qd``.
    q, qd : tuple of sympy.Symbol
        The plain symbols used.

    Raises
    ------
    DerivationError
        When ``L`` is not of the natural form ``1/2 qd^T M(q) qd - V(q)``
        (for example gyroscopic terms linear in ``qd`` or a time-varying inertia),
        so that no ``C qd + G`` split exists.
    """
    coords = tuple(coordinates)
    t_mech = me.dynamicsymbols._t
    rates = tuple(c.diff(t_mech) for c in coords)
    q = tuple(q) if q is not None else tuple(sp.Symbol(str(c.func), real=True) for c in coords)
    qd = tuple(qd) if qd is not None else tuple(sp.Symbol(f"{c.func}d", real=True) for c in coords)
    qdd = tuple(sp.Dummy(f"{c.func}dd") for c in coords)

    method = me.LagrangesMethod(lagrangian, list(coords))
    method.form_lagranges_equations()

    def plain(expr: sp.Expr) -> sp.Expr:
        # Replace the highest derivatives first: q(t) also occurs inside q'(t).
        expr = expr.xreplace({c.diff(t_mech, 2): a for c, a in zip(coords, qdd)})
        expr = expr.xreplace({r: v for r, v in zip(rates, qd)})
        expr = expr.xreplace({c: s for c, s in zip(coords, q)})
        return expr.xreplace({t_mech: time})

    M = method.mass_matrix.applyfunc(plain).applyfunc(sp.simplify)
    F = method.forcing.applyfunc(plain)
    leftover = (M.free_symbols | F.free_symbols) & set(qdd)
    if leftover or any(s in M.free_symbols for s in qd):
        raise DerivationError("the inertia matrix depends on the rates; L must be quadratic in qd")
    G = (-F.xreplace({v: 0 for v in qd})).applyfunc(sp.simplify)
    C = christoffel_coriolis(M, q, qd)
    mismatch = (C * sp.Matrix(qd) + G + F).applyfunc(lambda e: sp.simplify(sp.expand(e)))
    if any(e != 0 for e in mismatch):
        raise DerivationError(
            "Lagrange's equations are not of the form M(q) q'' + C(q, qd) qd + G(q) = 0: "
            f"the Christoffel terms leave {list(mismatch)}; gyroscopic terms linear in qd and "
            "time-varying inertia are not supported"
        )
    return M, C, G, q, qd


def euler_lagrange_from_lagrangian(
    lagrangian: sp.Expr,
    q: Sequence[sp.Symbol],
    qd: Sequence[sp.Symbol],
    time: sp.Symbol = TIME,
) -> tuple:
    """Derive ``M(q), C(q, qd), G(q)`` from a Lagrangian in plain symbols.

    The plain symbols are mapped onto `dynamicsymbols`, Lagrange's equations are
    formed by `lagranges_equations`, and the result is mapped back, so the user
    never handles ``q(t)``.

    Parameters
    ----------
    lagrangian : sympy.Expr
        ``L = T - V`` in ``q``, ``qd`` and parameters.
    q, qd : sequence of sympy.Symbol
        Coordinates and rates, same length, all distinct.
    time : sympy.Symbol
        The time symbol (may appear in parameters-as-functions of time).

    Returns
    -------
    M, C, G : sympy.Matrix
        As in `lagranges_equations`.
    """
    q, qd = tuple(q), tuple(qd)
    if len(q) != len(qd):
        raise InputError("qd", f"has {len(qd)} entries for {len(q)} coordinates")
    if len(set(q) | set(qd)) != 2 * len(q):
        raise InputError("q", "coordinates and rates must be distinct symbols")
    t_mech = me.dynamicsymbols._t
    coords = tuple(sp.Function(f"_{s.name}")(t_mech) for s in q)
    to_dynamic = {s: c for s, c in zip(q, coords)}
    to_dynamic.update({v: c.diff(t_mech) for v, c in zip(qd, coords)})
    to_dynamic[time] = t_mech
    from ..problem.expressions import as_sympy

    L_dyn = as_sympy(lagrangian, "lagrangian").xreplace(to_dynamic)  # a string is refused, never evaluated
    M, C, G, _, _ = lagranges_equations(L_dyn, coords, q=q, qd=qd, time=time)
    return M, C, G


def computed_torque_plant(model: EulerLagrangeModel, name: Optional[str] = None) -> MultiChannelPlant:
    """Split an Euler-Lagrange model into double-integrator channels.

    Pre-compensation ``tau = Phi(x, v) = M(q) v + C(q, qd) qd + G(q)`` turns Eq. 44
    into ``q_j'' = v_j + D_j`` for every joint ``j``, with

        D = M^{-1}(q) d                                    (errata F8).

    Channel ``j`` has states ``(q_j, qd_j)``, input ``v_j``, ``f = (0, 0)`` and
    ``g = (1, 1)``. The physical state is interleaved,
    ``x = (q_1, qd_1, q_2, qd_2, ...)``, as in the paper's Section 6.1.

    The inverse map ``v = M^{-1}(tau - C qd - G)`` recovers the channel input from
    any *applied* torque (held, delayed or saturated); the identity
    ``q'' = v + M^{-1} d`` holds for every torque, so ``D`` contains the external
    disturbance only and never the hold or saturation error.

    Parameters
    ----------
    model : EulerLagrangeModel
        The mechanical model.
    name : str, optional
        Label of the plant; default the model's name.

    Returns
    -------
    MultiChannelPlant
        One channel per coordinate.
    """
    n = model.dof
    taken = {str(s) for s in (*model.q, *model.qd, *model.tau, *model.d, *model.parameters)}
    v = tuple(sp.Symbol(_fresh(f"v{j + 1}", taken), real=True) for j in range(n))
    qd = sp.Matrix(model.qd)
    bias = model.C * qd + model.G
    Minv = inverse_inertia(model.M)
    accel = Minv * (sp.Matrix(model.tau) + sp.Matrix(model.d) - bias)
    states, rhs, units = [], [], []
    for j in range(n):
        states += [model.q[j], model.qd[j]]
        rhs += [model.qd[j], accel[j]]
        units += [model.position_units[j], model.velocity_units[j]]
    channels = tuple(
        StrictFeedbackPlant(
            states=(model.q[j], model.qd[j]),
            input=v[j],
            f=(sp.S.Zero, sp.S.Zero),
            g=(sp.S.One, sp.S.One),
            parameters=model.parameters,
            name=f"{name or model.name}:{model.q[j]}",
            time=model.time,
        )
        for j in range(n)
    )
    return MultiChannelPlant(
        name=name or model.name,
        channels=channels,
        states=tuple(states),
        inputs=model.tau,
        disturbances=model.d,
        rhs=tuple(rhs),
        input_map=tuple(model.M * sp.Matrix(v) + bias),
        inverse_input_map=tuple(Minv * (sp.Matrix(model.tau) - bias)),
        lumped_disturbance=tuple(Minv * sp.Matrix(model.d)),
        parameters=model.parameters,
        state_units=tuple(units),
        input_units=model.force_units,
        time=model.time,
        description=model.description,
    )


def _fresh(base: str, taken: set) -> str:
    """``base``, or ``base_1``, ``base_2``... whichever is not yet used."""
    name, k = base, 0
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


__all__ = [
    "EulerLagrangeModel",
    "christoffel_coriolis",
    "computed_torque_plant",
    "euler_lagrange_from_lagrangian",
    "inverse_inertia",
    "lagranges_equations",
]
