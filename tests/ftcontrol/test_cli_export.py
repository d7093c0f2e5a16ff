"""``ftcontrol export`` on the command line: files, --overwrite, and bad input (exit 2 naming the option)."""
from __future__ import annotations

from pathlib import Path

import pytest

from ftcontrol.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = str(ROOT / "examples" / "example.toml")


def test_export_writes_the_files_and_refuses_an_existing_directory(tmp_path, capsys):
    out = tmp_path / "ctl"
    assert main(["export", EXAMPLE, "--target", "c", "--prefix", "ex", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["ex.c", "ex.h", "ex_tick.c", "ex_tick.h"]
    assert "wrote" in capsys.readouterr().out
    header = (out / "ex.h").read_text()
    (out / "notes.txt").write_text("mine")
    (out / "ex.h").write_text("stale")
    assert main(["export", EXAMPLE, "--prefix", "ex", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "--overwrite" in err
    assert (out / "ex.h").read_text() == "stale"
    assert main(["export", EXAMPLE, "--prefix", "ex", "--out", str(out), "--overwrite", "--precision", "float"]) == 0
    assert "typedef float ex_real;" in (out / "ex.h").read_text() and header != (out / "ex.h").read_text()
    assert (out / "notes.txt").read_text() == "mine"  # only the controller's files are replaced


@pytest.mark.parametrize("prefix", ["9lives", "a__b", "int", "has-dash", "trailing_", "x" * 25, ""])
def test_bad_prefix_exits_2_naming_the_option_before_any_work(tmp_path, capsys, prefix):
    out = tmp_path / "ctl"
    assert main(["export", EXAMPLE, "--prefix", prefix, "--out", str(out)]) == 2
    assert "--prefix" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("option, value", [("--precision", "half"), ("--reference", "file"), ("--target", "rust")])
def test_bad_choice_exits_2_naming_the_option(tmp_path, capsys, option, value):
    with pytest.raises(SystemExit) as stop:
        main(["export", EXAMPLE, "--prefix", "ex", "--out", str(tmp_path / "ctl"), option, value])
    assert stop.value.code == 2
    assert option in capsys.readouterr().err


def test_out_that_is_a_file_exits_2(tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("keep")
    assert main(["export", EXAMPLE, "--prefix", "ex", "--out", str(blocker), "--overwrite"]) == 2
    assert "not a directory" in capsys.readouterr().err and blocker.read_text() == "keep"


def test_reference_input_in_filter_mode_exits_2(tmp_path, capsys):
    problem = tmp_path / "filter.toml"
    problem.write_text(Path(EXAMPLE).read_text().replace('singularity = "patched"', 'singularity = "filter"'))
    assert main(["export", str(problem), "--prefix", "ex", "--out", str(tmp_path / "ctl"), "--reference", "input"]) == 2
    assert "--reference" in capsys.readouterr().err and not (tmp_path / "ctl").exists()


def test_bad_problem_exits_2_naming_file_and_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    text = Path(EXAMPLE).read_text()
    assert "sample_time = 0.001" in text
    bad.write_text(text.replace("sample_time = 0.001", "sample_time = -1.0"))
    assert main(["export", str(bad), "--prefix", "ex", "--out", str(tmp_path / "ctl")]) == 2
    err = capsys.readouterr().err
    assert "sample_time" in err and "bad.toml" in err and not (tmp_path / "ctl").exists()


def test_help_names_the_contract_and_derive_points_to_export(capsys):
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    out = capsys.readouterr().out
    for word in ("NAME_step", "--prefix", "--precision", "--reference", "--overwrite", "exit codes", "delay"):
        assert word in out
    with pytest.raises(SystemExit):
        main(["derive", "--help"])
    assert "ftcontrol export" in capsys.readouterr().out


def test_a_network_delay_is_left_to_the_plant_and_said_so(tmp_path, capsys):
    """The pendulum has simulation.delay = 2 ms: the export runs, notes it, and the header explains it."""
    out = tmp_path / "pend"
    assert main(["export", str(ROOT / "examples" / "pendulum.toml"), "--prefix", "pend", "--out", str(out)]) == 0
    assert "simulation.delay = 0.002 s is not part of the exported controller" in capsys.readouterr().err
    header = (out / "pend.h").read_text()
    assert "Network delay: not part of this controller; it is the plant's business." in header
    assert "simulation.delay = 0.002 s" in header


def test_a_failing_derivation_exits_2(tmp_path, capsys):
    problem = tmp_path / "wide.toml"
    problem.write_text(Path(EXAMPLE).read_text().replace("patch_width = 0.02", "patch_width = -1.0"))
    code = main(["export", str(problem), "--prefix", "ex", "--out", str(tmp_path / "ctl")])
    assert code == 2 and "patch_width" in capsys.readouterr().err
    assert not (tmp_path / "ctl").exists()
