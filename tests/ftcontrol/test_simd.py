"""SIMD lock-step lanes (`ftcontrol.simulation.simd`) against the scalar compiled lanes.

``vector_math="exact"`` must reproduce the scalar path bit for bit (same libm, same
IEEE operations per lane); ``"libmvec"`` may differ by ulps per call, so only the
run summaries that an ulp cannot move much are compared; non-finite values must
still stop a run with its fault code on both.
"""
from __future__ import annotations

import dataclasses
import warnings

import casadi as ca
import numpy as np
import pytest

import ftcontrol
from ftcontrol.simulation import engine_for
from ftcontrol.simulation.runner import Engine, first_fault
from ftcontrol.batch.plan import initial_states
from ftcontrol.simulation.simd import Unsupported, cpu_flags as _cpu_flags, vector_summary_source
from symbolic.codegen.compiler import find_compiler
from symbolic.problem.settings import TriggerSettings

from loops import double_integrator_loop

pytestmark = pytest.mark.skipif(find_compiler() is None or "avx2" not in _cpu_flags(), reason="needs gcc and an AVX2 CPU")


@pytest.fixture(scope="module")
def manipulator():
    problem = ftcontrol.load_problem("manipulator")
    model = engine_for(problem, "proposed").model
    eng = Engine(model, 2000)  # 2 s: enough for events and settling-band crossings, lean on CPU
    x0s = initial_states(model.x0, 0.5, 0, 0, 8)
    return eng, x0s, problem.simulation.settle_band


def _summaries(eng, x0s, band, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a silent scalar fallback would make the test vacuous
        return eng.summaries(x0s, band=band, metrics_from=0.5, **kw)


def test_exact_vector_math_is_bit_identical_to_scalar_lanes(manipulator):
    eng, x0s, band = manipulator
    ref = _summaries(eng, x0s, band, lanes=4)
    got = _summaries(eng, x0s, band, lanes=4, vector_math="exact")
    for name in ref:
        np.testing.assert_array_equal(got[name], ref[name], err_msg=name)


def test_libmvec_lanes_agree_on_what_an_ulp_cannot_move(manipulator):
    eng, x0s, band = manipulator
    ref = _summaries(eng, x0s, band, lanes=4)
    got = _summaries(eng, x0s, band, lanes=4, vector_math="libmvec")
    np.testing.assert_array_equal(got["fault_code"], ref["fault_code"])
    assert np.all(np.abs(got["settle_index"] - ref["settle_index"]) <= 5)  # ticks
    # an ulp may tip a trigger decision, which shifts a few later events, not the count's scale
    assert np.all(np.abs(got["events"] - ref["events"]) <= 0.02 * ref["events"] + 2)
    np.testing.assert_allclose(got["sum_sq_after"], ref["sum_sq_after"], rtol=0.02)


def test_padded_tail_lanes_do_not_leak_into_results(manipulator):
    eng, x0s, band = manipulator
    full = _summaries(eng, x0s, band, lanes=4, vector_math="exact")
    part = _summaries(eng, x0s[:3], band, lanes=4, vector_math="exact")  # one group, one padded lane
    for name in ("events", "settle_index", "sum_sq_after"):
        np.testing.assert_array_equal(part[name], full[name][:3])


@pytest.mark.parametrize("math", ["exact", "libmvec"])
def test_state_dependent_nan_still_stops_the_run(math):
    """A NaN that depends on the lane's state (so it is vectorised, not hoisted as time-only)."""
    model = double_integrator_loop(TriggerSettings(kind="periodic"))
    t = ca.SX.sym("t"); x = ca.SX.sym("x", 2)
    dist = ca.sqrt(0.5 - t) * (1 + x[0] ** 2)  # NaN for t > 0.5 in every lane
    model = dataclasses.replace(model, disturbance=ca.Function("dist", [t, x], [dist]))
    eng = Engine(model, 1000)
    j, code = first_fault(eng.run())
    assert code == 1 and j == 500
    out = _summaries(eng, np.array([[-1.5, 0.0], [1.0, 0.3], [0.2, -0.1], [0.0, 0.0]]), 0.05, lanes=4, vector_math=math)
    assert list(out["fault_code"]) == [1] * 4 and list(out["fault_index"]) == [500] * 4


def test_unknown_instruction_is_refused():
    src = "static int casadi_f0(const casadi_real** arg) {\n  casadi_real a000;\n  a000=mystery[3];\n  return 0;\n}\n"
    with pytest.raises(Unsupported, match="mystery"):
        vector_summary_source(src, 4, 1, 1, 10)
