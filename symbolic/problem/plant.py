"""Strict-feedback plants: one channel, and several channels with a physical model.

A *channel* is the chain of the paper's Eq. (6), extended with known input gains::

    x_i' = g_i(x_1..x_i) x_{i+1} + f_i(x_1..x_i),   i < n
    x_n' = g_n(x) u + f_n(x) + D(t),                 y = x_1

A *multi-channel plant* couples several channels to one physical model
``x' = F(t, x, u, d)`` through an input map ``u = Phi(t, x, v)`` (for instance
computed-torque pre-compensation of an Euler-Lagrange system, where each channel
sees ``q_j'' = v_j + D_j``). The map's inverse recovers the channel inputs actually
applied from the physical inputs actually applied, which is what the observer needs
(errata R6: the FTDO is driven by the *applied* input).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Literal, Mapping, Optional, Sequence

import sympy as sp

from ..errors import PlantStructureError

GainStatus = Literal["nonzero", "vanishes", "unknown"]

#: The time symbol shared by every plant and reference expression.
TIME = sp.Symbol("t", real=True)
#: Largest ``depth x derivatives`` of a term: the derivation differentiates ``f_i``, ``g_i``
#: ``n - 1 - i`` times and its work grows like ``depth^derivatives``. Measured on nested
#: ``sin`` in ``f_1`` (2 loaded cores): n = 2, depth 100: 3 s; n = 3, depth 60: 8 s;
#: n = 4, depth 25: 18 s, depth 35: 52 s, depth 50: 140 s.
MAX_DEPTH_TIMES_DERIVATIVES = 100


@dataclass(frozen=True)
class GainProof:
    """Outcome of trying to prove an input gain ``g_i`` nonzero.

    Attributes
    ----------
    term : str
        Which gain, e.g. ``"g[2]"``.
    status : {"nonzero", "vanishes", "unknown"}
        ``"nonzero"``: proven (sign or interval bound); ``"vanishes"``: refuted, a
        point where ``g_i = 0`` or changes sign was found; ``"unknown"``: neither.
    reason : str
        How the verdict was reached, in one line.
    """

    term: str
    status: GainStatus
    reason: str


def _as_tuple(items: Iterable) -> tuple:
    return tuple(items)


@dataclass(frozen=True, eq=False)
class StrictFeedbackPlant:
    """One strict-feedback channel of order ``n`` (Eq. (6) with input gains).

    Parameters
    ----------
    states : sequence of sympy.Symbol
        ``x_1..x_n`` in chain order; ``y = x_1``.
    input : sympy.Symbol
        The channel input ``u`` (for a multi-channel plant, the virtual input ``v_j``).
    f : sequence of sympy.Expr
        Known drift terms ``f_1..f_n``.
    g : sequence of sympy.Expr, optional
        Known input gains ``g_1..g_n``; default all ones (the paper's case).
    parameters : mapping of sympy.Symbol to float, optional
        Nominal parameter values, substituted when numeric code is generated.
    name : str
        A label for reports.
    time : sympy.Symbol
        The time symbol; ``f`` and ``g`` may depend on it explicitly.

    Raises
    ------
    PlantStructureError
        When a term depends on a state it may not (``f_i``, ``g_i`` on
        ``x_{i+1..n}``), on the input, on an unknown name, when list lengths differ,
        or when a gain is identically zero. The error names the term, e.g. ``f[1]``.
    """

    states: tuple
    input: sp.Symbol
    f: tuple
    g: tuple = ()
    parameters: Mapping = field(default_factory=dict)
    name: str = "plant"
    time: sp.Symbol = TIME

    def __post_init__(self) -> None:
        from .expressions import as_sympy

        states = _as_tuple(self.states)
        # Strings may use the plant's own names and are parsed by the whitelist parser
        # (never sympify, which evaluates them as Python code).
        names = {str(v): v for v in (*states, self.input, *dict(self.parameters), self.time) if isinstance(v, sp.Symbol)}
        f = tuple(as_sympy(e, f"f[{i}]", names) for i, e in enumerate(self.f))
        g = tuple(as_sympy(e, f"g[{i}]", names) for i, e in enumerate(self.g or (1,) * len(states)))
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "f", f)
        object.__setattr__(self, "g", g)
        object.__setattr__(self, "parameters", dict(self.parameters))
        self._validate()

    # ------------------------------------------------------------------ structure
    @property
    def n(self) -> int:
        """Order of the chain."""
        return len(self.states)

    @property
    def output(self) -> sp.Symbol:
        """The output ``y = x_1``."""
        return self.states[0]

    def _validate(self) -> None:
        n = len(self.states)
        if n == 0:
            raise PlantStructureError("states", "a plant needs at least one state")
        for k, s in enumerate(self.states):
            if not isinstance(s, sp.Symbol):
                raise PlantStructureError(f"states[{k}]", f"expected a SymPy Symbol, got {type(s).__name__}")
        if len(set(self.states)) != n:
            raise PlantStructureError("states", "state names must be unique")
        if len(self.f) != n:
            raise PlantStructureError("f", f"has {len(self.f)} entries; the plant has {n} states, so f needs {n}")
        if len(self.g) != n:
            raise PlantStructureError("g", f"has {len(self.g)} entries; the plant has {n} states, so g needs {n}")
        params = set(self.parameters)
        for kind, exprs in (("f", self.f), ("g", self.g)):
            for i, expr in enumerate(exprs):
                term = f"{kind}[{i}]"
                free = expr.free_symbols
                if self.input in free:
                    raise PlantStructureError(term, f"depends on the input {self.input}; inputs enter only through g[{n - 1}]*{self.input}")
                allowed = set(self.states[: i + 1]) | params | {self.time}
                if i == n - 1:
                    allowed = set(self.states) | params | {self.time}
                later = [str(s) for s in self.states[i + 1 :] if s in free]
                if later and i < n - 1:
                    raise PlantStructureError(
                        term,
                        f"depends on {', '.join(later)}; in strict-feedback form {kind}_{i + 1} may depend only on "
                        f"{', '.join(str(s) for s in self.states[: i + 1])} (and parameters, t)",
                    )
                unknown = sorted(str(s) for s in free - allowed)
                if unknown:
                    raise PlantStructureError(term, f"uses unknown name(s) {', '.join(unknown)}; declared: states, parameters and t")
        self._check_derivation_work()
        for i, gi in enumerate(self.g):
            if sp.simplify(gi) == 0:
                raise PlantStructureError(f"g[{i}]", "is identically zero, so the chain is not controllable through this step")

    def _check_derivation_work(self) -> None:
        """Refuse terms the derivation would differentiate too deeply (see `MAX_DEPTH_TIMES_DERIVATIVES`).

        Backstepping differentiates ``f_i`` and ``g_i`` ``n - 1 - i`` times (0-based
        ``i``) on the way to ``u*``, and each derivative of a nested expression
        multiplies its size by about its depth, so the work grows like
        ``depth^(n-1-i)``.
        """
        from .expressions import expression_depth

        for kind, exprs in (("f", self.f), ("g", self.g)):
            for i, expr in enumerate(exprs):
                times = self.n - 1 - i
                depth = expression_depth(expr)
                if times >= 1 and depth * times > MAX_DEPTH_TIMES_DERIVATIVES:
                    raise PlantStructureError(
                        f"{kind}[{i}]",
                        f"is nested {depth} levels deep and the derivation differentiates it {times} time(s); depth x "
                        f"derivatives may be at most {MAX_DEPTH_TIMES_DERIVATIVES} (here {depth * times}): flatten it, or "
                        "move the nesting to a later step of the chain",
                    )

    # ------------------------------------------------------------------ gains
    def gain_proofs(self, samples: int = 256, seed: int = 0) -> tuple[GainProof, ...]:
        """Try to prove each ``g_i`` nonzero, refute it, or report ``unknown``.

        Order of attempts: SymPy's sign assumptions on real states; an interval
        bound with `sympy.AccumBounds` over all real states (nominal parameters);
        then a seeded random search for a sign change or zero (a refutation only,
        never a proof).

        Parameters
        ----------
        samples : int
            Random points for the refutation search.
        seed : int
            Seed of that search.

        Returns
        -------
        tuple of GainProof
            One verdict per gain ``g_1..g_n``, in chain order.
        """
        import numpy as np

        out = []
        rng = np.random.default_rng(seed)
        for i, gi in enumerate(self.g):
            term = f"g[{i}]"
            g_nom = gi.subs(self.parameters)
            if g_nom.is_positive or g_nom.is_negative:
                out.append(GainProof(term, "nonzero", "sign proven by SymPy assumptions (real states, nominal parameters)"))
                continue
            bound = _interval_bound(g_nom, self.states, self.time)
            if bound is not None and (bound[0] > 0 or bound[1] < 0):
                out.append(GainProof(term, "nonzero", f"interval bound [{bound[0]}, {bound[1]}] over all real states"))
                continue
            free = sorted(g_nom.free_symbols, key=str)
            if not free:
                out.append(GainProof(term, "unknown", "constant whose sign SymPy cannot decide"))
                continue
            fn = sp.lambdify(free, g_nom, modules="numpy")
            pts = rng.normal(scale=3.0, size=(samples, len(free)))
            vals = np.asarray([fn(*p) for p in pts], dtype=float)
            finite = vals[np.isfinite(vals)]
            if finite.size and (finite.min() <= 0.0 <= finite.max()):
                k = int(np.argmin(np.abs(vals)))
                where = ", ".join(f"{s}={v:.3g}" for s, v in zip(free, pts[k]))
                out.append(GainProof(term, "vanishes", f"changes sign or vanishes near {where}"))
            else:
                out.append(GainProof(term, "unknown", f"no sign change in {samples} random points, but no proof"))
        return tuple(out)

    # ------------------------------------------------------------------ dynamics
    def rhs(self, u: Optional[sp.Expr] = None, D: sp.Expr = 0) -> tuple:
        """Return the chain's right-hand side ``(x_1', ..., x_n')``.

        Parameters
        ----------
        u : sympy.Expr, optional
            The input; default the input symbol.
        D : sympy.Expr
            The lumped disturbance entering the last equation.

        Returns
        -------
        tuple of sympy.Expr
            ``g_i x_{i+1} + f_i`` for ``i < n``, then ``g_n u + f_n + D``.
        """
        u = self.input if u is None else u
        n = self.n
        out = [self.g[i] * self.states[i + 1] + self.f[i] for i in range(n - 1)]
        out.append(self.g[n - 1] * u + self.f[n - 1] + D)
        return tuple(out)

    def known_rates(self) -> tuple:
        """Known part of ``x_i'`` for ``i < n`` (``g_i x_{i+1} + f_i``)."""
        return self.rhs()[:-1]

    def __repr__(self) -> str:
        return f"StrictFeedbackPlant(name={self.name!r}, n={self.n}, states={list(map(str, self.states))})"


def _interval_bound(expr: sp.Expr, states: Sequence[sp.Symbol], time: sp.Symbol):
    """Bound ``expr`` over all real states and times with interval arithmetic, or None."""
    box = {s: sp.AccumBounds(-sp.oo, sp.oo) for s in (*states, time) if s in expr.free_symbols}
    try:
        val = expr.subs(box)
    except Exception:  # AccumBounds does not support every function
        return None
    if isinstance(val, sp.AccumBounds):
        lo, hi = val.min, val.max
    elif val.is_number:
        lo = hi = val
    else:
        return None
    if lo.is_real is False or hi.is_real is False:
        return None
    return lo, hi


@dataclass(frozen=True, eq=False)
class MultiChannelPlant:
    """Several strict-feedback channels driven through one physical model.

    Parameters
    ----------
    name : str
        Label for reports.
    channels : sequence of StrictFeedbackPlant
        The design models. Their states are physical state symbols; their inputs
        are the channel (virtual) inputs ``v_j``.
    states : sequence of sympy.Symbol
        The physical state vector ``x``.
    inputs : sequence of sympy.Symbol
        The physical inputs ``u`` (what the actuator receives).
    disturbances : sequence of sympy.Symbol
        Physical disturbance inputs ``d``.
    rhs : sequence of sympy.Expr
        The true dynamics ``x' = F(t, x, u, d)``.
    input_map : sequence of sympy.Expr
        ``u = Phi(t, x, v)``, one expression per physical input.
    inverse_input_map : sequence of sympy.Expr
        ``v = Phi^{-1}(t, x, u)``, one expression per channel.
    lumped_disturbance : sequence of sympy.Expr
        ``D_j(t, x, u, d)``: exactly what channel ``j``'s observer has to estimate, so
        that ``x_n' = g_n v_j + f_n + D_j`` holds along the true dynamics.
    parameters : mapping
        Nominal parameter values.
    state_units, input_units : sequence of str
        Units for labels and plots; empty means ``""`` for every entry.
    time : sympy.Symbol
        The time symbol of ``rhs``, the maps and the channels (default `TIME`).
    description : str
        Free-text description for reports (may be empty).

    Raises
    ------
    PlantStructureError
        When ``rhs``, ``input_map``, ``inverse_input_map`` or
        ``lumped_disturbance`` has the wrong length, or a channel state is not a
        physical state.
    """

    name: str
    channels: tuple
    states: tuple
    inputs: tuple
    disturbances: tuple
    rhs: tuple
    input_map: tuple
    inverse_input_map: tuple
    lumped_disturbance: tuple
    parameters: Mapping = field(default_factory=dict)
    state_units: tuple = ()
    input_units: tuple = ()
    time: sp.Symbol = TIME
    description: str = ""

    def __post_init__(self) -> None:
        for name in ("channels", "states", "inputs", "disturbances", "rhs", "input_map", "inverse_input_map", "lumped_disturbance", "state_units", "input_units"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "parameters", dict(self.parameters))
        if len(self.rhs) != len(self.states):
            raise PlantStructureError("rhs", f"has {len(self.rhs)} entries for {len(self.states)} states")
        if len(self.input_map) != len(self.inputs):
            raise PlantStructureError("input_map", f"has {len(self.input_map)} entries for {len(self.inputs)} inputs")
        for name in ("inverse_input_map", "lumped_disturbance"):
            if len(getattr(self, name)) != len(self.channels):
                raise PlantStructureError(name, f"needs one entry per channel ({len(self.channels)})")
        index = {s: k for k, s in enumerate(self.states)}
        for j, ch in enumerate(self.channels):
            for s in ch.states:
                if s not in index:
                    raise PlantStructureError(f"channels[{j}].states", f"{s} is not a physical state")
        if not self.state_units:
            object.__setattr__(self, "state_units", ("",) * len(self.states))
        if not self.input_units:
            object.__setattr__(self, "input_units", ("",) * len(self.inputs))

    @classmethod
    def from_channel(cls, plant: StrictFeedbackPlant, disturbance: Optional[sp.Symbol] = None, **kwargs) -> "MultiChannelPlant":
        """Wrap one channel as a plant whose physical model *is* the channel.

        The disturbance symbol ``d`` enters the last equation, so ``D = d``; the
        input map and its inverse are the identity.

        Parameters
        ----------
        plant : StrictFeedbackPlant
            The channel; its states, input, parameters and time symbol become the
            physical ones.
        disturbance : sympy.Symbol, optional
            The disturbance symbol; default a new real symbol ``d`` (``d_``, ... if
            the channel uses the name ``d``).
        **kwargs
            Further fields of `MultiChannelPlant` (``name`` defaults to
            ``plant.name``; ``state_units``, ``input_units``, ``description``).

        Returns
        -------
        MultiChannelPlant
            A one-channel plant.
        """
        if disturbance is None:  # a fresh name: a parameter or state called d stays the user's
            taken = {str(v) for v in (*plant.states, plant.input, *plant.parameters, plant.time)}
            taken |= {str(v) for e in (*plant.f, *plant.g) for v in e.free_symbols}
            name = "d"
            while name in taken:
                name += "_"
            disturbance = sp.Symbol(name, real=True)
        d = disturbance
        return cls(
            name=kwargs.pop("name", plant.name),
            channels=(plant,),
            states=plant.states,
            inputs=(plant.input,),
            disturbances=(d,),
            rhs=plant.rhs(D=d),
            input_map=(plant.input,),
            inverse_input_map=(plant.input,),
            lumped_disturbance=(d,),
            parameters=plant.parameters,
            time=plant.time,
            **kwargs,
        )

    @property
    def channel_state_index(self) -> tuple:
        """For each channel, the indices of its states within the physical ``x``."""
        index = {s: k for k, s in enumerate(self.states)}
        return tuple(tuple(index[s] for s in ch.states) for ch in self.channels)

    @property
    def channel_inputs(self) -> tuple:
        """The channel (virtual) input symbols ``v_j``."""
        return tuple(ch.input for ch in self.channels)

    @property
    def orders(self) -> tuple:
        """Order ``n_j`` of every channel."""
        return tuple(ch.n for ch in self.channels)

    def __repr__(self) -> str:
        return f"MultiChannelPlant(name={self.name!r}, channels={self.orders}, states={list(map(str, self.states))})"


__all__ = ["TIME", "GainProof", "StrictFeedbackPlant", "MultiChannelPlant"]
