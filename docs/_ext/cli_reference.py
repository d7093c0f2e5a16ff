"""Sphinx extension: the CLI reference, generated from ``ftcontrol.cli.build_parser()``.

The directive ``ftcontrol-cli`` renders, for the top-level parser and for every
subcommand (recursively), a section with the command's one-line help and the exact
text that ``--help`` prints on an 80-column terminal. Because the page is built from
the same parser objects the console script uses, the reference and ``--help``
cannot disagree; ``tests/test_docs_cli_reference.py`` checks that on a real build.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import re
from dataclasses import dataclass
from typing import Iterator, List

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

#: Terminal width the reference is rendered for (argparse reads ``COLUMNS``).
HELP_COLUMNS = 80


@dataclass(frozen=True)
class CommandHelp:
    """The help of one (sub)command.

    Attributes
    ----------
    prog : str
        The command line that invokes it, e.g. ``"ftcontrol check"``.
    summary : str
        The one-line help shown in the parent's command list ("" for the top level).
    text : str
        Exactly what ``prog --help`` prints.
    """

    prog: str
    summary: str
    text: str


@contextlib.contextmanager
def fixed_columns(columns: int = HELP_COLUMNS) -> Iterator[None]:
    """Temporarily set ``COLUMNS`` so argparse wraps help text at a fixed width.

    Parameters
    ----------
    columns : int
        The terminal width to pretend.
    """
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(columns)
    try:
        yield
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def _subcommands(parser: argparse.ArgumentParser) -> list:
    """``(name, summary, subparser)`` for every subcommand, in the parser's order."""
    out = []
    for action in parser._actions:  # argparse has no public API for this; sphinx-argparse does the same
        if isinstance(action, argparse._SubParsersAction):
            summaries = {a.dest: (a.help or "") for a in action._choices_actions}
            for name, sub in action.choices.items():
                out.append((name, summaries.get(name, ""), sub))
    return out


def command_helps(parser: argparse.ArgumentParser, columns: int = HELP_COLUMNS) -> List[CommandHelp]:
    """Help texts of a parser and all its subcommands, depth first.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The top-level parser, e.g. ``ftcontrol.cli.build_parser()``.
    columns : int
        Terminal width used for wrapping.

    Returns
    -------
    list of CommandHelp
        The top level first, then each subcommand in the order ``--help`` lists them.
    """
    result: List[CommandHelp] = []

    def visit(p: argparse.ArgumentParser, summary: str) -> None:
        with fixed_columns(columns):
            result.append(CommandHelp(p.prog, summary, p.format_help()))
        for _name, sub_summary, sub in _subcommands(p):
            visit(sub, sub_summary)

    visit(parser, "")
    return result


def _slug(prog: str) -> str:
    return "cli-" + re.sub(r"[^a-z0-9]+", "-", prog.lower()).strip("-")


class CliReferenceDirective(SphinxDirective):
    """``ftcontrol-cli``: one section per command with its ``--help`` text."""

    has_content = False
    required_arguments = 0

    def run(self) -> list:
        from ftcontrol.cli import build_parser  # imported at build time, after sys.path is set

        sections = []
        for cmd in command_helps(build_parser()):
            section = nodes.section(ids=[_slug(cmd.prog)])
            section += nodes.title(text=cmd.prog)
            if cmd.summary:
                section += nodes.paragraph(text=cmd.summary[0].upper() + cmd.summary[1:] + ".")
            block = nodes.literal_block(cmd.text, cmd.text)
            block["language"] = "text"
            section += block
            sections.append(section)
        return sections


def setup(app: Sphinx) -> dict:
    """Register the ``ftcontrol-cli`` directive.

    Parameters
    ----------
    app : sphinx.application.Sphinx
        The Sphinx application.

    Returns
    -------
    dict
        Extension metadata.
    """
    app.add_directive("ftcontrol-cli", CliReferenceDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
