"""The ``C^m`` odd polynomial patch of ``sig(x, a)`` near zero (errata R5), as a SymPy function.

For ``|e| < w`` write ``s(e) = e p(e^2)``. Matching ``s`` and its first ``m``
derivatives with ``sig(e, a)`` at ``e = w`` is the same as matching ``p(z)`` with
``h(z) = z^c``, ``c = (a - 1)/2``, at ``z0 = w^2`` (``z = e^2`` is a diffeomorphism
near ``w > 0``), so ``p`` is the degree-``m`` Taylor polynomial of ``h`` at ``z0``::

    p(z) = sum_{k=0}^{m} binom(c, k) z0^(c - k) (z - z0)^k.

``m = 1`` gives the errata's cubic and ``m = 2`` its quintic (both checked in the
tests). For ``a < 1`` every term of ``p`` and ``-p'`` is positive on ``[0, z0]``,
so ``s(e)/e`` decreases in ``|e|`` and ``e s(e) >= w^(a-1) e^2``, which gives the
residual bound `patch_residual_bound` for every ``m``.
"""
from __future__ import annotations

import sympy as sp

from .sig import Number, _is_real_number, abspow, sig


def patch_coefficients(a: Number, width: Number, smoothness: int) -> tuple:
    """Coefficients ``c_j`` of the patch ``s(e) = sum_j c_j e^(2j+1)``, ``j = 0..m``.

    Parameters
    ----------
    a : number or sympy.Expr
        Exponent of the patched ``sig(e, a)``.
    width : number or sympy.Expr
        Patch half-width ``w > 0``.
    smoothness : int
        ``m >= 1``: the patch matches ``sig(e, a)`` in value and ``m`` derivatives at ``|e| = w``.

    Returns
    -------
    tuple of sympy.Expr
        ``(c_0, ..., c_m)``. For ``m = 1``: ``((3-a)/2 w^(a-1), -(1-a)/2 w^(a-3))``
        (errata R5, cubic); for ``m = 2`` the errata's quintic.
    """
    m = int(smoothness)
    if m < 1:
        raise ValueError(f"smoothness must be an integer >= 1, got {smoothness!r}")
    from ..problem.expressions import as_sympy

    a, w = as_sympy(a, "a"), as_sympy(width, "width")
    c = (a - 1) / 2
    z, z0 = sp.Dummy("z"), w**2
    # Taylor polynomial of z^c at z0 (module docstring).
    p = sum(sp.binomial(c, k) * z0 ** (c - k) * (z - z0) ** k for k in range(m + 1))
    poly = sp.Poly(sp.expand(p), z)
    return tuple(poly.coeff_monomial(z**j) for j in range(m + 1))


def _falling(a: sp.Expr, d: int) -> sp.Expr:
    out = sp.S.One
    for j in range(d):
        out *= a - j
    return out


