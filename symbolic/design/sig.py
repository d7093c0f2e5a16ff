"""The signed power ``sig(x, a) = |x|^a sgn(x)`` and its singularity-free patches.

Three SymPy functions form a family that is closed under differentiation, so that
no derivative of a derived control law ever contains ``DiracDelta`` or ``sign'``:

* `sig` ``(x, a) = |x|^a sgn(x)``  (the paper's ``[x]^a``, Notation of Section 2),
  with ``d/dx sig(x, a) = a abspow(x, a - 1)``;
* `abspow` ``(x, b) = |x|^b``, with ``d/dx abspow(x, b) = b sig(x, b - 1)``;
* `symbolic.design.patch.PatchedSig` ``(x, a, w, m, d)``: the ``d``-th derivative of the ``C^m`` odd
  polynomial patch of ``sig(x, a)`` on ``|x| < w`` (errata R5), equal to
  the ``d``-th derivative of ``sig(x, a)`` for ``|x| >= w``.

Numerically all three are real for negative ``x``: they evaluate (``evalf``,
``lambdify(..., "numpy")``) as ``sign(x)*|x|**a``, never as ``x**a``.

The patch itself is `symbolic.design.patch`.
"""
from __future__ import annotations

from typing import Union

import sympy as sp

Number = Union[int, float, sp.Expr]


def _is_real_number(x: sp.Expr) -> bool:
    return bool(x.is_number and x.is_extended_real)


class _RealPower(sp.Function):
    """What `sig` and `abspow` share: two real arguments ``(x, exponent)``, the
    derivative in the exponent, and numeric evaluation through ``as_elementary``."""

    nargs = 2

    def fdiff(self, argindex=1):
        """Partial derivative: in ``x`` the family rule of the subclass (never a Dirac delta).

        Parameters
        ----------
        argindex : int
            1 for ``x``, 2 for the exponent.
        """
        x, a = self.args
        if argindex == 1:
            return self._dx()
        if argindex == 2:
            # d/da of |x|^a or |x|^a sgn x is the function times log|x|; only used if an exponent is symbolic.
            return self * sp.log(sp.Abs(x))
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_is_extended_real(self):
        x, a = self.args
        if x.is_extended_real and a.is_extended_real:
            return True
        return None

    def _eval_evalf(self, prec):
        return self.as_elementary()._eval_evalf(prec)


class sig(_RealPower):
    """Signed power ``sig(x, a) = |x|^a sgn(x)``, real for negative ``x``.

    Parameters
    ----------
    x : sympy.Expr
        The argument.
    a : sympy.Expr
        The exponent (a real number in this toolbox).

    Notes
    -----
    Automatic simplifications (all exact for real ``x``):

    * odd integer ``a``: ``x**a`` (so ``sig(x, 1) = x``);
    * ``sig(-x, a) = -sig(x, a)``; positive ``x``: ``x**a``;
    * real numeric ``x``: the number ``sign(x)*|x|**a`` (``sig(0, a) = 0`` for ``a >= 0``).

    ``sig(x, 0)`` is the value ``sign(x)`` but stays a `sig`: turning it into
    `sympy.sign` would make its derivative ``2 DiracDelta(x)``, whereas the family
    rule gives the classical (almost-everywhere) derivative ``0``.
    """

    nargs = 2

    @classmethod
    def eval(cls, x, a):
        """Automatic simplification of ``sig(x, a)``.

        Parameters
        ----------
        x : sympy.Expr
            The argument.
        a : sympy.Expr
            The exponent.

        Returns
        -------
        sympy.Expr or None
            ``x**a`` for odd integer ``a``, 0 at ``x = 0`` (``a >= 0``), the real number
            ``sign(x) |x|^a`` for numeric arguments, or None (stay unevaluated).
        """
        if a.is_Integer and a.is_odd:
            return x**a
        if x.is_zero and (a.is_nonnegative or a.is_zero):
            return sp.S.Zero
        if _is_real_number(x) and _is_real_number(a):
            if x.is_zero:
                return None  # 0 to a negative power: undefined, keep it visible
            return sp.sign(x) * sp.Abs(x) ** a
        if x.could_extract_minus_sign():
            return -cls(-x, a)
        if x.is_positive:
            return x**a
        return None

    def _dx(self) -> sp.Expr:
        """``d sig(x, a)/dx = a |x|^(a-1)``."""
        x, a = self.args
        return a * abspow(x, a - 1)

    def _eval_is_odd(self):  # pragma: no cover - SymPy hook, keeps assumptions quiet
        return None

    def as_elementary(self) -> sp.Expr:
        """Return ``sign(x)*Abs(x)**a`` (for numeric back ends, not for differentiation)."""
        x, a = self.args
        return sp.sign(x) * sp.Abs(x) ** a

    def _latex(self, printer):
        x, a = self.args
        return r"\operatorname{sig}^{%s}\left(%s\right)" % (printer._print(a), printer._print(x))

    def _numpycode(self, printer):
        x, a = (printer._print(arg) for arg in self.args)
        sign = printer._module_format(printer._module + ".sign")
        absf = printer._module_format(printer._module + ".abs")
        return f"({sign}({x})*{absf}({x})**({a}))"

    def _pythoncode(self, printer):
        x, a = (printer._print(arg) for arg in self.args)
        copysign = printer._module_format("math.copysign")
        return f"({copysign}(abs({x})**({a}), {x}) if {x} != 0 else 0.0)"


