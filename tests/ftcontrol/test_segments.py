"""The bounded-memory runner (`ftcontrol.simulation.segments`): segments, thinning, refusals, Ctrl-C."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import ftcontrol
from ftcontrol.simulation import engine_for
from ftcontrol.simulation.api import apply_overrides
from ftcontrol.simulation.layout import record_slices
from ftcontrol.simulation.runner import initial_state
from ftcontrol.simulation.segments import (SEGMENT_TICKS, check_record, compile_segment_kernel, first_tick_at,
                                           run_segments)
from ftcontrol.simulation.summaries import StreamSummary
from symbolic.codegen.compiler import find_compiler
from symbolic.errors import InputError

needs_gcc = pytest.mark.skipif(find_compiler() is None, reason="needs gcc")


@pytest.fixture(scope="module")
def short():
    """The manipulator over 2.5 s: 2500 ticks, more than one segment, not a multiple of one."""
    problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), {"duration": 2.5, "simulation.metrics_from": 1.0})
    return problem


@needs_gcc
@pytest.mark.parametrize("segment", [1, 7, 1000, SEGMENT_TICKS, 10**6])
def test_segment_boundaries_do_not_change_the_run(short, segment):
    eng = engine_for(short)
    kern = eng.kernel()
    z0 = initial_state(eng.model)
    whole = run_segments(kern, z0, eng.samples, 1, segment=eng.samples)
    got = run_segments(kern, z0, eng.samples, 1, segment=segment)
    assert got.shape == (eng.samples, kern.rows)
    np.testing.assert_array_equal(got, whole)
    assert np.count_nonzero(whole[:, record_slices(eng.model)["event"]]) > 100  # event-triggered: ulps would show


@needs_gcc
@pytest.mark.parametrize("every", [2, 7, 997, 3000])
def test_thinning_keeps_the_slices_of_the_full_record(short, every):
    full = ftcontrol.simulate(short, verify=False)
    thin = ftcontrol.simulate(short, verify=False, record=every)
    for name in ("time", "states", "inputs", "u_star", "dhat", "disturbance", "theta", "events", "e1"):
        np.testing.assert_array_equal(getattr(thin, name), getattr(full, name)[..., ::every], err_msg=name)
    # metrics of a thinned run come from every tick: equal to those of the full record
    a, b = full.metrics(), thin.metrics()
    for key in ("samples", "events", "events_per_channel", "settling_time", "status"):
        assert b[key] == a[key], key
    np.testing.assert_allclose(b["rms_error_after"], a["rms_error_after"], rtol=1e-12)
    for key in ("ise", "iae", "itae", "overshoot", "control_tv"):  # accumulated segment by segment
        np.testing.assert_allclose(b[key], a[key], rtol=1e-9, atol=0, err_msg=key)
        assert min(a[key]) > 0, key
    assert b["record_every"] == every and a["events"] > 100


@needs_gcc
def test_metrics_only_keeps_no_samples(short):
    full = ftcontrol.simulate(short, verify=False).metrics()
    res = ftcontrol.simulate(short, verify=False, record="metrics")
    assert res.states.shape == (4, 0) and res.time.size == 0 and res.status == "ok"
    got = res.metrics()
    assert got["events"] == full["events"] and got["settling_time"] == full["settling_time"]
    for key in ("ise", "iae", "itae", "overshoot", "control_tv"):
        np.testing.assert_allclose(got[key], full[key], rtol=1e-9, atol=0, err_msg=key)


def test_faults_are_found_in_a_thinned_run():
    """A diverging run: the fault time and message do not depend on what is kept."""
    problem = ftcontrol.load_problem("manipulator")
    kw = dict(verify=False, duration=2.0, **{"simulation.divergence_bound": 1.2})
    full = ftcontrol.simulate(problem, **kw)
    assert full.status == "diverged"
    for record in (3, "metrics"):
        thin = ftcontrol.simulate(problem, record=record, **kw)
        assert (thin.status, thin.message, thin.status_time) == (full.status, full.message, full.status_time)
    thin = ftcontrol.simulate(problem, record=3, **kw)
    np.testing.assert_array_equal(thin.states, full.states[:, ::3])


def test_casadi_segments_equal_the_native_kernel():
    """Without gcc (or compiled=False) the segments are CasADi's mapaccum: the same run as the exact kernel."""
    problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), {"duration": 0.3})
    eng = engine_for(problem)
    z0 = initial_state(eng.model)
    vm = compile_segment_kernel(eng.step, "exact", 4, compiled=False)
    assert vm.math == "exact"
    got = run_segments(vm, z0, eng.samples, 1, segment=128)  # 128, 128, 44: tails too
    if find_compiler() is not None:
        np.testing.assert_array_equal(got, run_segments(eng.kernel("exact"), z0, eng.samples, 1))
    summ = StreamSummary(record_slices(eng.model), 0.01, first_tick_at(0.1, eng.model.sample_time))
    thin = run_segments(vm, z0, eng.samples, 5, summ, segment=128)
    np.testing.assert_array_equal(thin, got[::5])
    assert summ.samples == eng.samples and summ.events == np.count_nonzero(got[:, record_slices(eng.model)["event"]].any(axis=1))


