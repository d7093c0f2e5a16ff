"""Usage that argparse accepts silently is refused: an option given twice, conflicting options.

Before: ``--format json --format table`` printed a table; ``check --compare --mode paper``
ignored ``--mode``; ``--workers`` with a Dask address was ignored; ``--workers 0`` left a
batch directory that blocked the corrected rerun.
"""
from __future__ import annotations

import argparse

import pytest

from ftcontrol import cli
from ftcontrol.cli import main


def _code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def test_every_single_valued_option_of_every_command_is_refused_twice(capsys):
    parser = cli.build_parser()
    checked = 0
    for name in cli.COMMANDS:
        p = cli._PARSERS.get(name)
        if p is None:
            continue
        for action in p._actions:
            if not action.option_strings or isinstance(action, (argparse._HelpAction, argparse._AppendAction, argparse._CountAction)):
                continue
            opt = action.option_strings[-1]
            argv = [opt, opt] if action.nargs == 0 else [opt, "1", opt, "2"]
            with pytest.raises(SystemExit):
                cli.check_usage(p, argv)
            assert "given 2 times" in capsys.readouterr().err
            checked += 1
    assert parser is not None and checked > 30


@pytest.mark.parametrize("argv, words", [
    (["simulate", "examples/example.toml", "--format", "json", "--format", "table"], "--format: given 2 times"),
    (["simulate", "examples/example.toml", "--form", "json", "--format=table"], "--format: given 2 times"),
    (["check", "examples/example.toml", "--compare", "--mode", "paper"], "--compare and --mode cannot be combined"),
    (["montecarlo", "examples/example.toml", "--runs", "2", "--radius", "0", "--out", "OUT", "--resume", "--overwrite"],
     "--resume and --overwrite cannot be combined"),
    (["montecarlo", "examples/example.toml", "--runs", "2", "--radius", "0", "--out", "OUT", "--workers", "2",
      "--scheduler", "tcp://127.0.0.1:9"], "a Dask scheduler runs the chunks on its own workers"),
    (["sweep", "examples/example.toml", "--set", "trigger.eta=0.1", "--out", "OUT", "--chunk-size", "0"], "--chunk-size: must be >= 1"),
])
def test_conflicts_and_repeats_are_usage_errors_before_any_work(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [str(out) if a == "OUT" else a for a in argv]
    assert _code(argv) == 2
    err = capsys.readouterr().err
    assert words in err and "verification" not in err
    assert not out.exists()
