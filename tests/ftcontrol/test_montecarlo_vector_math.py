"""Monte Carlo and sweeps with ``vector_math="libmvec"`` (SIMD lanes, vector libm; the default).

`simulate()` uses the same libmvec calls by default, so a row equals `simulate()`
from its x0 bit for bit; the batch keeps the same rows for 1 or 2 workers and any
chunking, and a configuration hash that keeps it apart from the exact path.
"""
from __future__ import annotations

import hashlib
import json
import warnings

import numpy as np
import pytest

import ftcontrol
from ftcontrol.cli import main
from ftcontrol.simulation.simd import cpu_flags as _cpu_flags
from symbolic.codegen.compiler import find_compiler
from symbolic.errors import InputError

pytestmark = pytest.mark.skipif(find_compiler() is None or "avx2" not in _cpu_flags(), reason="needs gcc and an AVX2 CPU")

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}


@pytest.fixture(scope="module")
def problem():
    from ftcontrol.batch.plan import point_problem

    return point_problem(ftcontrol.load_problem("manipulator"), SHORT.items())


@pytest.fixture(autouse=True)
def no_silent_fallback():
    # The engine falls back to scalar lanes with a RuntimeWarning; as an error it fails
    # the chunk, so a test that would otherwise pass on the exact path cannot.
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_libmvec_one_or_two_workers_byte_identical(problem, tmp_path):
    kw = dict(runs=10, radius=0.5, seed=11, chunk_size=3, vector_math="libmvec")  # 3 runs in 8 lanes: padded tails too
    a = ftcontrol.monte_carlo(problem, workers=1, out=tmp_path / "a", **kw)
    b = ftcontrol.monte_carlo(problem, workers=2, out=tmp_path / "b", **kw)
    assert a.complete and b.complete, (a.meta["failed_chunks"], b.meta["failed_chunks"])
    assert sha(tmp_path / "a" / "results.npz") == sha(tmp_path / "b" / "results.npz")
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    # lanes are independent: another chunking (other lane neighbours) gives the same rows
    c = ftcontrol.monte_carlo(problem, **{**kw, "chunk_size": 10})
    for name in ("run", "x0", "settling_time", "rms_after", "events", "status"):
        np.testing.assert_array_equal(c[name], a[name], err_msg=name)


@pytest.mark.parametrize("vector_math", [None, "exact"])
def test_rows_equal_simulate_bit_for_bit(vector_math):
    """The full 10 s manipulator (about 4000 events per run, where one ulp tips a trigger):
    each row equals simulate() from its x0 with the same vector_math, the default included."""
    problem = ftcontrol.load_problem("manipulator")
    res = ftcontrol.monte_carlo(problem, runs=8, radius=0.5, seed=3, chunk_size=8, vector_math=vector_math)
    assert res.complete and res.meta["vector_math"] == (vector_math or "libmvec")
    settled = 0
    for i in range(8):
        m = ftcontrol.simulate(problem, x0=tuple(res["x0"][i]), verify=False, vector_math=vector_math or "libmvec")
        assert m.info["vector_math"] == (vector_math or "libmvec")
        mm = m.metrics()
        assert res["status"][i] == m.status == "ok"
        assert res["events"][i] == mm["events"]
        if mm["settling_time"] is None:
            assert np.isnan(res["settling_time"][i])
        else:
            settled += 1
            assert res["settling_time"][i] == mm["settling_time"]
        # the RMS sums run in another order (per lane vs per run): equal to rounding
        np.testing.assert_allclose(res["rms_after"][i], mm["rms_error_after"], rtol=1e-12)
    assert settled >= 6  # the settling comparison is not vacuous


def test_the_two_arithmetics_differ_only_by_ulps():
    """libmvec and scalar libm are both kept: the same run differs by ulps per call, not more."""
    problem = ftcontrol.load_problem("manipulator")
    a = ftcontrol.simulate(problem, verify=False, duration=1.0)
    b = ftcontrol.simulate(problem, verify=False, duration=1.0, vector_math="exact")
    assert a.info["vector_math"] == "libmvec" and b.info["vector_math"] == "exact"
    assert not np.array_equal(a.states, b.states)  # the option does change the arithmetic
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-6)


def test_vector_math_is_part_of_the_configuration(problem, tmp_path):
    out = tmp_path / "mc"
    ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["vector_math"] == "libmvec"
    with pytest.raises(InputError, match="holds another batch"):  # a resume must not mix the two paths
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out, resume=True, vector_math="exact")
    # None and "libmvec" are the same configuration (same hash): the resume is accepted
    ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out, resume=True, vector_math="libmvec")


@pytest.mark.parametrize("bad", ["fast", 1, "LIBMVEC"])
def test_bad_vector_math_names_the_field(problem, bad):
    with pytest.raises(InputError, match="vector_math.*'exact', 'libmvec'"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, vector_math=bad)
    with pytest.raises(InputError, match="vector_math"):
        ftcontrol.sweep(problem, {"trigger.eta": [0.3]}, vector_math=bad)


def test_cli_vector_math_flag(problem, tmp_path, capsys):
    from symbolic.problem.file import write_problem

    toml = tmp_path / "p.toml"
    write_problem(toml, problem)
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert "--vector-math {exact,libmvec}" in text and "bit-identical" in text and "deterministic" in text
    assert "libmvec (default)" in text
    out = tmp_path / "sw"
    assert main(["sweep", str(toml), "--set", "trigger.eta=0.2,0.3", "--vector-math", "libmvec", "--out", str(out),
                 "--no-progress"]) == 0
    assert json.loads((out / "manifest.json").read_text())["config"]["vector_math"] == "libmvec"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", str(toml), "--runs", "2", "--radius", "0.1", "--vector-math", "fast", "--out", str(tmp_path / "z")])
    assert exc.value.code == 2 and "invalid choice: 'fast'" in capsys.readouterr().err
