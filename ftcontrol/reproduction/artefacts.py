"""Writing one experiment's artefacts: JSON, CSV + Markdown tables, figures, ``report.md``.

Every file is written atomically (temp file in the same directory, then
`os.replace`), so an interrupted run never leaves a half-written artefact. The
report's "ours" column is filled only from values this run computed (kept in
``ours.json`` beside ``report.md``, so that a test can check every number of the
column against the computed metrics); the paper's numbers come only from
`ftcontrol.reproduction.paper_values` and appear only in the "paper" column.
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from ..simulation.result import _atomic_write, _json_safe
from .paper_values import PaperValue


def fmt(value: Any) -> str:
    """A number as a short, round-trippable table entry (``n/a`` for None).

    Parameters
    ----------
    value : Any
        A number, None, or anything printable.
    """
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    return str(value)


def progress(iterable: Iterable, total: Optional[int] = None, desc: str = "", enabled: bool = True):
    """Wrap ``iterable`` in a tqdm bar when tqdm is installed and ``enabled``; else return it.

    Parameters
    ----------
    iterable : Iterable
        What to iterate.
    total : int, optional
        Number of items (for the bar).
    desc : str
        Label of the bar.
    enabled : bool
        False returns ``iterable`` unchanged.
    """
    if not enabled:
        return iterable
    try:
        from tqdm.auto import tqdm
    except ImportError:  # degrade gracefully: a line per item on stderr
        import sys

        def plain():
            for k, item in enumerate(iterable):
                print(f"{desc}: {k + 1}/{total or '?'}", file=sys.stderr)
                yield item

        return plain()
    return tqdm(iterable, total=total, desc=desc, leave=False)


class Artefacts:
    """The output directory of one experiment.

    Parameters
    ----------
    root : str or path-like
        Directory to write into (created if missing).
    """

    def __init__(self, root) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.written: list[Path] = []

    def _write_text(self, name: str, text: str) -> Path:
        path = self.root / name
        _atomic_write(path, lambda fh: fh.write(text.encode("utf-8")))
        self.written.append(path)
        return path

    def json(self, name: str, data: Any) -> Path:
        """Write ``data`` as strict JSON (non-finite floats as strings).

        Parameters
        ----------
        name : str
            File name inside the directory.
        data : Any
            JSON-ready data (NumPy scalars are converted).
        """
        text = json.dumps(_json_safe(_plain(data)), indent=2, sort_keys=False, allow_nan=False)
        return self._write_text(name, text + "\n")

    def table(self, stem: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> tuple[Path, Path]:
        """Write ``<stem>.csv`` (full precision) and ``<stem>.md`` (rounded).

        Parameters
        ----------
        stem : str
            File name without suffix.
        header : sequence of str
            Column names.
        rows : sequence of sequences
            One entry per column each.
        """
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow(["" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for v in r])
        csv_path = self._write_text(f"{stem}.csv", buf.getvalue())
        md_path = self._write_text(f"{stem}.md", markdown_table(header, rows) + "\n")
        return csv_path, md_path

    def figure(self, fig, stem: str) -> tuple[Path, Path]:
        """Save a Matplotlib figure as ``<stem>.png`` and ``<stem>.pdf`` and close it.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
        stem : str
            File name without suffix.
        """
        import matplotlib.pyplot as plt

        out = []
        for ext in ("png", "pdf"):
            path = self.root / f"{stem}.{ext}"
            _atomic_write(path, lambda fh, ext=ext: fig.savefig(fh, format=ext, dpi=110 if ext == "png" else None))
            self.written.append(path)
            out.append(path)
        plt.close(fig)
        return out[0], out[1]

    def text(self, name: str, text: str) -> Path:
        """Write a text file (e.g. ``report.md``).

        Parameters
        ----------
        name : str
            File name inside the directory.
        text : str
            Its content.
        """
        return self._write_text(name, text)


def _plain(obj):
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def section(title: str, table: tuple, *paragraphs: str) -> list:
    """Lines of a report section: ``## title``, the paragraphs, then the table, each followed by a blank line.

    Parameters
    ----------
    title : str
    table : tuple
        ``(header, rows)`` of `markdown_table`.
    *paragraphs : str
        Text before the table.
    """
    lines = [f"## {title}", ""]
    for text in paragraphs:
        lines += [text, ""]
    return lines + [markdown_table(*table), ""]


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table; numbers through `fmt`.

    Parameters
    ----------
    header : sequence of str
    rows : sequence of sequences
    """
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(esc(fmt(v)) for v in r) + " |" for r in rows]
    return "\n".join(lines)


