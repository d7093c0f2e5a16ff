"""`BatchResult`: the one-row-per-run table of a Monte Carlo or a sweep.

Columns (each a NumPy array whose first axis is the run; ``[...]`` gives the unit,
"output" the unit of the channel's output and "input" that of the plant input, as
the problem file declares them):

- ``point``: grid point index (0 for a Monte Carlo)
- ``<grid key>``: the swept value, e.g. ``trigger.eta`` (sweeps only)
- ``run``: run index = spawn key: ``SeedSequence(seed, spawn_key=(run,))``
- ``x0``: ``(runs, nx)`` initial state [state units]
- ``status``: ``ok``, ``diverged`` or ``non-finite``
- ``fault_time``: when a faulty run stopped [s] (NaN, an empty CSV field, for ``ok``)
- ``settling_time``: first tick after which ``|e1| < settle_band`` in every channel
  until the end of the run [s]; NaN if never settled or faulty
- ``rms_after``: ``(runs, m)`` RMS of ``e1`` per channel over ``t >= metrics_from`` [output]
- ``ise``, ``iae``, ``itae``: ``(runs, m)`` integrals of ``e1**2``, ``|e1|`` and
  ``t |e1|`` over ``t >= metrics_from`` [output^2 s, output s, output s^2]
- ``overshoot``: ``(runs, m)`` largest excursion past the reference after the first
  crossing, over the whole run [output]
- ``control_tv``: ``(runs, nu)`` total variation of the applied input per second over
  ``t >= metrics_from``, the chattering index [input/s]
- ``events``: ticks with a transmission (union over channels)
- ``update_reduction``: share of ticks without a transmission [%]

The metric columns are NaN for a faulty run. The definitions are those of
`ftcontrol.simulation.metrics` (tested against `SimulationResult.metrics` run by run).
Which chunk computed a row is bookkeeping, not a result: it is in the chunk files and
``manifest.json``, not in the table, so the table is byte-identical for any
``chunk_size`` and worker count.
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Optional

import numpy as np

#: Columns every table has, in order (grid keys go after ``point``).
BASE_COLUMNS = ("point", "run", "x0", "status", "fault_time", "settling_time", "rms_after", "ise", "iae", "itae", "overshoot",
                "control_tv", "events", "update_reduction")
#: Per-channel metric columns the summary reports as their worst value over the ok runs.
WORST_COLUMNS = ("rms_after", "ise", "iae", "itae", "overshoot", "control_tv")


class BatchResult:
    """One row per run; see the module docstring for the columns.

    Parameters
    ----------
    columns : dict
        Column name -> array (first axis: runs).
    meta : dict
        Configuration: ``kind, problem, controller, runs, radius, seed, grid,
        config_hash, state_labels, channel_labels, input_labels, state_units,
        output_units, input_units, failed_chunks``.
    """

    def __init__(self, columns: dict, meta: dict):
        self.columns = dict(columns)
        self.meta = dict(meta)

    def __len__(self) -> int:
        return int(self.columns["run"].size) if "run" in self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def complete(self) -> bool:
        """True when every chunk finished (no failed chunk)."""
        return not self.meta.get("failed_chunks")

    @property
    def grid_keys(self) -> list:
        """Swept settings, in grid order."""
        return [k for k, _ in self.meta.get("grid", ())]

    # ---------------------------------------------------------------- flat view
    def flat(self) -> dict:
        """Columns with vector columns split: ``x0[q1]``, ``rms_after[joint1]``, ``control_tv[tau1]``, ..."""
        out = {}
        channels = self.meta.get("channel_labels")
        labels = {"x0": self.meta.get("state_labels"), "control_tv": self.meta.get("input_labels"),
                  **{name: channels for name in WORST_COLUMNS if name != "control_tv"}}
        for name, col in self.columns.items():
            if col.ndim == 2:
                names = labels.get(name) or [str(k) for k in range(col.shape[1])]
                for k in range(col.shape[1]):
                    out[f"{name}[{names[k]}]"] = col[:, k]
            else:
                out[name] = col
        return out

    def to_pandas(self):
        """The table as a `pandas.DataFrame` (vector columns split, see `flat`).

        Raises
        ------
        ImportError
            When pandas is not installed (it is optional).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas() needs pandas (pip install pandas); the columns are in .columns as NumPy arrays") from None
        return pd.DataFrame(self.flat())

    def to_csv(self) -> str:
        """The table as CSV text (``repr`` floats: exact round trip).

        NaN, which here means "does not apply" (no fault, never settled, a faulty
        run's metrics), is an empty field, as CSV readers expect for a missing
        value (`pandas.read_csv` reads it back as NaN).
        """
        flat = self.flat()
        names = list(flat)
        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        cols = [flat[n] for n in names]
        for i in range(len(self)):
            buf.write(",".join(_cell(c[i]) for c in cols) + "\n")
        return buf.getvalue()

    # ---------------------------------------------------------------- summary
    def groups(self) -> list:
        """``(point, {grid key: value}, row mask)`` per grid point."""
        pts = self.columns["point"] if len(self) else np.zeros(0, int)
        out = []
        for p in np.unique(pts):
            mask = pts == p
            first = int(np.flatnonzero(mask)[0])
            out.append((int(p), {k: float(self.columns[k][first]) for k in self.grid_keys}, mask))
        return out

    def summary(self) -> list:
        """Per grid point: runs, statuses, settling-time statistics, events, worst metrics.

        Returns
        -------
        list of dict
            One dict per grid point (one for a Monte Carlo). ``settled`` counts the
            ``ok`` runs that settled (stayed in the band until the end of the
            horizon); the settling statistics are over those. ``<metric>_max`` is
            the largest value over the ``ok`` runs and the channels (inputs for
            ``control_tv``) of each of `WORST_COLUMNS`.
        """
        rows = []
        for p, values, mask in self.groups():
            st = self.columns["status"][mask]
            ts = self.columns["settling_time"][mask]
            ts = ts[np.isfinite(ts)]
            ev = self.columns["events"][mask][st == "ok"]
            worst = {f"{name}_max": _worst(self.columns[name][mask][st == "ok"]) for name in WORST_COLUMNS if name in self.columns}
            rows.append({
                "point": p, **values, "runs": int(mask.sum()),
                "ok": int(np.sum(st == "ok")), "diverged": int(np.sum(st == "diverged")), "non_finite": int(np.sum(st == "non-finite")),
                "settled": int(ts.size),
                "settling_median": float(np.median(ts)) if ts.size else math.nan,
                "settling_p95": float(np.percentile(ts, 95)) if ts.size else math.nan,
                "settling_max": float(ts.max()) if ts.size else math.nan,
                "events_mean": float(ev.mean()) if ev.size else math.nan,
                **worst,
            })
        return rows

    def summary_markdown(self) -> str:
        """`summary` as a Markdown table (times in s)."""
        rows = self.summary()
        if not rows:
            return "(no runs)\n"
        names = list(rows[0])
        lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
        for r in rows:
            lines.append("| " + " | ".join(_fmt(r[n]) for n in names) + " |")
        return "\n".join(lines) + "\n"

    # ---------------------------------------------------------------- plot
    def plot(self, path: Optional[str] = None):
        """Settling time and events per run (against the first grid key for a sweep).

        Parameters
        ----------
        path : str, optional
            Save there; the suffix picks PNG or PDF. A ``.png`` path also writes the
            ``.pdf`` beside it.

        Returns
        -------
        matplotlib.figure.Figure
        """
        import matplotlib

        if path is not None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        from ..simulation.plots import keep_span

        fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        if self.grid_keys:
            self._plot_sweep(ax)
        else:
            self._plot_histograms(ax)
        for a in ax:
            keep_span(a)  # never a zoom into a few % of the values (a 2 % change drawn as a jump)
            a.grid(True, alpha=0.3)
            a.legend(fontsize="small")
        bad = int((self.columns["status"] != "ok").sum())
        fig.suptitle(f"{self.meta.get('problem', '')}: {self.meta.get('kind', '')} of {len(self)} runs"
                     f" ({self.meta.get('controller', '')}; {bad} diverged or non-finite)")
        if path is not None:
            from ..simulation.result import _atomic_write

            target = Path(path)
            suffixes = [target.suffix.lstrip(".") or "png"] + (["pdf"] if target.suffix in ("", ".png") else [])
            for fmt in suffixes:
                _atomic_write(target.with_suffix("." + fmt), lambda fh, fmt=fmt: fig.savefig(fh, format=fmt))
        return fig

    def _plot_histograms(self, ax) -> None:
        """A Monte Carlo: histograms of the settling times and of the events per run."""
        ok = self.columns["status"] == "ok"
        ts, ev = self.columns["settling_time"], self.columns["events"]
        finite = ts[np.isfinite(ts)]
        ax[0].hist(finite, bins=min(40, max(5, finite.size // 5 or 5)), label=f"settled: {finite.size} of {len(self)} runs")
        ax[1].hist(ev[ok], bins=min(40, max(5, int(ok.sum()) // 5 or 5)), label=f"{int(ok.sum())} ok runs")
        ax[0].set_xlabel("settling time [s]")
        ax[1].set_xlabel("events (transmissions) per run [-]")
        for a in ax:
            a.set_ylabel("runs [-]")

    def _plot_sweep(self, ax) -> None:
        """A sweep: settling time and events of every run against the first grid key."""
        from ..simulation.plots import setting_unit

        ok = self.columns["status"] == "ok"
        ts, ev = self.columns["settling_time"], self.columns["events"]
        keys = self.grid_keys
        x = self.columns[keys[0]]
        combos: dict = {}
        for _, values, mask in self.groups():
            label = ", ".join(f"{k} = {values[k]:g}" for k in keys[1:]) or "runs"
            combos.setdefault(label, np.zeros(len(self), bool))
            combos[label] |= mask
        for label, mask in combos.items():
            m = mask & ok
            unsettled = int(np.count_nonzero(m & ~np.isfinite(ts)))
            ax[0].plot(x[m], ts[m], "o", alpha=0.6, label=label + (f" ({unsettled} runs never settled)" if unsettled else ""))
            ax[1].plot(x[m], ev[m], "o", alpha=0.6, label=label)
        for a in ax:
            a.set_xlabel(f"{keys[0]} [{setting_unit(keys[0])}]")
        ax[0].set_ylabel("settling time [s]")
        ax[1].set_ylabel("events (transmissions) per run [-]")


def _cell(v) -> str:
    if isinstance(v, (float, np.floating)):
        return "" if np.isnan(v) else repr(float(v))
    return str(v)


def _worst(values: np.ndarray) -> float:
    """Largest finite entry (NaN when there is none)."""
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else math.nan


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.4g}"
    return str(v)


class MonteCarloResult(BatchResult):
    """A Monte Carlo over initial states: a `BatchResult` with one grid point."""


class SweepResult(BatchResult):
    """A sweep over a settings grid: a `BatchResult` with a column per grid key."""


__all__ = ["BASE_COLUMNS", "WORST_COLUMNS", "BatchResult", "MonteCarloResult", "SweepResult"]
