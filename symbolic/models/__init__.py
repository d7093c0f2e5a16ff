"""Built-in plant models, and the Euler-Lagrange route that builds them.

* `symbolic.models.catalog`: `MODELS` and `build_model(name, **parameters)`, each model
  with its nominal parameters and units (docs/models.md);
* `symbolic.models.quadrotor`: the Section 6.4 quadrotor, its thrust and tilt;
* `symbolic.models.parameter`: `Parameter` (nominal value, unit, range);
* `symbolic.models.lagrangian`: Lagrange's equations and the computed-torque channels
  of a fully actuated mechanical system.

The names below load on first use.
"""
from .._lazy import lazy_exports

_MODULES = {
    "catalog": ("MODELS", "MODEL_PARAMETERS", "build_model", "two_link_equations"),
    "parameter": ("Parameter",),
    "quadrotor": ("limit_thrust", "quadrotor_mass", "thrust_and_tilt"),
    "lagrangian": ("EulerLagrangeModel", "computed_torque_plant", "euler_lagrange_from_lagrangian", "lagranges_equations"),
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _MODULES)
