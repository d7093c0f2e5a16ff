"""Fixed-step plant integrators: the registry behind ``simulation.integrator``.

Between two controller ticks the plant ``x' = F(t, x, u(t, x), d(t, x))`` is
integrated over one sample by ``simulation.substeps`` steps of one explicit
Runge-Kutta method (`docs/timing.md`, step 8). Each method is one registered
`ExplicitRK` object, defined once by its Butcher tableau, with two evaluations:

* `ExplicitRK.casadi_step`, the CasADi expression the engine compiles (stage
  arguments ``x + sum_j (a_ij h) k_j``, result ``x + (h / divisor) sum_i w_i k_i``
  with integer weights ``w_i``; for ``rk4`` this is exactly the arithmetic of the
  classical formula ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)``);
* `ExplicitRK.numpy_step`, its NumPy twin for `ftcontrol.simulation.reference_stepper`
  (the tableau evaluated as ``x + h sum_i b_i k_i`` in floats).

The engine and the twin are required to agree to 1e-10; the order of each method
is checked by a convergence test (halving ``h`` divides the error by ``2**order``).

Adding a method: one `ExplicitRK(...)` entry in `INTEGRATORS` here, and its name
among the choices of ``simulation.integrator`` in `symbolic.problem.settings`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class ExplicitRK:
    """An explicit Runge-Kutta method given by its Butcher tableau.

    Attributes
    ----------
    name : str
        The value of ``simulation.integrator``.
    order : int
        Classical order of accuracy (global error ``O(h**order)``).
    nodes : tuple of float
        ``c_i``: stage times as fractions of the step.
    coupling : tuple of tuple
        Per stage ``i``, the pairs ``(j, a_ij)`` with ``a_ij != 0`` (``j < i``).
    weights : tuple of int
        ``w_i`` with ``b_i = w_i / divisor``.
    divisor : float
        Common denominator of the weights.
    description : str
        One line for documentation and messages.
    stability_limit : float
        Largest ``h |lambda|`` on the negative real axis for which the method is
        stable on ``x' = lambda x`` (the stiffness hint of a diverged run uses it).
    """

    name: str
    order: int
    nodes: tuple
    coupling: tuple
    weights: tuple
    divisor: float
    description: str
    stability_limit: float = 2.0

    @property
    def stages(self) -> int:
        """Right-hand-side evaluations per step."""
        return len(self.nodes)

    def casadi_step(self, f: Callable, t, x, h: float):
        """One step ``x(t) -> x(t + h)`` as a CasADi expression.

        Parameters
        ----------
        f : callable
            ``f(t, x) -> x'`` on CasADi SX.
        t : casadi.SX
            Start of the step.
        x : casadi.SX
            State at ``t``.
        h : float
            Step length.

        Returns
        -------
        casadi.SX
        """
        ks = []
        for c, row in zip(self.nodes, self.coupling):
            xs = x
            for j, a in row:
                xs = xs + (a * h) * ks[j]
            ks.append(f(t + c * h, xs))
        acc = None
        for w, k in zip(self.weights, ks):
            if w == 0:
                continue
            term = k if w == 1 else w * k
            acc = term if acc is None else acc + term
        return x + (h / self.divisor) * acc

    def numpy_step(self, f: Callable, t: float, x: np.ndarray, h: float) -> np.ndarray:
        """The NumPy twin of `casadi_step` (floats, ``x + h sum_i b_i k_i``).

        Parameters
        ----------
        f : callable
            ``f(t, x) -> x'`` on 1-D arrays.
        t : float
        x : numpy.ndarray
        h : float

        Returns
        -------
        numpy.ndarray
        """
        ks = []
        for c, row in zip(self.nodes, self.coupling):
            arg = x + h * sum((a * ks[j] for j, a in row), np.zeros_like(x))
            ks.append(np.asarray(f(t + c * h, arg), dtype=float))
        return x + h * sum((w / self.divisor) * k for w, k in zip(self.weights, ks))


#: The registered integrators, by ``simulation.integrator`` name.
INTEGRATORS = {
    "rk4": ExplicitRK("rk4", 4, (0.0, 0.5, 0.5, 1.0), ((), ((0, 0.5),), ((1, 0.5),), ((2, 1.0),)), (1, 2, 2, 1), 6.0,
                      "classical fourth-order Runge-Kutta (the default)", 2.785293563405282),
    "heun": ExplicitRK("heun", 2, (0.0, 1.0), ((), ((0, 1.0),)), (1, 1), 2.0,
                       "Heun's method, the explicit trapezoidal rule (second order)"),
    "euler": ExplicitRK("euler", 1, (0.0,), ((),), (1,), 1.0, "explicit Euler (first order)"),
}


def get_integrator(name: str) -> ExplicitRK:
    """The registered integrator called ``name``.

    Parameters
    ----------
    name : str
        A key of `INTEGRATORS`.

    Raises
    ------
    ValueError
        For an unknown name, listing the registered ones.
    """
    try:
        return INTEGRATORS[name]
    except (KeyError, TypeError):
        raise ValueError(f"simulation.integrator: unknown integrator {name!r}; allowed: {', '.join(INTEGRATORS)}") from None


__all__ = ["ExplicitRK", "INTEGRATORS", "get_integrator"]
