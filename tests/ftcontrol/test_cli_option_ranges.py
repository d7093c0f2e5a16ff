"""A bad value given on the command line is blamed on its option, never on the problem file.

Before: ``ftcontrol check manipulator --phi 2`` said ``.../manipulator.toml: phi: must lie
in (0, 1)`` (the built-in file holds no ``phi``), ``--settling-time -1`` the same, and
``tune --radius -1`` / ``tune --falsify-runs 2`` were accepted and ran. Now every numeric
option of every subcommand is checked by argparse: exit 2, the option and what is allowed
named, no traceback, nothing written, before the problem is even read.
"""
from __future__ import annotations

import argparse
import os

import pytest

from ftcontrol import cli
from ftcontrol.cli import main

OUT = "OUT"  # replaced by a path under tmp_path
#: What a command needs besides the option under test (option -> value replaced when tested).
BASE = {
    "check": ["manipulator", "--no-run"],
    "tune": ["manipulator", "--settling-time", "5", "--out", "OUT/tuned.toml"],
    "falsify": ["manipulator", "--runs", "8", "--out", OUT],
    "montecarlo": ["manipulator", "--runs", "2", "--radius", "0.1", "--out", OUT, "--no-progress"],
    "sweep": ["manipulator", "--set", "trigger.eta=0.2", "--out", OUT, "--no-progress"],
    "explore": ["manipulator", "--no-browser"],
}
#: (command, option) -> [(bad value, the words saying what is allowed)].
BAD = {
    ("check", "--phi"): [("2", "0 < phi < 1"), ("0", "0 < phi < 1"), ("nan", "finite")],
    ("check", "--rho-d"): [("-1", "> 0"), ("0", "> 0")],
    ("check", "--settling-time"): [("-1", "> 0"), ("inf", "finite")],
    ("check", "--theta-bar"): [("-1", ">= 0"), ("x", "a number")],
    ("tune", "--settling-time"): [("-1", "> 0"), ("0", "> 0")],
    ("tune", "--radius"): [("-1", "> 0"), ("0", "> 0")],
    ("tune", "--falsify-runs"): [("2", ">= 8"), ("8.5", "whole number")],
    ("falsify", "--radius"): [("-1", "> 0"), ("0", "> 0")],
    ("falsify", "--runs"): [("7", ">= 8")],
    ("falsify", "--seed"): [("-1", ">= 0")],
    ("montecarlo", "--seed"): [("-1", ">= 0")],
    ("montecarlo", "--workers"): [("0", ">= 1")],
    ("montecarlo", "--chunk-size"): [("0", ">= 1")],
    ("montecarlo", "--runs"): [("0", ">= 1")],
    ("montecarlo", "--radius"): [("-0.5", ">= 0"), ("nan", "finite")],
    ("sweep", "--seed"): [("-1", ">= 0")],
    ("sweep", "--workers"): [("0", ">= 1")],
    ("sweep", "--chunk-size"): [("0", ">= 1")],
    ("sweep", "--runs"): [("0", ">= 1")],
    ("sweep", "--radius"): [("-1", ">= 0")],
    ("explore", "--port"): [("70000", "0-65535"), ("-1", "0-65535")],
}
CASES = [(cmd, opt, value, words) for (cmd, opt), rows in BAD.items() for value, words in rows]


def _numeric_options() -> set:
    """(command, option) of every option whose argparse type makes a number, in every subcommand."""
    cli.build_parser()
    found = set()
    for name, p in cli._PARSERS.items():
        for action in p._actions:
            kind = action.type
            numeric = kind in (int, float) or getattr(kind, "__name__", "").startswith(("number", "whole"))
            if action.option_strings and numeric:
                found.add((name, action.option_strings[-1]))
    return found


def test_the_table_covers_every_numeric_option_of_every_subcommand():
    assert _numeric_options() == set(BAD)  # a new numeric option needs its row here


def _argv(cmd: str, given: list, out: str = "out") -> list:
    """``BASE[cmd]`` with the options of ``given`` (``[opt, value, ...]``) replaced by them."""
    argv = [cmd, *BASE[cmd]]
    for opt in given[::2]:
        if opt in argv:
            del argv[argv.index(opt):argv.index(opt) + 2]
    return [*(a.replace(OUT, out) for a in argv), *given]


@pytest.mark.parametrize("cmd, opt, value, words", CASES, ids=[f"{c} {o} {v}" for c, o, v, _ in CASES])
def test_an_out_of_range_option_is_exit_2_naming_the_option(cmd, opt, value, words, tmp_path, capsys, monkeypatch):
    if cmd == "explore":
        pytest.importorskip("panel")  # without Panel the missing extra is reported first
    monkeypatch.chdir(tmp_path)  # a stray plot or file would land here
    out = tmp_path / "out"
    if cmd == "tune":
        out.mkdir()  # tune writes a file into an existing directory
    before = sorted(os.listdir(tmp_path)) + sorted(os.listdir(out) if out.exists() else [])
    try:
        code = main(_argv(cmd, [opt, value], str(out)))
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert opt in err and words in err, err
    assert "Traceback" not in err and "manipulator.toml" not in err  # the option is blamed, not the problem file
    assert sorted(os.listdir(tmp_path)) + sorted(os.listdir(out) if out.exists() else []) == before


@pytest.mark.parametrize("cmd, argv, dest, value", [
    ("check", ["--phi", "0.5"], "phi", 0.5),
    ("check", ["--theta-bar", "0"], "theta_bar", 0.0),
    ("montecarlo", ["--radius", "0", "--seed", "0"], "radius", 0.0),
    ("falsify", ["--runs", "8"], "runs", 8),
    ("tune", ["--falsify-runs", "8"], "falsify_runs", 8),
])
def test_values_at_the_edge_of_the_range_are_accepted(cmd, argv, dest, value):
    parser = cli.build_parser()
    args = parser.parse_args(_argv(cmd, argv))
    assert getattr(args, dest) == value and type(getattr(args, dest)) is type(value)


def test_a_number_type_refuses_exactly_outside_its_range():
    from ftcontrol.cli.options import UNIT_INTERVAL, number, whole

    phi = number(UNIT_INTERVAL, "phi")
    assert phi("1e-300") == 1e-300 and phi("0.999999") == 0.999999
    for text in ("0", "1", "-0.0", "1e400", "abc"):
        with pytest.raises(argparse.ArgumentTypeError):
            phi(text)
    assert whole(3)("3") == 3
    with pytest.raises(argparse.ArgumentTypeError):
        whole(3)("2")
