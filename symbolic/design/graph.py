"""The derivation graph: named intermediates with their exact total time derivatives.

`symbolic.design.backstepping` derives on this graph: each ``alpha_{i-1}'`` is the chain
rule over the *symbols* of one small definition, non-trivial partial derivatives are
interned as nodes of their own, and the explicit expressions are assembled at the end
by substitution, sharing sub-trees (the structural common-subexpression elimination).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Mapping, Tuple

import sympy as sp

from ..errors import DerivationError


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


__all__ = ["Intermediate"]
