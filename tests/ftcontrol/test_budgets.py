"""Requests out of reach are refused before anything is allocated, with the number and the limit.

Each case used to exhaust memory or hang: 10^7 recorded samples (std::bad_alloc), ``substeps
= 1e9`` (hung), ``--runs 1e12`` and a 1000^3 grid (memory, while planning the chunks). The
refusals must come at once: the hang guards are generous (a loaded CI machine), but far
below what the work itself would take.
"""
from __future__ import annotations

import time

import pytest

import ftcontrol
from ftcontrol import budgets
from ftcontrol.cli import main
from symbolic.errors import InputError

DI = '[plant]\nmodel = "double-integrator"\n[simulation]\nx0 = [-1.0, 0.0]\n'


def _file(tmp_path, extra: str):
    path = tmp_path / "p.toml"
    path.write_text(DI.replace("[simulation]\n", "[simulation]\n" + extra))
    return str(path)


def test_a_record_beyond_the_memory_budget_is_refused_before_simulating(tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["simulate", _file(tmp_path, "duration = 100000.0\nsubsteps = 1\n")]) == 2  # 10^8 samples, 10^8 steps
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 30
    assert "simulation.duration: records 1e+08 samples x" in err and "the limit is 4.29 GB" in err
    assert "verification" not in err  # refused before the check and the simulation


def test_the_memory_estimate_scales_with_samples_and_record_width():
    p = ftcontrol.load_problem("manipulator")
    assert budgets.record_rows(p) == 21  # 4 states + 7 x 2 channels + 3 flags (ftcontrol.simulation.layout.RECORD)
    from ftcontrol.simulation import engine_for

    assert engine_for(p, "proposed").kernel().rows == budgets.record_rows(p)
    assert budgets.check_recorded_run(p) == budgets.samples_of(p) * 21 * budgets.BYTES_PER_RECORDED_VALUE


@pytest.mark.parametrize("extra, words", [("substeps = 1000000000\n", f"at most {budgets.MAX_SUBSTEPS} substeps"),
                                          ("duration = 5000.0\nsubsteps = 1000\n", "integrator steps per run; the limit is 1e+08")])
def test_integration_work_beyond_the_budget_is_refused(tmp_path, capsys, extra, words):
    t0 = time.perf_counter()
    assert main(["simulate", _file(tmp_path, extra)]) == 2
    assert words in capsys.readouterr().err
    assert time.perf_counter() - t0 < 30


def test_runs_beyond_the_batch_budget_are_refused_at_once(tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["montecarlo", _file(tmp_path, ""), "--runs", str(10**12), "--radius", "0.1", "--out", str(tmp_path / "mc"),
                 "--no-progress"]) == 2
    assert "1e+12 rows; at most 1e+07 rows" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 30 and not (tmp_path / "mc").exists()


def test_a_grid_beyond_the_budget_is_refused_before_its_points_are_built():
    grid = {"trigger.eta": [0.1 + k * 1e-4 for k in range(1000)], "trigger.sigma": [0.1 + k * 1e-4 for k in range(1000)],
            "trigger.mu": [1.0 + k * 1e-4 for k in range(1000)]}
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=f"has 1e\\+09 points; at most {budgets.MAX_GRID_POINTS}"):
        ftcontrol.sweep(ftcontrol.load_problem("examples/example.toml"), grid)
    assert time.perf_counter() - t0 < 30
