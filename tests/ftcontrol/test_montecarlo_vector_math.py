"""Monte Carlo and sweeps with ``vector_math="libmvec"`` (SIMD lanes, vector libm).

The fast path gives up bit-identity with `simulate()` (each libmvec call is within
4 ulp, which can tip a trigger decision) but must keep everything else: the same
rows for 1 or 2 workers and any chunking, statistically the same rows as
`simulate()`, and a configuration hash that keeps it apart from the exact path.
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
from symbolic.compiler import find_compiler
from symbolic.errors import InputError

pytestmark = pytest.mark.skipif(find_compiler() is None or "avx2" not in _cpu_flags(), reason="needs gcc and an AVX2 CPU")

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}


@pytest.fixture(scope="module")
def problem():
    from ftcontrol.execution import point_problem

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


def test_libmvec_rows_agree_with_simulate_statistically():
    """The full 10 s manipulator (about 4000 events per run), where ulps do tip triggers."""
    problem = ftcontrol.load_problem("manipulator")
    res = ftcontrol.monte_carlo(problem, runs=8, radius=0.5, seed=3, chunk_size=8, vector_math="libmvec")
    assert res.complete and res.meta["vector_math"] == "libmvec"
    dt = problem.simulation.sample_time
    settled = 0
    for i in range(8):
        m = ftcontrol.simulate(problem, x0=tuple(res["x0"][i]), verify=False)
        mm = m.metrics()
        assert res["status"][i] == m.status == "ok"
        assert abs(res["events"][i] - mm["events"]) <= 0.02 * mm["events"] + 2
        if mm["settling_time"] is None:
            assert np.isnan(res["settling_time"][i])
        else:
            settled += 1
            assert abs(res["settling_time"][i] - mm["settling_time"]) <= 3 * dt + 1e-12
        np.testing.assert_allclose(res["rms_after"][i], mm["rms_error_after"], rtol=0.02)
    assert settled >= 6  # the settling comparison is not vacuous


def test_vector_math_is_part_of_the_configuration(problem, tmp_path):
    out = tmp_path / "mc"
    ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["vector_math"] == "exact"
    with pytest.raises(InputError, match="holds another batch"):  # a resume must not mix the two paths
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out, resume=True, vector_math="libmvec")
    # None and "exact" are the same configuration (same hash): the resume is accepted
    ftcontrol.monte_carlo(problem, runs=2, radius=0.1, seed=1, out=out, resume=True, vector_math=None)


@pytest.mark.parametrize("bad", ["fast", 1, "LIBMVEC"])
def test_bad_vector_math_names_the_field(problem, bad):
    with pytest.raises(InputError, match="vector_math.*'exact', 'libmvec'"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, vector_math=bad)
    with pytest.raises(InputError, match="vector_math"):
        ftcontrol.sweep(problem, {"trigger.eta": [0.3]}, vector_math=bad)


def test_cli_vector_math_flag(problem, tmp_path, capsys):
    from symbolic.problem_file import write_problem

    toml = tmp_path / "p.toml"
    write_problem(toml, problem)
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert "--vector-math {exact,libmvec}" in text and "bit-identical" in text and "deterministic" in text
    out = tmp_path / "sw"
    assert main(["sweep", str(toml), "--set", "trigger.eta=0.2,0.3", "--vector-math", "libmvec", "--out", str(out),
                 "--no-progress"]) == 0
    assert json.loads((out / "manifest.json").read_text())["config"]["vector_math"] == "libmvec"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", str(toml), "--runs", "2", "--radius", "0.1", "--vector-math", "fast", "--out", str(tmp_path / "z")])
    assert exc.value.code == 2 and "invalid choice: 'fast'" in capsys.readouterr().err
