"""Sphinx extension: numbers in the docs computed by the code at build time.

Two roles:

``{num}`key```
    Replaced by `ftcontrol.reproduction.doc_numbers.text` of ``key``: the value the
    code computes now (the checker, its lemmas, simulations of the shipped
    problems). An unknown key or a failing computation is a build error.
``{paper}`1.82```
    A number the *paper* prints, rendered as written. ``tests/test_doc_numbers.py``
    checks that it is one of the values listed in
    `ftcontrol.reproduction.paper_values` (with its source).

Any other number the test reads as a result (`ftcontrol.reproduction.doc_numbers.scan`)
fails it unless ``docs/number-inputs.toml`` declares it an input or a measurement, so a
typed-in result cannot creep back.
"""
from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import Directive


def _num_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    from ftcontrol.reproduction.doc_numbers import text as number_text

    try:
        value = number_text(text.strip())
    except Exception as exc:  # an unknown key or a failed computation fails the build
        msg = inliner.reporter.error(f"{{num}}`{text}`: {exc}", line=lineno)
        return [inliner.problematic(rawtext, rawtext, msg)], [msg]
    return [nodes.Text(value)], []


def _paper_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    return [nodes.Text(text.strip())], []


class DocNumbers(Directive):
    """``doc-numbers``: a table of every registered number, its value and what it is."""

    has_content = False

    def run(self):
        from ftcontrol.reproduction.doc_numbers import NUMBERS, text as number_text

        table = nodes.table()
        group = nodes.tgroup(cols=3)
        table += group
        for width in (30, 15, 55):
            group += nodes.colspec(colwidth=width)
        head, body = nodes.thead(), nodes.tbody()
        group += head
        group += body
        head += self._row(("key", "value", "what"))
        for key, number in NUMBERS.items():
            body += self._row((key, number_text(key), number.what))
        return [table]

    @staticmethod
    def _row(cells):
        row = nodes.row()
        for c in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=str(c))
            row += entry
        return row


def _check_figures(app, env):
    """Warn (an error under ``-W``) when the reproduction figures plot other data than the code computes now."""
    from ftcontrol.reproduction.doc_numbers.figures import COMMAND, stale_fingerprint

    stale = stale_fingerprint()
    if stale:
        from sphinx.util import logging

        logging.getLogger(__name__).warning(
            "docs/_static/reproduction is stale (%s); rerun `%s` (make figures)", "; ".join(stale), COMMAND)


def setup(app):
    app.connect("env-updated", _check_figures)
    app.add_directive("doc-numbers", DocNumbers)
    app.add_role("num", _num_role)
    app.add_role("paper", _paper_role)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
