"""The generated CLI reference page shows exactly what ``--help`` prints.

The page ``docs/reference/cli.md`` is built with Sphinx's text builder (only that page
and the ``cli_reference`` extension, so it takes a few seconds), and every command's
``--help`` output, obtained by running ``ftcontrol.cli.main([..., "--help"])`` on an
80-column terminal, must appear in it verbatim, line for line.
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

sphinx_app = pytest.importorskip("sphinx.application", reason="sphinx not installed (pip install -e '.[docs]')")
pytest.importorskip("myst_parser", reason="myst-parser not installed (pip install -e '.[docs]')")

import cli_reference  # noqa: E402  (docs/_ext, put on sys.path above)
from ftcontrol import cli  # noqa: E402


def _lines(text: str) -> list[str]:
    """Non-empty lines without surrounding blanks (the text builder indents blocks)."""
    return [line.strip() for line in text.splitlines() if line.strip()]


def _contains_block(page: list[str], block: list[str]) -> bool:
    n = len(block)
    return any(page[i:i + n] == block for i in range(len(page) - n + 1))


def _help_of(argv: list[str], capsys, monkeypatch) -> str:
    monkeypatch.setenv("COLUMNS", str(cli_reference.HELP_COLUMNS))
    with pytest.raises(SystemExit) as stop:
        cli.main([*argv, "--help"])
    assert stop.value.code == 0
    return capsys.readouterr().out


@pytest.fixture(scope="module")
def built_page(tmp_path_factory) -> list[str]:
    src = tmp_path_factory.mktemp("cli_src")
    out = tmp_path_factory.mktemp("cli_out")
    shutil.copy(DOCS / "reference" / "cli.md", src / "index.md")
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(DOCS / '_ext')!r})\n"
        "extensions = ['myst_parser', 'cli_reference']\n"
    )
    app = sphinx_app.Sphinx(str(src), str(src), str(out), str(out / ".doctrees"), "text",
                            status=None, warningiserror=True, freshenv=True)
    app.build()
    return _lines((out / "index.txt").read_text(encoding="utf-8"))


def _subcommand_names() -> list[str]:
    return [c.prog.split(" ", 1)[1] for c in cli_reference.command_helps(cli.build_parser())[1:]]


def test_top_level_help_is_on_the_page(built_page, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["ftcontrol"])
    text = _help_of([], capsys, monkeypatch)
    assert text.startswith("usage: ftcontrol")
    assert _contains_block(built_page, _lines(text))


@pytest.mark.parametrize("command", _subcommand_names())
def test_every_subcommand_help_is_on_the_page(command, built_page, capsys, monkeypatch):
    text = _help_of(command.split(), capsys, monkeypatch)
    assert _contains_block(built_page, _lines(text)), f"`ftcontrol {command} --help` differs from the page"


def test_every_registered_command_is_documented():
    """Each command the CLI can load (``COMMANDS`` and its module exists) gets a section."""
    documented = set(_subcommand_names())
    assert documented == set(cli._available())


def test_walker_finds_nested_subcommands_in_order():
    """The page generator cannot silently drop a (nested) subcommand."""
    top = argparse.ArgumentParser(prog="tool")
    sub = top.add_subparsers(dest="cmd")
    a = sub.add_parser("alpha", help="first one")
    a.add_argument("--x", type=int, help="an x")
    b = sub.add_parser("beta", help="second one")
    bsub = b.add_subparsers(dest="inner")
    bsub.add_parser("gamma", help="nested")
    helps = cli_reference.command_helps(top)
    assert [h.prog for h in helps] == ["tool", "tool alpha", "tool beta", "tool beta gamma"]
    assert [h.summary for h in helps] == ["", "first one", "second one", "nested"]
    assert "--x X" in helps[1].text and "an x" in helps[1].text


def test_help_is_wrapped_at_the_documented_width(monkeypatch):
    """The page does not depend on the terminal of whoever builds the docs."""
    top = argparse.ArgumentParser(prog="tool", description="word " * 60)
    monkeypatch.setenv("COLUMNS", "200")
    wide = cli_reference.command_helps(top)[0].text
    assert max(len(line) for line in wide.splitlines()) <= cli_reference.HELP_COLUMNS
    assert cli_reference.HELP_COLUMNS < 200