#: Header of the performance-index table (`index_rows`).
INDEX_HEADER = ("run", "channel", "ISE [{u}^2 s]", "IAE [{u} s]", "ITAE [{u} s^2]", "overshoot [{u}]",
                "control TV [{iu}/s]")


def index_header(unit: str, input_unit: str) -> tuple:
    """`INDEX_HEADER` with the output and input units filled in.

    Parameters
    ----------
    unit : str
        Output unit (e.g. ``rad``).
    input_unit : str
        Unit of the applied input (e.g. ``N m``).
    """
    return tuple(h.format(u=unit, iu=input_unit) for h in INDEX_HEADER)


def index_rows(metrics: dict, channels: Sequence[str], inputs: Sequence[str]) -> list[tuple]:
    """Rows of the performance indices (ISE, IAE, ITAE, overshoot, control TV) of every run.

    One row per run and channel; channel ``j`` is paired with input ``j`` for the
    control TV (the inputs of a fully actuated plant). Values are the runs' own
    `SimulationResult.metrics` (definitions in `ftcontrol.simulation.metrics`).

    Parameters
    ----------
    metrics : dict
        Run name -> metrics dict.
    channels : sequence of str
        Channel names.
    inputs : sequence of str
        Input names, same length as ``channels``.
    """
    rows = []
    for name, m in metrics.items():
        for j, ch in enumerate(channels):
            tv = m["control_tv"][j] if j < len(m["control_tv"]) else None
            rows.append((name, f"{ch} ({inputs[j]})", m["ise"][j], m["iae"][j], m["itae"][j], m["overshoot"][j], tv))
    return rows


#: Column names of the comparison table in every ``report.md``.
COMPARE_HEADER = ("source", "controller", "metric", "paper", "ours", "difference", "reason")


def comparison_rows(values: Sequence[PaperValue], ours: dict, reason: Callable[[PaperValue], str]) -> list[tuple]:
    """Rows of the paper-vs-ours table.

    Parameters
    ----------
    values : sequence of PaperValue
        The paper's numbers for this experiment.
    ours : dict
        ``"controller|metric"`` -> our computed value (None when not computed).
    reason : callable
        ``PaperValue -> str``: why ours differs (errata items cited inside).

    Returns
    -------
    list of tuple
        ``(source, controller, metric, paper, ours, difference, reason)``; the
        difference is ``ours - paper`` and its relative size, or ``n/a``.
    """
    rows = []
    for pv in values:
        mine = ours.get(f"{pv.controller}|{pv.metric}")
        if mine is None:
            diff = "n/a"
        else:
            d = float(mine) - pv.value
            diff = f"{fmt(d)} ({fmt(100.0 * d / pv.value)} %)" if pv.value != 0 else fmt(d)
        why = reason(pv)
        if pv.errata and pv.errata not in why:
            why = f"{why} (errata {pv.errata})" if why else f"errata {pv.errata}"
        rows.append((pv.source, pv.controller, pv.metric, fmt(pv.value), fmt(mine), diff, why))
    return rows


__all__ = ["Artefacts", "COMPARE_HEADER", "INDEX_HEADER", "index_header", "index_rows", "comparison_rows", "fmt", "markdown_table", "progress", "section"]
