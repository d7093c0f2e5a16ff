"""`tune(problem, settling_time)`: the smallest gains that meet a settling-time budget.

Closed form, no optimiser needed. With uniform gains ``k_i1 = K1``, ``k_i2 = K2``
(only the minima enter ``a1, a2``, so unequal gains only cost effort):

* ``k_i3 = c_i`` (errata R3) is the cheapest way to cover the quadratic costs:
  absorbing a deficit instead costs it twice (once in ``k1``, once in ``k2``);
* ``T_L1 = A/K1 + B/K2`` with ``A = 1/(2^p (1-p))``, ``B = 1/(2^q N^(1-q) (q-1))``.
  Minimising ``K1 + K2`` subject to ``T_L1 <= T`` (Lagrange) gives
  ``K1 = (A + sqrt(AB))/T``, ``K2 = (B + sqrt(AB))/T``;
* ``T*`` is homogeneous of degree -1 in ``(K1, K2)``: along the ray ``K2 = r K1`` it
  equals ``C(r)/K1``, so ``K1 = C(r)/T`` and the effort ``(1 + r) C(r)/T`` is least
  at ``r = m/(1-m)``, ``m = (1-p)/(q-p)``.

With ``kind = "fixed_time"`` the FT-DETM constants ``A1 = a1``, ``A2 = 2^(1-q) a2`` are reached
by ``mu1 = a1 w^(p-1)``, ``mu2 = a2 w^(q-1)`` (errata R4), so ``B`` gains ``2^(q-1)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from symbolic.errors import InputError
from symbolic.design import lyapunov_exponents

from . import controller as ctl
from .inputs import read_inputs
from .report import GainReport, check

#: Relative safety factor so that rounding never puts the bound above the budget.
SAFETY = 1e-6


@dataclass(frozen=True)
class TuneResult:
    """Proposed gains, the tuned problem and its corrected report.

    Attributes
    ----------
    problem : symbolic.problem.Problem
        The input problem with the proposed controller (and FT-DETM) gains.
    k1, k2, k3 : tuple of float
        Proposed gains per step of the longest channel (``k1``, ``k2`` uniform).
    mu1, mu2 : float
        FT-DETM gains: proposed for ``kind = "fixed_time"``, else the problem's own.
    bound : float
        The chosen bound of the tuned problem, in seconds (the stacked one with
        ``stacked=True``).
    bound_name : {"T_star", "T_L1"}
        Which bound ``bound`` is.
    report : GainReport
        Corrected `check` of the tuned problem; it may still fail on conditions
        the gains do not touch (observer, trigger).
    """

    problem: object
    k1: tuple
    k2: tuple
    k3: tuple
    mu1: float
    mu2: float
    bound: float
    bound_name: str
    report: GainReport

    @property
    def effort(self) -> float:
        """``sum k1 + sum k2 + sum k3`` over the steps of the longest channel."""
        return sum(self.k1) + sum(self.k2) + sum(self.k3)


def optimal_gains(p: float, q: float, N: int, T: float, bound: str = "star", ft_factor: float = 1.0) -> tuple[float, float]:
    """``(K1, K2)`` minimising ``K1 + K2`` with the chosen bound equal to ``T``.

    ``ft_factor`` multiplies ``a2`` (``2^(1-q)`` for the FT-DETM).

    Parameters
    ----------
    p, q : float
        Exponents ``p = (1 + gamma1)/2 < 1 < q = (1 + gamma2)/2``.
    N : int
        Number of aggregated errors.
    T : float
        Settling-time budget in seconds, ``T > 0``.
    bound : {"star", "L1"}
        ``"L1"`` uses Lemma 1's bound (Eq. 2); anything else ``T*`` (errata A2).
    ft_factor : float
        Factor on ``a2``.

    Returns
    -------
    K1, K2 : float
        Uniform gains ``k_i1``, ``k_i2``.
    """
    alpha, beta = 2 ** p, 2 ** q * N ** (1 - q) * ft_factor
    if bound == "L1":
        A, B = 1 / (alpha * (1 - p)), 1 / (beta * (q - 1))
        s = math.sqrt(A * B)
        return (A + s) / T, (B + s) / T
    m = (1 - p) / (q - p)
    r = m / (1 - m)
    C = math.pi / math.sin(math.pi * m) * (alpha / (beta * r)) ** m / (alpha * (q - p))
    return C / T, r * C / T


def tune(problem, settling_time: float, bound: str = "star", stacked: bool = False, **options) -> TuneResult:
    """Propose the smallest gains whose corrected bound is at most ``settling_time``.

    ``k_i3`` is set to the largest cost ``c_i`` over the channels (errata R3),
    ``k_i1, k_i2`` by `optimal_gains` (raised by `SAFETY`); for ``kind = "fixed_time"``
    also ``mu1, mu2``. Other settings are kept.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem to tune.
    settling_time : float
        Budget ``T > 0`` in seconds for the controller phase (``T_obs`` is uncertified
        and not included, errata R2).
    bound : {"star", "L1"}
        Which bound must meet the budget.
    stacked : bool
        Size the gains for one stacked Lyapunov function (``N = sum n_j``).
    **options
        Passed to `verification.check` for the final report (e.g. ``rho_D``, also
        used for the costs here).

    Returns
    -------
    TuneResult
        The proposal and its report.

    Raises
    ------
    InputError
        For a ``settling_time`` that is not a finite positive number, an unknown
        ``bound``, exponents outside ``0 < gamma1 < 1 < gamma2``, or invalid settings.
    """
    if isinstance(settling_time, bool) or not isinstance(settling_time, (int, float)) or not math.isfinite(settling_time) or settling_time <= 0:
        raise InputError("settling_time", f"must be a finite number of seconds > 0, got {settling_time!r}")
    if bound not in ("star", "L1"):
        raise InputError("bound", f"must be 'star' or 'L1', got {bound!r}")
    inp = read_inputs(problem)
    if not (0 < inp.gamma1 < 1 < inp.gamma2):
        raise InputError("controller.gamma1", f"tune needs 0 < gamma1 < 1 < gamma2, got {inp.gamma1}, {inp.gamma2}", inp.source)
    rho_D = float(options.get("rho_D", 1.0))
    bracket = ctl.detm_bracket(inp)
    n_max = max(inp.orders)
    k3 = [0.0] * n_max
    for ch in inp.channels:
        costs, _known = ctl.coupling_costs(ch, inp.coupling, bracket, rho_D)
        for i, c in enumerate(costs):
            k3[i] = max(k3[i], c)
    p, q = lyapunov_exponents(inp.gamma1, inp.gamma2)
    N = sum(inp.orders) if stacked else n_max
    ft = inp.kind == "fixed_time"
    K1, K2 = optimal_gains(p, q, N, settling_time, bound, 2 ** (1 - q) if ft else 1.0)
    K1, K2 = K1 * (1 + SAFETY), K2 * (1 + SAFETY)
    k1, k2 = (K1,) * n_max, (K2,) * n_max
    ctrl = replace(problem.controller, k1=k1, k2=k2, k3=tuple(k3))
    trig = problem.trigger
    mu1, mu2 = trig.mu1, trig.mu2
    if ft:
        w = 1 / (2 * inp.rho)
        a1 = 2 ** p * K1
        a2 = 2 ** q * N ** (1 - q) * K2
        mu1, mu2 = a1 * w ** (p - 1) * (1 + SAFETY), a2 * w ** (q - 1) * (1 + SAFETY)
        trig = replace(trig, mu1=mu1, mu2=mu2)
    new = problem.replace(controller=ctrl, trigger=trig)
    report = check(new, settling_time=settling_time, bound=bound, **options)
    key = "T_star" if bound == "star" else "T_L1"
    value = report.bounds["stacked"][key] if stacked else report.bounds[key]
    return TuneResult(new, k1, k2, tuple(k3), mu1, mu2, value, key, report)


__all__ = ["tune", "TuneResult", "optimal_gains"]
