"""Batch messages name an option as the caller writes it: ``--resume`` on the command line, ``resume=True`` in Python.

The batch layer (`ftcontrol.batch.store`, `.executors`, `.montecarlo`) is shared by the CLI
and the API; `ftcontrol.batch.frontend` knows which one called. Before, both were told
"pass --resume (resume=True)".
"""
from __future__ import annotations

import pytest

import ftcontrol
from ftcontrol.batch.frontend import command_line, leave_out, option
from ftcontrol.cli import main
from symbolic.errors import InputError

EXAMPLE = "examples/example.toml"


def _mc(out, *extra):
    return ["montecarlo", EXAMPLE, "--runs", "2", "--radius", "0.1", "--chunk-size", "2", "--out", str(out), "--no-progress", *extra]


def test_option_spells_flags_inside_the_cli_and_keywords_outside():
    assert option("resume") == "resume=True" and option("scheduler", "processes") == "scheduler='processes'"
    assert leave_out("scheduler") == "leave scheduler=None"
    with pytest.raises(RuntimeError):
        with command_line():
            assert option("resume") == "--resume" and option("chunk_size", 8) == "--chunk-size 8"
            assert option("scheduler", "processes") == "--scheduler processes"
            assert leave_out("scheduler") == "leave --scheduler out"
            raise RuntimeError  # the front end is restored even when the command fails
    assert option("overwrite") == "overwrite=True"


def test_a_second_batch_into_the_same_directory_names_the_callers_option(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(_mc(out)) == 0
    capsys.readouterr()
    assert main(_mc(out)) == 2
    err = capsys.readouterr().err
    assert "pass --resume to complete it, --overwrite to start it again" in err and "resume=True" not in err
    problem = ftcontrol.load_problem(str(tmp_path / "mc" / "problem.toml"))
    with pytest.raises(InputError) as api:
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, chunk_size=2, out=out)
    text = str(api.value)
    assert "pass resume=True to complete it, overwrite=True to start it again" in text and "--" not in text
    with pytest.raises(InputError, match=r"resume=True continues .* overwrite=True replaces it"):
        ftcontrol.monte_carlo(problem, runs=2, radius=0.1, chunk_size=2, out=out, resume=True, overwrite=True)


def test_workers_with_a_dask_scheduler_names_the_callers_option(tmp_path, capsys):
    assert main(_mc(tmp_path / "mc", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9")) == 2
    err = capsys.readouterr().err
    assert "use --scheduler processes for a local pool" in err and "scheduler='processes'" not in err
    problem = ftcontrol.load_problem(EXAMPLE)
    with pytest.raises(InputError, match=r"use scheduler='processes' for a local pool") as api:
        ftcontrol.monte_carlo(problem, runs=2, workers=2, scheduler="tcp://127.0.0.1:9")
    assert "--" not in str(api.value)