class PatchedSig(sp.Function):
    """``d``-th derivative of the ``C^m`` patched signed power (errata R5).

    ``PatchedSig(x, a, w, m, 0)`` is ``s(x)`` for ``|x| < w`` (the odd polynomial of
    `patch_coefficients`) and ``sig(x, a)`` for ``|x| >= w``; ``PatchedSig(x, a, w, m, d)``
    is its ``d``-th derivative, so the family is closed under ``diff``. Outside the
    band the ``d``-th derivative of ``sig(x, a)`` is ``a(a-1)...(a-d+1)`` times
    ``sig(x, a-d)`` (``d`` even) or ``abspow(x, a-d)`` (``d`` odd).

    Parameters
    ----------
    x : sympy.Expr
        The argument.
    a : sympy.Number
        Exponent.
    w : sympy.Number
        Half-width ``varpi > 0`` of the band.
    m : sympy.Integer
        Smoothness: value and ``m`` derivatives match at ``|x| = w``.
    d : sympy.Integer
        Derivative order, ``0`` for the patch itself.

    Notes
    -----
    Derivatives of order ``d > m`` jump at ``|x| = w``; inside the band every
    derivative is a bounded polynomial, so nothing is singular at ``x = 0``.
    `as_piecewise` gives an equivalent `sympy.Piecewise` for back ends without
    this class.
    """

    nargs = 5

    @classmethod
    def eval(cls, x, a, w, m, d):
        """Validate the arguments and evaluate numerically when ``x, a, w`` are numbers.

        Parameters
        ----------
        x : sympy.Expr
            The argument.
        a : sympy.Expr
            The exponent ``gamma`` of the patched ``sig``.
        w : sympy.Expr
            The patch half-width ``varpi > 0``.
        m : sympy.Integer
            Smoothness ``C^m`` of the patch (``m >= 1``).
        d : sympy.Integer
            Order of the derivative represented (``d >= 0``).
        """
        if not (m.is_Integer and d.is_Integer) or m < 1 or d < 0:
            raise ValueError(f"PatchedSig: smoothness and order must be integers >= 1 and >= 0, got {m}, {d}")
        if _is_real_number(w) and not w.is_positive:
            raise ValueError(f"PatchedSig: the width must be positive, got {w}")
        if _is_real_number(x) and _is_real_number(a) and _is_real_number(w):
            return cls._branch(x, a, w, int(m), int(d), inside=bool(abs(x) < w))
        if x.could_extract_minus_sign():
            # s is odd, so its d-th derivative has parity (-1)^(d+1).
            sign = -1 if int(d) % 2 == 0 else 1
            return sign * cls(-x, a, w, m, d)
        return None

    @staticmethod
    def _branch(x, a, w, m: int, d: int, inside: bool) -> sp.Expr:
        if inside:
            coeffs = patch_coefficients(a, w, m)
            y = sp.Dummy("y")
            poly = sum(cj * y ** (2 * j + 1) for j, cj in enumerate(coeffs))
            return sp.diff(poly, y, d).subs(y, x) if d else poly.subs(y, x)
        fam = sig if d % 2 == 0 else abspow
        return _falling(a, d) * fam(x, a - d)

    @property
    def exponent(self) -> sp.Expr:
        """The exponent ``a``."""
        return self.args[1]

    @property
    def width(self) -> sp.Expr:
        """The half-width ``w``."""
        return self.args[2]

    @property
    def smoothness(self) -> int:
        """``m``."""
        return int(self.args[3])

    @property
    def order(self) -> int:
        """Derivative order ``d``."""
        return int(self.args[4])

    def fdiff(self, argindex=1):
        """Derivative in ``x``: the same patch with derivative order ``d + 1``.

        Parameters
        ----------
        argindex : int
            Only 1 (``x``) is differentiable.
        """
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        x, a, w, m, d = self.args
        return PatchedSig(x, a, w, m, d + 1)

    def as_piecewise(self) -> sp.Piecewise:
        """Return the equivalent ``Piecewise((polynomial, |x| < w), (sig family, True))``."""
        x, a, w, m, d = self.args
        return sp.Piecewise(
            (self._branch(x, a, w, int(m), int(d), inside=True), sp.Abs(x) < w),
            (self._branch(x, a, w, int(m), int(d), inside=False), True),
        )

    def _eval_rewrite_as_Piecewise(self, *args, **kwargs):
        return self.as_piecewise()

    def _eval_is_extended_real(self):
        x, a, w = self.args[:3]
        if x.is_extended_real and a.is_extended_real and w.is_extended_positive:
            return True
        return None

    def _eval_evalf(self, prec):
        x, a, w = (arg.evalf(prec) for arg in self.args[:3])
        m, d = self.args[3:]
        if _is_real_number(x) and _is_real_number(a) and _is_real_number(w):
            return self._branch(x, a, w, int(m), int(d), inside=bool(abs(x) < w)).evalf(prec)
        return None

    def _latex(self, printer):
        x, a, w, m, d = self.args
        head = r"\operatorname{sig}_{\varpi=%s}^{%s}" % (printer._print(w), printer._print(a))
        if int(d):
            head = r"\left(%s\right)^{(%d)}" % (head, int(d))
        return r"%s\left(%s\right)" % (head, printer._print(x))

    def _numpycode(self, printer):
        x, a, w, m, d = self.args
        mod = printer._module
        np_where = printer._module_format(mod + ".where")
        np_abs = printer._module_format(mod + ".abs")
        np_sign = printer._module_format(mod + ".sign")
        np_max = printer._module_format(mod + ".maximum")
        xs, ws = printer._print(x), printer._print(w)
        inner = printer._print(self._branch(x, a, w, int(m), int(d), inside=True))
        # Outside the band |x| >= w; clipping |x| at w keeps the unselected branch of
        # `where` finite at x = 0 (no inf*0 = nan, no warnings) without changing values.
        k = int(d)
        mag = f"{np_max}({np_abs}({xs}), {ws})**({printer._print(a - k)})"
        outer = f"{printer._print(_falling(a, k))}*{mag}"
        if k % 2 == 0:
            outer = f"{np_sign}({xs})*{outer}"
        return f"{np_where}({np_abs}({xs}) < {ws}, {inner}, {outer})"