class abspow(_RealPower):
    """Absolute power ``abspow(x, b) = |x|^b``, the companion of `sig`.

    Parameters
    ----------
    x : sympy.Expr
        The argument.
    b : sympy.Expr
        The exponent.

    Notes
    -----
    Even integer ``b`` simplifies to ``x**b`` (so ``abspow(x, 0) = 1``);
    ``abspow(-x, b) = abspow(x, b)``; positive ``x`` gives ``x**b``; real numeric
    ``x`` gives ``|x|**b``. Odd ``b`` stays an `abspow` (not `sympy.Abs`), whose
    derivative would be `sympy.sign` and then ``DiracDelta``.
    """

    nargs = 2

    @classmethod
    def eval(cls, x, b):
        """Automatic simplification of ``abspow(x, b) = |x|^b``.

        Parameters
        ----------
        x : sympy.Expr
            The argument.
        b : sympy.Expr
            The exponent.

        Returns
        -------
        sympy.Expr or None
            ``x**b`` for even integer ``b``, 0 at ``x = 0`` (``b > 0``), the real number
            ``|x|^b`` for numeric arguments, or None (stay unevaluated).
        """
        if b.is_Integer and b.is_even:
            return x**b
        if x.is_zero and b.is_positive:
            return sp.S.Zero
        if _is_real_number(x) and _is_real_number(b):
            if x.is_zero:
                return sp.oo if b.is_negative else None
            return sp.Abs(x) ** b
        if x.could_extract_minus_sign():
            return cls(-x, b)
        if x.is_positive:
            return x**b
        return None

    def _dx(self) -> sp.Expr:
        """``d |x|^b/dx = b sig(x, b-1)``."""
        x, b = self.args
        return b * sig(x, b - 1)

    def _eval_is_extended_nonnegative(self):
        x, b = self.args
        if x.is_extended_real and b.is_extended_real:
            return True
        return None

    def as_elementary(self) -> sp.Expr:
        """Return ``Abs(x)**b``."""
        x, b = self.args
        return sp.Abs(x) ** b

    def _latex(self, printer):
        x, b = self.args
        return r"\left|%s\right|^{%s}" % (printer._print(x), printer._print(b))

    def _numpycode(self, printer):
        x, b = (printer._print(arg) for arg in self.args)
        absf = printer._module_format(printer._module + ".abs")
        return f"({absf}({x})**({b}))"

    def _pythoncode(self, printer):
        x, b = (printer._print(arg) for arg in self.args)
        return f"(abs({x})**({b}))"


__all__ = ["sig", "abspow"]
