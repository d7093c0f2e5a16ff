"""Which numbers on a docs page are computed, quoted, declared inputs, or typed results.

``tests/test_doc_numbers.py`` runs `scan` on every page of ``docs/`` and on the
markdown cells of the tutorials, and fails on any *untracked* number: a number that
reports a result but is neither computed at build time nor declared an input.

A number is **tracked** when it is

* ``{num}`key```: computed by `ftcontrol.reproduction.doc_numbers.text` at build time;
* ``{glue}`key``` (any ``{glue:...}`` role): glued by a code cell of the same notebook;
* ``{paper}`1.82```: the paper's value, checked against `ftcontrol.reproduction.paper_values`;
* inside a phrase the page declares (``docs/number-inputs.toml``): an input with its
  reason (``"1 ms" = "the sample time"``), a measurement with the command that reproduces
  it, or a result with the test that recomputes it.

Not numbers about a computation, by form: code (fences and inline), link targets, labels,
comments, years, names (``SHA-256``, ``AVX-512``), references (``Eq. (12)``, ``Table 3``, ``Sections 6.1-6.3``, ``§2.2``, a
bare equation number ``(38)``), list and heading ordinals, and formula constants (a number
with fewer than three significant digits inside ``$...$``).

Every other number is a **result** when it has three or more significant digits, or when
it is written like one: followed by a unit or a count noun (``47 events``, ``3x faster``,
``0.5 s``, ``12 %``) or preceded by an approximation (``about 10``, ``~ 30``). Small
integers in prose that are neither (``two channels``, ``N = 2``) are counts of the text,
not of a computation.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

FENCE = re.compile(r"^[ \t]*(```|~~~).*?^[ \t]*\1", re.S | re.M)
TRACKED_ROLE = re.compile(r"\{(num|paper|glue(?::[a-z]+)?)\}`([^`]*)`")
_MASKED = [re.compile(p, f) for p, f in (
    (r"\{[a-z:-]+\}`[^`]*`", 0),  # other roles ({ref}, {doc}, ...)
    (r"`[^`]*`", 0),  # inline code: names and commands
    (r"\]\([^)]*\)", 0),  # link targets
    (r"^\([a-z0-9-]+\)=$", re.M),  # MyST labels
    (r"<!--.*?-->", re.S),
    (r"^\s*:(?:width|height|scale|name|alt|align|class):.*$", re.M),  # directive options
)]
MATH = re.compile(r"\$\$.*?\$\$|\$[^$\n]+\$", re.S)
NUMBER = re.compile(r"(?<![A-Za-z]-)(?<![A-Za-z_\d.])\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?=[x×](?![A-Za-z])|(?![A-Za-z_\d]))")
_REFERENCE = re.compile(
    r"(?:\b(?:Eqs?\.|Equations?|Tables?|Lemmas?|Theorems?|Thm|Sections?|Sec\.|Steps?|Figs?\.|Figures?|Remarks?|"
    r"Assumptions?|Corollary|Propositions?|Appendix|Definition|Algorithm|Alg\.|issues?|Parts?|[Tt]utorials?)|§)"
    r"(?:[\d\s().,–/-]|\band\b|\bor\b)*$")
_ORDINAL = re.compile(r"^[ \t]*(?:#+[ \t]*|[-*][ \t]+)?$")
_UNIT_AFTER = re.compile(
    r"^(?:[x×](?![A-Za-z])|\s?%|\s?(?:times|s|ms|µs|us|ns|min|minutes?|seconds?|hours?|h|events?|transmissions?|"
    r"ticks?|updates?|samples?|runs?|MB|kB|KB|GB|MiB|KiB|bytes?|rad|m|N|N·m|Nm|Hz|kHz|faster|slower|fewer|more|"
    r"lines?|digits?|points?)\b)")
_APPROX_BEFORE = re.compile(r"(?:≈|~|\babout|\bapproximately|\broughly|\baround|\bnearly|\balmost|\bonly|\bunder)\s*$")


def significant_digits(token: str) -> int:
    """Significant digits of a decimal literal (``"1.4076"`` -> 5, ``"10000"`` -> 1, ``"0.02"`` -> 1).

    Parameters
    ----------
    token : str
        A number as written, optionally with an exponent.
    """
    mantissa = re.split("[eE]", token)[0]
    if "." in mantissa:
        return len(mantissa.replace(".", "").lstrip("0"))
    return len(mantissa.lstrip("0").rstrip("0"))


def page_markdown(path: Path) -> str:
    """The MyST text of a docs page: the file, or a notebook's markdown cells joined.

    Parameters
    ----------
    path : Path
        A ``.md`` page or an ``.ipynb`` notebook.
    """
    text = Path(path).read_text(encoding="utf-8")
    if Path(path).suffix != ".ipynb":
        return text
    cells = json.loads(text)["cells"]
    return "\n\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")


def notebook_glued(path: Path) -> set:
    """Keys a notebook's code cells glue (``glue("key", ...)``), read from the source.

    Parameters
    ----------
    path : Path
        An ``.ipynb`` notebook.
    """
    cells = json.loads(Path(path).read_text(encoding="utf-8"))["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    return set(re.findall(r"""\bglue\(\s*["']([^"']+)["']""", code))


def _blank(match: re.Match) -> str:
    # Same length, so positions (and line starts) survive the masking.
    return re.sub(r"[^\n]", " ", match.group(0))


def _is_result(text: str, m: re.Match, math_spans: list) -> bool:
    token, start, end = m.group(0), m.start(), m.end()
    if token.isdigit() and len(token) == 4 and 1900 <= int(token) <= 2099:
        return False  # a year
    if text[start - 1:start] in ("#", "^"):
        return False  # an issue number (casadi#1805) or a unit's exponent (s^2)
    before = text[max(0, start - 60):start]
    if _REFERENCE.search(before):
        return False
    if text[start - 1:start] == "(" and re.match(r"[a-z]?\)", text[end:end + 2]) and len(token) <= 2 and token.isdigit():
        return False  # a bare equation number, (38)
    line_start = text.rfind("\n", 0, start) + 1
    if _ORDINAL.match(text[line_start:start]) and re.match(r"[.)]\s", text[end:end + 2]):
        return False  # "1. item", "## 2. Heading"
    digits = significant_digits(token)
    if any(a <= start < b for a, b in math_spans):
        return digits >= 3  # formula constants are inputs of the formula
    if digits >= 3:
        return True
    return bool(_UNIT_AFTER.match(text[end:end + 14]) or _APPROX_BEFORE.search(before))


def _masked(markdown: str, inputs: dict | None) -> tuple[str, dict, list]:
    """The page with everything but prose masked (same length), the tracked roles, stale inputs."""
    text = FENCE.sub(_blank, markdown)
    roles = {"computed": [], "paper": [], "glue": []}
    for m in TRACKED_ROLE.finditer(text):
        kind = "computed" if m.group(1) == "num" else m.group(1).split(":")[0]
        roles[kind].append(m.group(2).strip().split(":")[0] if kind == "glue" else m.group(2).strip())
    text = TRACKED_ROLE.sub(_blank, text)
    for pat in _MASKED:
        text = pat.sub(_blank, text)
    stale = []
    for phrase in sorted(inputs or {}, key=len, reverse=True):  # the longest first: phrases may overlap
        # A phrase may wrap across a line of the source.
        pattern = re.compile(r"\s+".join(re.escape(w) for w in phrase.split()))
        text, count = pattern.subn(_blank, text)
        if not count:
            stale.append(phrase)
    return text, roles, stale


def _results(text: str) -> list:
    spans = [(m.start(), m.end()) for m in MATH.finditer(text)]
    return [m for m in NUMBER.finditer(text) if _is_result(text, m, spans)]


def scan(markdown: str, inputs: dict | None = None) -> dict:
    """The numbers of a docs page, sorted by how they got there.

    Parameters
    ----------
    markdown : str
        A MyST page (or a notebook's markdown cells, `page_markdown`).
    inputs : dict, optional
        The page's declared inputs, phrase -> reason; numbers inside these phrases are
        tracked. A phrase missing from the page is reported in ``stale_inputs``.

    Returns
    -------
    dict
        ``computed`` (keys of ``{num}`` roles), ``paper`` (literals of ``{paper}``
        roles), ``glue`` (keys of ``{glue}`` roles), ``untracked`` (result numbers that
        are none of these, in page order) and ``stale_inputs``.
    """
    text, found, stale = _masked(markdown, inputs)
    return {**found, "untracked": [m.group(0) for m in _results(text)], "stale_inputs": stale}


def untracked_in_context(markdown: str, inputs: dict | None = None, width: int = 40) -> list:
    """The untracked numbers of `scan`, each with the page text around it (for test messages).

    Parameters
    ----------
    markdown : str
        A MyST page (or a notebook's markdown cells, `page_markdown`).
    inputs : dict, optional
        The page's declared inputs, phrase -> reason, as for `scan`.
    width : int
        Characters of context on each side of a number.

    Returns
    -------
    list of str
        ``repr`` of each untracked number with its context (newlines as spaces), in
        page order.
    """
    text, _, _ = _masked(markdown, inputs)
    return [repr(markdown[max(0, m.start() - width):m.end() + width].replace("\n", " ")) for m in _results(text)]


__all__ = ["scan", "untracked_in_context", "page_markdown", "notebook_glued", "significant_digits"]