def patched_sig(x: sp.Expr, a: Number, width: Number, smoothness: int = 1, *, piecewise: bool = False) -> sp.Expr:
    """Singularity-free replacement of ``sig(x, a)`` on ``|x| < width`` (errata R5).

    Parameters
    ----------
    x : sympy.Expr
        The argument (a tracking error).
    a : number
        The exponent ``gamma``.
    width : number
        The half-width ``varpi > 0``.
    smoothness : int
        ``1``: the C1 cubic; ``2``: the C2 quintic; ``m > 2``: the ``C^m`` patch of
        degree ``2m + 1`` (same construction, see the module docstring).
    piecewise : bool
        Return a `sympy.Piecewise` instead of a `PatchedSig`.

    Returns
    -------
    sympy.Expr
    """
    from ..problem.expressions import as_sympy

    out = PatchedSig(as_sympy(x, "x"), as_sympy(a, "a"), as_sympy(width, "width"), sp.Integer(smoothness), sp.S.Zero)
    if piecewise and isinstance(out, PatchedSig):
        return out.as_piecewise()
    return out


def patch_residual_bound(a: float, width: float) -> float:
    """Residual bound ``g(w) = (1-a)/2 ((1+a)/2)^((1+a)/(1-a)) w^(1+a)`` (errata R5).

    ``|e|^(1+a) - e s(e) <= g(w)`` for every ``e`` and every patch ``s`` with
    ``e s(e) >= w^(a-1) e^2`` on ``|e| < w`` (equality outside the band): it is the
    maximum of ``x^(1+a) - w^(a-1) x^2`` over ``x >= 0``, attained at
    ``x = w ((1+a)/2)^(1/(1-a)) < w``.

    Parameters
    ----------
    a : float
        Exponent, ``0 < a < 1``.
    width : float
        Half-width ``w > 0``.
    """
    a, width = float(a), float(width)
    if not 0.0 < a < 1.0:
        raise ValueError(f"the residual bound needs 0 < a < 1, got a = {a}")
    if not width > 0.0:
        raise ValueError(f"the width must be positive, got {width}")
    return (1.0 - a) / 2.0 * ((1.0 + a) / 2.0) ** ((1.0 + a) / (1.0 - a)) * width ** (1.0 + a)


def expand_patches(expr: sp.Expr) -> sp.Expr:
    """Replace every `PatchedSig` in ``expr`` by its `sympy.Piecewise` form.

    Parameters
    ----------
    expr : sympy.Expr
        Any expression.
    """
    return expr.replace(lambda e: isinstance(e, PatchedSig), lambda e: e.as_piecewise())


__all__ = ["PatchedSig", "patched_sig", "patch_coefficients", "patch_residual_bound", "expand_patches"]
