"""Built-in plant models, and the Euler-Lagrange route that builds them.

* `symbolic.models.catalog`: `MODELS` and `build_model(name, **parameters)`, each model
  with its nominal parameters and units (docs/models.md);
* `symbolic.models.lagrangian`: Lagrange's equations and the computed-torque channels
  of a fully actuated mechanical system.

The names below load on first use.
"""
from .._lazy import lazy_exports

_EXPORTS = {
    "MODELS": "catalog",
    "MODEL_PARAMETERS": "catalog",
    "Parameter": "catalog",
    "build_model": "catalog",
    "limit_thrust": "catalog",
    "quadrotor_mass": "catalog",
    "thrust_and_tilt": "catalog",
    "two_link_equations": "catalog",
    "EulerLagrangeModel": "lagrangian",
    "computed_torque_plant": "lagrangian",
    "euler_lagrange_from_lagrangian": "lagrangian",
    "lagranges_equations": "lagrangian",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = list(_EXPORTS)
