"""SIMD lanes reduce the run summaries in the kernel: the same numbers as `summarise` on every tick's signals."""
from __future__ import annotations

import numpy as np
import pytest

import ftcontrol
from ftcontrol.batch.plan import initial_states
from ftcontrol.simulation import engine_for
from ftcontrol.simulation.api import apply_overrides
from ftcontrol.simulation.lockstep import summarise, summary_rows
from ftcontrol.simulation.runner import initial_state
from ftcontrol.simulation.simd import CHANNEL_SUMS, cpu_flags, resolve_vector_math
from symbolic.codegen.compiler import find_compiler

pytestmark = pytest.mark.skipif(find_compiler() is None or "avx2" not in cpu_flags(), reason="needs gcc and an AVX2 CPU")


HEALTHY = {"duration": 1.5, "simulation.metrics_from": 0.5}  # some runs settle
FAULTY = {"duration": 1.0, "simulation.metrics_from": 0.2, "simulation.divergence_bound": 6.0}  # some runs diverge


@pytest.mark.parametrize("overrides, vector_math", [(HEALTHY, "libmvec"), (FAULTY, "libmvec"), (FAULTY, "exact")])
def test_reduced_summaries_equal_summarise_of_every_tick(overrides, vector_math):
    problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), overrides)
    eng, s = engine_for(problem), problem.simulation
    math, W = resolve_vector_math(vector_math)
    x0s = initial_states(eng.model.x0, 0.6, 5, 0, W + 3)  # two groups, the second padded
    got = eng.summaries(x0s, band=s.settle_band, metrics_from=s.metrics_from, lanes=W, vector_math=math)
    # the same kernel without the reduction: every tick's signals, reduced by summarise
    fn = eng.summary_function(W, s.settle_band, 2, 1, math, None)
    rows = summary_rows(eng.model)
    assert fn.size1_out(0) == rows == eng.model.m + 3 + eng.model.nu
    Z0 = np.empty((2 * W, eng.layout.size))
    for b in range(2 * W):
        Z0[b] = initial_state(eng.model, x0s[min(b, len(x0s) - 1)])
    out = np.empty((2, eng.samples, W, rows))
    buf, evaluate = fn.buffer()
    buf.set_arg(0, memoryview(Z0))
    buf.set_res(0, memoryview(out))
    evaluate()
    parts = [summarise(out[g], eng.model.sample_time, s.metrics_from, eng.model.m) for g in range(2)]
    for name in ("fault_index", "fault_code", "settle_index", "events"):
        np.testing.assert_array_equal(got[name], np.concatenate([p[name] for p in parts])[: len(x0s)], err_msg=name)
    for name in CHANNEL_SUMS + ("sum_abs_du_after",):  # the window sums and the overshoot of every channel/input
        want = np.concatenate([p[name] for p in parts])[: len(x0s)]
        ok = got["fault_code"] == 0  # a faulty run's sums run on past its fault (NaN there); the table drops them
        np.testing.assert_allclose(got[name][ok], want[ok], rtol=1e-12, atol=0, err_msg=name)
        assert np.count_nonzero(want[ok]) > 0, name
    assert got["ticks_after"] == parts[0]["ticks_after"]
    if "simulation.divergence_bound" in overrides:
        assert (got["fault_code"] == 4).any() and (got["fault_code"] == 0).any()
    else:
        assert (got["settle_index"] > 0).any() and got["events"].min() > 100
