"""Bad command-line input is refused before any work, with exit 2 and the option named."""
from __future__ import annotations

import pytest

from ftcontrol.cli import main


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "o1.txt"
    path.write_text("not a directory")
    return path


@pytest.mark.parametrize("argv", [
    ["simulate", "examples/example.toml", "--out", "{file}"],
    ["reproduce", "manipulator", "--quick", "--out", "{file}"],
    ["demo", "--out", "{file}"],
])
def test_an_output_directory_that_is_a_file(argv, a_file, capsys):
    assert main([a.format(file=a_file) for a in argv]) == 2
    assert "--out" in capsys.readouterr().err


def test_tune_into_a_missing_directory(tmp_path, capsys):
    assert main(["tune", "examples/example.toml", "--settling-time", "2", "--out", str(tmp_path / "no" / "x.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_check_refuses_an_unknown_ignore_id(capsys):
    assert main(["check", "examples/example.toml", "--ignore", "ZZZ"]) == 2
    assert "unknown finding id" in capsys.readouterr().err
    assert main(["check", "examples/example.toml", "--ignore", "D3", "S1", "--format", "json"]) in (0, 1)


@pytest.mark.parametrize("extra, word", [(["--workers", "0"], "workers"), (["--scheduler", "nonsense"], "scheduler")])
def test_montecarlo_refuses_bad_execution_options(tmp_path, extra, word, capsys):
    argv = ["montecarlo", "examples/example.toml", "--runs", "2", "--radius", "0.1", "--out", str(tmp_path / "mc"), "--no-progress", *extra]
    try:
        code = main(argv)
    except SystemExit as stop:  # a usage error, found by argparse before anything runs
        code = stop.code
    assert code == 2
    assert word in capsys.readouterr().err
    assert not (tmp_path / "mc").exists()  # a refused batch leaves nothing that would block the corrected rerun


def test_a_law_that_is_non_finite_at_the_first_tick_reports_instead_of_crashing(tmp_path, capsys):
    bad = tmp_path / "nan.toml"
    bad.write_text('[plant]\nstates = ["x1", "x2"]\ninput = "u"\nf = ["0", "log(x1 - 1)"]\n[simulation]\nduration = 0.1\nx0 = [0.5, 0.0]\n')
    # log(x1 - 1) at x1(0) = 0.5 is refused at set-up now (symbolic.problem.setup_values), naming the field
    assert main(["simulate", str(bad), "--format", "json"]) == 2
    err = capsys.readouterr().err
    assert "plant.f[1]: 'log(x1 - 1)' is not finite at x1 = 0.5, x2 = 0 (x0, t = 0)" in err and "Traceback" not in err
