"""Text forms of a `verification.report.GainReport`: the wrapped table, Markdown rows, JSON cleaning.

One job: layout. The report decides; this module only prints (ANSI colours on a
TTY, messages wrapped to `TABLE_WIDTH` columns, ``|`` escaped for Markdown).
"""
from __future__ import annotations

import textwrap

from .findings import Finding, finite_or_none, fmt

VERDICT_COLOR = {"certified": "pass", "conditional": "conditional", "failed": "fail"}

#: Width of `GainReport.to_table` (columns); longer messages are wrapped.
TABLE_WIDTH = 100


def message_text(f: Finding) -> str:
    """The table text of a finding: its message (the requirement is in Markdown and JSON).

    Parameters
    ----------
    f : Finding
        The row.

    Returns
    -------
    str
        ``f.message``.
    """
    return f.message


def wrapped_rows(head: tuple, rows: list, status_cols: tuple, paint, width: int) -> list[str]:
    """Align all columns but the last; wrap the last (the message) so lines fit ``width``.

    When the fixed columns leave less than 40 characters, the message goes on its
    own indented lines below the row instead.

    Parameters
    ----------
    head : tuple of str
        Column titles.
    rows : list of tuple
        One tuple per row, as many cells as ``head``.
    status_cols : tuple of int
        Columns painted by status.
    paint : callable
        ``paint(text, status)`` from `painter`.
    width : int
        Line width in columns.

    Returns
    -------
    list of str
        The lines, header first.
    """
    ncol = len(head) - 1
    widths = [max(len(str(r[i])) for r in (head, *rows)) for i in range(ncol)]
    indent = sum(widths) + 2 * ncol
    below = width - indent < 40
    if below:
        indent = 4
    room = max(20, width - indent)
    out = ["  ".join(str(h).ljust(w) for h, w in zip(head[:-1], widths)) + ("" if below else "  " + head[-1])]
    for r in rows:
        cells = [paint(str(c).ljust(w), str(c)) if i in status_cols else str(c).ljust(w) for i, (c, w) in enumerate(zip(r[:-1], widths))]
        lines = textwrap.wrap(str(r[-1]), room, break_long_words=True, break_on_hyphens=False) or [""]
        if below:
            out.append("  ".join(cells).rstrip())
            out += [" " * indent + ln for ln in lines]
        else:
            out.append("  ".join(cells) + "  " + lines[0])
            out += [" " * indent + ln for ln in lines[1:]]
    return out


_COLORS = {"pass": "32", "fail": "31", "unknown": "33", "uncertified": "33", "info": "36", "conditional": "33", "warn": "35"}


def painter(color: bool):
    """``paint(text, status)``: wrap ``text`` in the ANSI colour of ``status`` when ``color``.

    Parameters
    ----------
    color : bool
        Whether to emit ANSI escapes at all.

    Returns
    -------
    callable
        The painting function.
    """
    def paint(text: str, status: str) -> str:
        code = _COLORS.get(status.strip().split()[0] if status.strip() else "", None)
        return f"\033[{code}m{text}\033[0m" if color and code else text

    return paint


def md(s: str) -> str:
    """``s`` with ``|`` escaped for a Markdown table cell.

    Parameters
    ----------
    s : str
        Cell text.

    Returns
    -------
    str
        The escaped text.
    """
    return str(s).replace("|", "\\|")


def clean(x):
    """``x`` with non-finite floats replaced by None, recursively (JSON has no NaN).

    Parameters
    ----------
    x : object
        A dict, list, tuple or scalar.

    Returns
    -------
    object
        The cleaned copy.
    """
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    return finite_or_none(x)


def decisive(f: Finding) -> bool:
    """Whether a row decides the verdict: blocking, or holding only under an assumption.

    Parameters
    ----------
    f : Finding
        The row.

    Returns
    -------
    bool
        ``f.blocking or f.status == "conditional"``.
    """
    return f.blocking or f.status == "conditional"


def compare_rows(rep, failures_only: bool = False) -> list[tuple]:
    """Rows ``(id, corrected, margin, paper, margin, message)`` of a compare-mode report.

    Parameters
    ----------
    rep : GainReport
        A report with ``paper`` set.
    failures_only : bool
        Keep only ids that are decisive in either mode.

    Returns
    -------
    list of tuple
        The rows, then the three bound rows.
    """
    paper = {f.id: f for f in rep.paper.findings}
    seen, rows = set(), []
    for f in rep.findings:
        p = paper.get(f.id)
        if failures_only and not (decisive(f) or (p is not None and decisive(p))):
            seen.add(f.id)
            continue
        rows.append((f.id, f.status, fmt(f.margin), p.status if p else "-", fmt(p.margin) if p else "", f.message))
        seen.add(f.id)
    for f in rep.paper.findings:
        if f.id not in seen and not (failures_only and not decisive(f)):
            rows.append((f.id, "-", "", f.status, fmt(f.margin), f.message))
    b, pb = rep.bounds, rep.paper.bounds
    for key in ("T_L1", "T_star", "T_obs"):
        rows.append((key, fmt(b.get(key)), "", fmt(pb.get(key)), "", f"{key} in seconds (corrected vs paper constants)"))
    return rows


def compare_markdown(rep, failures_only: bool = False) -> str:
    """The compare-mode Markdown: both verdicts, then `compare_rows` as a table.

    Parameters
    ----------
    rep : GainReport
        A report with ``paper`` set.
    failures_only : bool
        Passed to `compare_rows`.

    Returns
    -------
    str
        The Markdown text.
    """
    lines = [f"**{rep.verdict.upper()}** (corrected) / **{rep.paper.verdict.upper()}** (paper)", "",
             "| id | corrected | margin | paper | margin | message |", "|---|---|---|---|---|---|"]
    for r in compare_rows(rep, failures_only):
        lines.append("| " + " | ".join(md(c) for c in r) + " |")
    return "\n".join(lines) + "\n"


def bound_lines(b: dict) -> list[str]:
    """The bounds of a report as short lines (seconds, residual set, rho).

    Parameters
    ----------
    b : dict
        `GainReport.bounds`.

    Returns
    -------
    list of str
        One line per bound.
    """
    out = []
    for key, label in (("T_L1", "T_L1 (Lemma 1)"), ("T_star", "T* (tight)"), ("T_phi", f"T(phi={fmt(b.get('phi'))})"), ("T_obs", "T_obs")):
        val = b.get(key)
        extra = f" [{b.get('T_obs_status')}]" if key == "T_obs" else ""
        out.append(f"{label}: {fmt(val) + ' s' if val is not None else 'n/a'}{extra}")
    if "stacked" in b and b["stacked"]:
        s = b["stacked"]
        out.append(f"stacked (N={s['N']}): T_L1 {fmt(s['T_L1'])} s, T* {fmt(s['T_star'])} s")
    if "rho" in b:
        out.append(f"rho = {fmt(b['rho'])} ({b.get('rho_source')}), rho_D = {fmt(b.get('rho_D'))}")
    if b.get("residual_level") is not None:
        out.append(f"residual set: V_e <= {fmt(b['residual_level'])} (|e_i| <= {fmt(b.get('residual_error'))}){' + unknown terms' if b.get('delta_unknown') else ''}")
    return out


__all__ = ["TABLE_WIDTH", "bound_lines", "VERDICT_COLOR", "message_text", "wrapped_rows", "painter", "md", "clean", "decisive", "compare_rows", "compare_markdown"]
