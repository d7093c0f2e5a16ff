"""Every number the documentation prints about a computation: computed, or declared.

Docs pages never type a computed number: they write ``{num}`key``` and the Sphinx
extension ``docs/_ext/computed_numbers.py`` replaces it at build time by `text` of that
key. Three jobs, three modules:

* `.quantities`: the shared, cached computations (the checker, its lemmas, simulations
  of the shipped problem files);
* `.registry`: the key -> `Number` table (`NUMBERS`) and `value` / `text`;
* `.scan`: which numbers of a page are computed, quoted from the paper, declared inputs,
  or typed results (``tests/test_doc_numbers.py`` fails on the last kind, on every page).
"""
from __future__ import annotations

from .quantities import TRIGGER_MODES, trigger_run
from .registry import NUMBERS, Number, text, value
from .scan import notebook_glued, page_markdown, scan, significant_digits, untracked_in_context

__all__ = ["Number", "NUMBERS", "TRIGGER_MODES", "trigger_run", "value", "text", "scan", "untracked_in_context",
           "page_markdown", "notebook_glued", "significant_digits"]
