"""Plant and reference terms whose needed derivatives do not exist are refused at their field.

Backstepping differentiates ``f_i`` and ``g_i`` ``n - i`` times (1-based ``i``) and ``y_r``
``n`` times. ``abs``, ``sign`` and ``sig(x, p)`` lose a derivative at the zero of their
argument (``sign' = 2 DiracDelta``, ``abs'' = 2 DiracDelta``, ``sig(x, 0.5)' ~ |x|^-0.5``);
before this check the fault surfaced as a conversion error naming ``u_star`` or
``alpha_2``, or (``sig``) as a law unbounded at ``x1 = 0``.
"""
from __future__ import annotations

import pytest
import sympy as sp

from symbolic.design.backstepping import derive, derive_channels
from symbolic.codegen.ad import derive_ad
from symbolic.codegen.laws import law_functions
from symbolic.errors import NonSmoothTermError
from symbolic.problem.plant import StrictFeedbackPlant
from symbolic.problem.file import loads_problem
from symbolic.problem.settings import ControllerSettings
from symbolic.design.sig import sig

x1, x2, x3, u, t, a = sp.symbols("x1 x2 x3 u t a", real=True)


def chain(f0=None, g0=sp.S.One, f2=-x3):
    return StrictFeedbackPlant(
        states=(x1, x2, x3), input=u, f=(a * x1**2 if f0 is None else f0, x1 * x2 - sp.sin(x1), f2),
        g=(g0, 1, 2 + sp.sin(x2)), parameters={a: 0.3}, time=t,
    )


@pytest.mark.parametrize("f0, words", [
    (a * sp.Abs(x1), ["'a*abs(x1)'", "differentiated 2 time(s)", "abs(x1) is not smooth at x1 = 0", "DiracDelta",
                      "sqrt(x1**2 + eps**2)"]),
    (sp.sign(x1), ["'sign(x1)'", "order 1 contains DiracDelta", "tanh(x1/eps)"]),
    (sig(x1, sp.Float(0.5)), ["'sig(x1, 0.5)'", "order 1 is unbounded"]),
    (sp.sqrt(sp.Abs(x1)), ["abs(x1)**0.5", "order 1 is unbounded"]),
    (sig(x1, 2), ["order 2 jumps"]),
])
@pytest.mark.parametrize("route", ["sympy", "ad"])
def test_non_smooth_f1_is_refused_naming_the_field(f0, words, route):
    build = derive if route == "sympy" else derive_ad
    with pytest.raises(NonSmoothTermError) as info:
        build(chain(f0), sp.sin(t) / 2, ControllerSettings())
    assert info.value.field == "plant.f[0]"
    for w in words:
        assert w in info.value.message


def test_gain_and_reference_fields_are_named():
    with pytest.raises(NonSmoothTermError) as info:
        derive(chain(g0=2 + sp.Abs(x1)), sp.S.Zero, ControllerSettings())
    assert info.value.field == "plant.g[0]"
    with pytest.raises(NonSmoothTermError) as info:
        derive(chain(), sp.Abs(sp.sin(t)), ControllerSettings())
    assert info.value.field == "reference.y" and "differentiated 3 time(s)" in info.value.message


def test_smooth_enough_terms_are_accepted_and_convert():
    # sig(x1, 2.5) has 2 continuous derivatives (f_1 needs 2); f_3 is not differentiated
    for plant in (chain(sig(x1, sp.Float(2.5))), chain(f2=sp.Abs(x3) + sp.sign(x1))):
        law = derive(plant, sp.sin(t), ControllerSettings())
        law_functions(law)  # converts to CasADi: no DiracDelta anywhere
    # the command filter differentiates no plant term
    derive(chain(a * sp.Abs(x1)), sp.S.Zero, ControllerSettings(singularity="filter"))


def test_channels_are_named_as_the_file_names_them():
    text = (
        '[plant]\n[[plant.channel]]\nstates = ["p1", "v1"]\ninput = "w1"\nf = ["0", "-v1"]\n'
        '[[plant.channel]]\nstates = ["q1", "q2"]\ninput = "w2"\nf = ["abs(q1)", "0"]\n'
        '[reference]\ny = ["sin(t)", "0.5"]\n[simulation]\nx0 = [0.1, 0.0, 0.2, 0.0]\n'
    )
    with pytest.raises(NonSmoothTermError) as info:
        derive_channels(loads_problem(text, source="two.toml"))
    assert info.value.field == "plant.channel[1].f[0]" and info.value.source == "two.toml"