def test_first_tick_of_the_metrics_window():
    t = np.arange(10000) * 1e-3
    for start in (0.0, 3.0, 0.0015, 2.9999999999999, 9.999):
        assert first_tick_at(start, 1e-3) == int(np.searchsorted(t, start - 1e-12))


def test_too_long_a_record_is_refused_before_allocation(monkeypatch):
    problem = ftcontrol.load_problem("manipulator")
    with pytest.raises(InputError, match=r"simulation\.duration: 2e\+07 ticks would keep 2e\+07 samples; at most 1e\+07 .*"
                                         r"\(3204 MiB\): record=k keeps every k-th sample \(k = 2"):
        ftcontrol.simulate(problem, verify=False, duration=2e4)
    from ftcontrol.simulation import segments

    monkeypatch.setattr(segments, "available_memory", lambda: 100 * 2**20)
    with pytest.raises(InputError, match=r"record: keeping 1e\+06 samples of 21 values needs 160 MiB, more than 80% of the "
                                         r"100 MiB available"):
        ftcontrol.simulate(problem, verify=False, duration=1000.0)
    assert check_record(1000, 10**6, 21, 10**7, "here") == 1000  # thinned, it fits
    with pytest.raises(InputError, match="record: must be 'all', 'metrics' or a whole number"):
        ftcontrol.simulate(problem, verify=False, record=0)
    with pytest.raises(InputError, match="vector_math: must be 'libmvec'"):
        ftcontrol.simulate(problem, verify=False, vector_math="fast")


@needs_gcc
def test_ctrl_c_interrupts_a_long_run_promptly():
    """SIGINT during a 2000 s run (2e6 ticks, seconds of native code) is answered within one segment.

    The child builds and compiles the loop first, then says "ready" and starts the run, so
    the signal lands inside it; KeyboardInterrupt then exits 130 as the CLI does.
    """
    driver = textwrap.dedent("""
        import sys, time
        import ftcontrol
        from ftcontrol.simulation import engine_for
        from ftcontrol.simulation.api import apply_overrides
        problem, _ = apply_overrides(ftcontrol.load_problem("manipulator"), {"duration": 2000.0})
        engine_for(problem).kernel()  # built and compiled before the signal
        print("ready", flush=True)
        t0 = time.monotonic()
        try:
            ftcontrol.simulate(problem, verify=False, record="metrics")
        except KeyboardInterrupt:
            print(f"interrupted after {time.monotonic() - t0:.3f} s", flush=True)
            sys.exit(130)
        print("completed", flush=True)
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", driver], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        time.sleep(0.5)  # inside the run: it takes > 2 s of CPU
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=60)
        waited = time.monotonic() - sent
        out = proc.stdout.read()
    finally:
        proc.kill()
    assert rc == 130 and out.startswith("interrupted after"), (rc, out, proc.stderr.read())
    assert waited < 10.0  # a hang guard: measured about 0.6 s including the interpreter's exit


@pytest.mark.parametrize("first_after", [0, 7, 10, 49])
def test_stream_window_metrics_do_not_depend_on_the_segment_seams(first_after):
    """Random rows fed in segments (a seam at tick 7 and 20): the same ISE, IAE, ITAE,
    overshoot and control TV as `compute_metrics` of the whole record."""
    from ftcontrol.simulation import metrics as M
    from ftcontrol.simulation.summaries import stream_metrics

    rng = np.random.default_rng(4)
    N, dt = 50, 0.01
    slices = {"e1": slice(0, 2), "u": slice(2, 5), "event": slice(5, 7), "fault": slice(7, 8)}
    Y = np.zeros((N, 8))
    Y[:, 0:2] = np.cumsum(rng.standard_normal((N, 2)), axis=0) * 0.1 + [0.5, -0.3]
    Y[:, 2:5] = rng.standard_normal((N, 3))
    s = StreamSummary(slices, band=0.01, first_after=first_after)
    for a, b in ((0, 7), (7, 20), (20, N)):
        s.update(Y[a:b], a)
    got = stream_metrics(s, dt, "ok", 0)
    t = np.arange(N) * dt
    want = M.compute_metrics(t, Y[:, 2:5].T, Y[:, 5:7].T, Y[:, 0:2].T, np.zeros((2, N)), np.ones((2, N)), dt, 0.01,
                             first_after * dt, "ok")
    np.testing.assert_allclose(got["overshoot"], want["overshoot"], rtol=1e-12)
    for key in ("ise", "iae", "itae", "control_tv"):
        if first_after == N - 1:  # a one-tick window has no integral
            assert got[key] == want[key] == [None] * len(want[key]), key
        else:
            np.testing.assert_allclose(got[key], want[key], rtol=1e-12, atol=1e-15, err_msg=key)
    assert max(want["overshoot"]) > 0
