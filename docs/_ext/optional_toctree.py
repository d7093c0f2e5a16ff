"""Sphinx extension: ``optional-toctree``, a toctree that skips pages not written yet.

Several engineers write pages in ``docs/`` at the same time. A plain toctree that
names a missing page is a warning, and ``-W`` turns it into a failed build. This
directive takes the same options and entries as ``toctree`` but drops an entry whose
document does not exist (or a glob that matches nothing) and logs it at *info* level,
so the build lists what is still missing without failing. Everything else, including
a misspelt entry for a page that *does* exist under another name, is still the
ordinary toctree's business.
"""
from __future__ import annotations

from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.directives.other import TocTree, glob_re
from sphinx.util import docname_join, logging, url_re
from sphinx.util.matching import patfilter
from sphinx.util.nodes import explicit_title_re

logger = logging.getLogger(__name__)


class OptionalTocTree(TocTree):
    """A ``toctree`` whose entries for absent documents are dropped (logged, not warned)."""

    def _present(self, entry: str) -> bool:
        current = self.env.current_document.docname
        docnames = self.env.found_docs - {current}
        explicit = explicit_title_re.match(entry)
        if url_re.match(entry) or entry == "self":
            return True
        if "glob" in self.options and glob_re.match(entry) and not explicit:
            return bool(patfilter(docnames, docname_join(current, entry)))
        target = explicit.group(2) if explicit else entry
        for suffix in self.config.source_suffix:
            target = target.removesuffix(suffix)
        return docname_join(current, target) in docnames

    def run(self) -> list:
        kept = StringList()
        for line, (source, offset) in zip(self.content, self.content.items):
            if not line.strip() or self._present(line.strip()):
                kept.append(line, source, offset)
            else:
                missing = self.env.temp_data.setdefault("optional_toctree_missing", [])
                missing.append(line.strip())
                logger.info("optional-toctree: %s: %r not written yet, left out",
                            self.env.current_document.docname, line.strip())
        self.content = kept
        return super().run()


def setup(app: Sphinx) -> dict:
    """Register the ``optional-toctree`` directive.

    Parameters
    ----------
    app : sphinx.application.Sphinx
        The Sphinx application.

    Returns
    -------
    dict
        Extension metadata.
    """
    app.add_directive("optional-toctree", OptionalTocTree)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
