"""The fixed-time disturbance observer (FTDO), Eqs. (7)-(9), as CasADi expressions.

One observer per channel ``j`` estimates the lumped disturbance ``D_j`` in
``x_n' = g_n v_j + f_n + D_j``:

.. math::

    z = x_n - \\xi \\qquad (7)

    \\dot\\xi = g_n v + f_n(x) + \\hat D + l_1 [z]^{\\alpha_1} + l_2 [z]^{\\beta_1} \\qquad (8)

    \\dot{\\hat D} = l_3 [z]^{\\alpha_2} + l_4 [z]^{\\beta_2} \\qquad (9)

with ``[z]^a = sig(z, a) = |z|^a sgn(z)``. Eq. (8) is printed with ``u`` in the
paper; with a known input gain the input term is ``g_n v`` (the channel's own
Eq. (6)). Differences from the paper (errata R6):

* ``v`` is the channel input actually *applied* (held, delayed, saturated),
  recovered as ``v = Phi^{-1}(t, x, u_applied)``; feeding ``u*`` instead would
  make the observer attribute the hold and saturation error to ``D``.
* Initialisation ``xi(0) = x_n(0)``, ``Dhat(0) = 0`` (Algorithm 1, line 1), so
  ``z(0) = 0`` and ``e_D(0) = D(0)``.
* Discretisation: explicit Euler at the controller sample time, evaluated with
  the measurement and the applied input of the current tick (Algorithm 1,
  line 4). Errata R6 checks the Euler bands: at 1 ms they are benign
  for Table 3 gains.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from symbolic.problem.settings import ObserverSettings


def sig(x, a: float):
    """``|x|^a sgn(x)``, never a fractional power of a negative number.

    Parameters
    ----------
    x : casadi.SX, casadi.MX, casadi.DM or float
    a : float
        Exponent.
    """
    return ca.sign(x) * ca.fabs(x) ** a


def _commensurate(exponents, max_power: int = 16):
    """``(step, [n_i])`` with ``a_i = n_i * step`` and ``step = 1/q`` or ``p/q`` small, else None."""
    from fractions import Fraction
    from math import gcd

    fr = [Fraction(float(a)).limit_denominator(20) for a in exponents]
    if any(f <= 0 or abs(float(f) - float(a)) > 1e-12 * max(1.0, abs(float(a))) for f, a in zip(fr, exponents)):
        return None
    den = 1
    for f in fr:
        den = den * f.denominator // gcd(den, f.denominator)
    g = 0
    for f in fr:
        g = gcd(g, int(f * den))
    step = Fraction(g, den)
    ns = [int(f / step) for f in fr]
    return (step, ns) if max(ns) <= max_power else None


def sig_shared(x, exponents):
    """``[sig(x, a) for a in exponents]`` with one ``pow`` for all of them where it can.

    The FTDO needs ``sig(z, .)`` at four exponents of the same ``|z|`` every tick
    (Table 3: 0.8, 1.2, 0.6, 1.4). When the exponents are small multiples of one
    step ``s`` (here 0.2), ``|z|^s`` is the only ``pow`` and every power is a product
    of it and ``|z|`` (``|z|^1.4 = |z| (|z|^0.2)^2``), shared by CSE. Measured on
    the manipulator (benchmarks in docs/how-to/sweeps.md): 2-5 % less CPU per run
    than four ``pow`` calls, and faster than ``exp(a log|z|)``, whose ``exp``/``log``
    have no vector form in `ftcontrol.simulation.simd`. Each product rounds, so a power is
    within a few ulp of ``pow``'s (the NumPy reference stepper, which uses ``pow``,
    agrees to 1e-10). ``z = 0`` gives exactly 0 (``sgn(0) = 0``), NaN and inf
    propagate as with ``pow``. Exponents without a small common step (or <= 0)
    fall back to one ``pow`` each, the plain `sig`.

    Parameters
    ----------
    x : casadi.SX, casadi.MX, casadi.DM or float
        The argument (elementwise for a vector).
    exponents : sequence of float
        Exponents ``a``.

    Returns
    -------
    list
        ``sig(x, a)`` for each exponent, in order.
    """
    plan = _commensurate(exponents)
    if plan is None:
        return [sig(x, a) for a in exponents]
    step, ns = plan
    ax, sgn = ca.fabs(x), ca.sign(x)
    memo = {1: ax ** float(step)}

    def power(n: int):
        # (|x|^s)^n by halving; shared sub-products are built once, CSE keeps one copy.
        if n not in memo:
            memo[n] = power(n // 2) * power(n - n // 2)
        return memo[n]

    unit = int(1 / step) if (1 / step).denominator == 1 else None  # |x| itself is (|x|^s)^unit
    out = []
    for n in ns:
        if unit is not None and n == unit:
            out.append(x)
        elif unit is not None and n > unit:
            out.append(sgn * (ax * power(n - unit)))
        else:
            out.append(sgn * power(n))
    return out


@dataclass(frozen=True)
class ObserverGains:
    """Gains and exponents of Eqs. (8)-(9) for one observer.

    Attributes
    ----------
    l1, l2, l3, l4 : float
        Injection gains.
    alpha1, beta1, alpha2, beta2 : float
        Exponents of ``sig(z, .)`` in Eq. (8) (``alpha1, beta1``) and Eq. (9).
    enabled : bool
        ``False`` keeps ``Dhat = 0`` (a controller without disturbance estimate).
    input : {"applied", "commanded"}
        What drives Eq. (8): the applied input (default) or the law's ``u*``
        (`symbolic.problem.settings.ObserverSettings.input`).

    Notes
    -----
    The gains ``l1 .. l4`` (`RUNTIME`) may be CasADi symbols (`with_runtime`): the
    engine passes them as runtime inputs, so a sweep over them compiles one loop.
    The exponents shape the expression graph (`sig_shared`) and stay numbers.
    """

    l1: float
    l2: float
    l3: float
    l4: float
    alpha1: float
    beta1: float
    alpha2: float
    beta2: float
    enabled: bool = True
    input: str = "applied"

    #: Fields that are runtime inputs of the compiled step.
    RUNTIME = ("l1", "l2", "l3", "l4")

    def runtime_values(self) -> tuple:
        """The values of the `RUNTIME` fields, in order."""
        return tuple(float(getattr(self, name)) for name in self.RUNTIME)

    def with_runtime(self, values) -> "ObserverGains":
        """A copy whose `RUNTIME` fields are ``values`` (numbers or CasADi symbols).

        Parameters
        ----------
        values : sequence
            One value per `RUNTIME` field, in order.
        """
        return replace(self, **dict(zip(self.RUNTIME, values)))

    def step(self, dt: float, xi, dhat, x_n, v_applied, f_n, g_n):
        """One explicit-Euler step of Eqs. (8)-(9) (`ftdo_euler_step`).

        Parameters
        ----------
        dt : float
        xi, dhat, x_n, v_applied, f_n, g_n : casadi.SX
            As `ftdo_euler_step`.
        """
        return ftdo_euler_step(self, dt, xi, dhat, x_n, v_applied, f_n, g_n)

    def numpy_step(self, dt: float, xi, dhat, x_n, v_applied, f_n, g_n) -> tuple:
        """The NumPy twin of `step` (``pow`` for every power, ordinary floats).

        Parameters
        ----------
        dt : float
        xi, dhat, x_n, v_applied, f_n, g_n : numpy.ndarray
            As `ftdo_euler_step`, one entry per channel.
        """
        def sg(x, a):
            return np.sign(x) * np.abs(x) ** a

        z = x_n - xi
        if not self.enabled:
            return xi + dt * (g_n * v_applied + f_n), dhat
        xi_new = xi + dt * (g_n * v_applied + f_n + dhat + self.l1 * sg(z, self.alpha1) + self.l2 * sg(z, self.beta1))
        return xi_new, dhat + dt * (self.l3 * sg(z, self.alpha2) + self.l4 * sg(z, self.beta2))

    def rates(self, z, v_applied, f_n, g_n, dhat):
        """Right-hand sides ``(xi', Dhat')`` of Eqs. (8)-(9) (`ftdo_rates`).

        Parameters
        ----------
        z, v_applied, f_n, g_n, dhat : casadi.SX
            As `ftdo_rates`.
        """
        return ftdo_rates(self, z, v_applied, f_n, g_n, dhat)

    @classmethod
    def from_settings(cls, s: ObserverSettings) -> "ObserverGains":
        """The FTDO of a problem's ``[observer]`` section (``alpha1`` defaults to ``(1+alpha2)/2``).

        Parameters
        ----------
        s : ObserverSettings
        """
        return cls(s.l1, s.l2, s.l3, s.l4, s.a1, s.b1, s.alpha2, s.beta2, s.enabled, s.input)

    @classmethod
    def linear(cls, bandwidth: float) -> "ObserverGains":
        """A linear (extended-state) disturbance observer with a double pole at ``-bandwidth``.

        With all exponents 1, Eqs. (8)-(9) become ``z' = -(l1+l2) z + e_D`` and
        ``e_D' = D' - (l3+l4) z``: characteristic polynomial ``s^2 + (l1+l2) s +
        (l3+l4)``. ``l1 = 2 w``, ``l3 = w^2`` (``l2 = l4 = 0``) puts both poles at ``-w``.

        Parameters
        ----------
        bandwidth : float
            ``w`` in rad/s.
        """
        w = float(bandwidth)
        return cls(2.0 * w, 0.0, w * w, 0.0, 1.0, 1.0, 1.0, 1.0, True)


def ftdo_rates(gains: ObserverGains, z, v_applied, f_n, g_n, dhat):
    """Right-hand sides ``(xi', Dhat')`` of Eqs. (8)-(9) for one or several channels.

    Parameters
    ----------
    gains : ObserverGains
    z : casadi.SX
        Output error ``x_n - xi`` (Eq. (7)).
    v_applied, f_n, g_n, dhat : casadi.SX
        Applied channel input, known drift and input gain of the last equation,
        current estimate.
    """
    s_a1, s_b1, s_a2, s_b2 = sig_shared(z, (gains.alpha1, gains.beta1, gains.alpha2, gains.beta2))
    xi_dot = g_n * v_applied + f_n + dhat + gains.l1 * s_a1 + gains.l2 * s_b1
    dhat_dot = gains.l3 * s_a2 + gains.l4 * s_b2
    return xi_dot, dhat_dot


def ftdo_euler_step(gains: ObserverGains, dt: float, xi, dhat, x_n, v_applied, f_n, g_n):
    """One explicit-Euler step of the FTDO over a sample of length ``dt``.

    Parameters
    ----------
    gains : ObserverGains
    dt : float
        Sample time.
    xi, dhat : casadi.SX
        Observer state at this tick.
    x_n : casadi.SX
        Measured last state of each channel.
    v_applied, f_n, g_n : casadi.SX
        Applied channel input, known drift and input gain of the last equation.

    Returns
    -------
    xi_next, dhat_next : casadi.SX
        The state at the next tick. With ``gains.enabled = False``, ``xi`` tracks
        the model without injection and ``Dhat`` stays 0.
    """
    z = x_n - xi
    if not gains.enabled:
        return xi + dt * (g_n * v_applied + f_n), dhat * 0
    xi_dot, dhat_dot = ftdo_rates(gains, z, v_applied, f_n, g_n, dhat)
    return xi + dt * xi_dot, dhat + dt * dhat_dot


__all__ = ["sig", "sig_shared", "ObserverGains", "ftdo_rates", "ftdo_euler_step"]
