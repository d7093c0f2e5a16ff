"""Numbers-only rules of the fixed-time design, each in one place.

* `lyapunov_exponents`: ``p = (1 + gamma1)/2``, ``q = (1 + gamma2)/2`` of
  ``V' <= -a1 V^p - a2 V^q`` (the settling-time bounds, the tuner, the fixed-time trigger);
* `patch_plan` and `default_patch_smoothness`: which ``sig`` terms of each backstepping
  step are patched near zero, and how smoothly (both derivation routes and the checker).

No SymPy, no CasADi: `verification` reads these at check time.
"""
from __future__ import annotations

from typing import Optional

from ..errors import DerivationError


def lyapunov_exponents(gamma1: float, gamma2: float) -> tuple[float, float]:
    """``p = (1 + gamma1)/2`` and ``q = (1 + gamma2)/2``: the exponents of ``V' <= -a1 V^p - a2 V^q``.

    The one place this rule lives: the settling-time bounds (Lemma 1, Eq. (40)), the
    tuner and the fixed-time trigger's ``theta^p, theta^q`` terms all use it.

    Parameters
    ----------
    gamma1, gamma2 : float
        Controller exponents (`ControllerSettings`).

    Returns
    -------
    (float, float)
        ``(p, q)``.
    """
    return (1.0 + gamma1) / 2.0, (1.0 + gamma2) / 2.0


def default_patch_smoothness(n: int) -> int:
    """``m`` of the patch: C1 cubic for ``n <= 2``, ``C^(n-1)`` for ``n >= 3`` (quintic at ``n = 3``).

    ``alpha_1`` is differentiated ``n - 1`` times on the way to ``u*`` (errata R3:
    ``alpha_i`` must be ``C^(n-i)``), so ``u*`` is continuous only with ``m >= n - 1``.

    Parameters
    ----------
    n : int
        Order of the channel.

    Returns
    -------
    int
        The patch smoothness ``m``.
    """
    return 1 if n <= 2 else n - 1


def patch_plan(n: int, gamma1: float, gamma2: float, smoothness: Optional[int] = None) -> tuple:
    """Per step ``i = 1..n``: the patch smoothness of ``sig(., gamma1)`` and ``sig(., gamma2)``.

    The one place the patch rule lives (both derivation routes and the checker read
    it). ``None`` means "not patched": ``gamma1 < 1`` is patched in every step, ``u*``
    included (errata R5: a Lipschitz ``u*`` for the trigger); for ``n >= 3``,
    ``gamma2`` is patched in step ``i < n`` when ``gamma2 < n - i + 1`` (errata R3:
    ``alpha_i`` must be ``C^(n-i)``) unless it is an odd integer (then
    ``sig(e, gamma2) = e^gamma2`` is a polynomial).

    Parameters
    ----------
    n : int
        Channel order.
    gamma1, gamma2 : float
        The controller exponents (`ControllerSettings`).
    smoothness : int, optional
        Patch smoothness ``m`` for every patched term; default
        `default_patch_smoothness` of ``n``.

    Returns
    -------
    tuple of (int or None, int or None)
        ``n`` pairs ``(m1, m2)``, step 1 first.

    Raises
    ------
    DerivationError
        When ``gamma2 >= 3`` would need a patch (the odd patch is monotone only below 3).
    """
    m = default_patch_smoothness(n) if smoothness is None else int(smoothness)
    odd_int = float(gamma2).is_integer() and int(gamma2) % 2 == 1
    plan = []
    for i in range(1, n + 1):
        m1 = m if gamma1 < 1 else None
        m2 = None
        if n >= 3 and i < n and gamma2 < n - i + 1 and not odd_int:
            if gamma2 >= 3:
                raise DerivationError(
                    f"controller.gamma2: {float(gamma2):g} needs a patch in step {i} (alpha_{i} must be C^{n - i}), but "
                    "the odd polynomial patch is monotone only for exponents below 3; choose gamma2 < 3, "
                    f"an odd integer, or gamma2 >= {n}"
                )
            m2 = m
        plan.append((m1, m2))
    return tuple(plan)


__all__ = ["lyapunov_exponents", "default_patch_smoothness", "patch_plan"]
