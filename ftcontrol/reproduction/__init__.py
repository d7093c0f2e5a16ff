"""Reproduction of the paper's study (``ftcontrol reproduce``).

One function per experiment, each writing ``metrics.json``, CSV + Markdown tables,
figures (PNG + PDF) and ``report.md`` under its own directory:

* `manipulator` (Sections 6.1-6.3), `quadrotor` (Section 6.4),
* `delay_sweep` (Table 6), `detm_sweep` (Figure 2),
* `monte_carlo` (beyond the paper: initial conditions against the verified bound),

and `run_all`, which runs them all and writes a top-level ``report.md``.
"""
from __future__ import annotations

from pathlib import Path

#: Experiment name (as on the command line) -> (module, function, directory).
EXPERIMENTS = {
    "manipulator": ("ftcontrol.reproduction.manipulator", "manipulator", "manipulator"),
    "quadrotor": ("ftcontrol.reproduction.quadrotor", "quadrotor", "quadrotor"),
    "delay": ("ftcontrol.reproduction.sweeps", "delay_sweep", "delay"),
    "detm-sweep": ("ftcontrol.reproduction.sweeps", "detm_sweep", "detm-sweep"),
    "montecarlo": ("ftcontrol.reproduction.montecarlo", "monte_carlo", "montecarlo"),
}


def run_experiment(name: str, out, quick: bool = False, progress_bar: bool = True) -> dict:
    """Run one experiment by its command-line name into ``out``.

    Parameters
    ----------
    name : str
        A key of `EXPERIMENTS`.
    out : str or path-like
        Directory the experiment writes into.
    quick : bool
        Shorter horizons and fewer runs.
    progress_bar : bool
        Show progress bars.
    """
    import importlib

    module, func, _ = EXPERIMENTS[name]
    return getattr(importlib.import_module(module), func)(out, quick=quick, progress_bar=progress_bar)


def run_all(out, quick: bool = False, progress_bar: bool = True) -> Path:
    """Run every experiment under ``out/<experiment>/`` and write ``out/report.md``.

    Parameters
    ----------
    out : str or path-like
        Top-level output directory.
    quick : bool
        Shorter horizons and fewer runs.
    progress_bar : bool
        Show progress bars.

    Returns
    -------
    Path
        The top-level report.
    """
    from .artefacts import Artefacts

    root = Path(out)
    lines = ["# Reproduction of the paper's study", "", "One report per experiment:", ""]
    for name, (_, _, sub) in EXPERIMENTS.items():
        res = run_experiment(name, root / sub, quick, progress_bar)
        first = Path(res["report"]).read_text(encoding="utf-8").splitlines()[0].lstrip("# ")
        lines.append(f"- [{first}]({sub}/report.md)")
    lines += ["", "Every number in an *ours* column is computed by this run; the *paper* columns hold only the paper's values.", ""]
    return Artefacts(root).text("report.md", "\n".join(lines))


__all__ = ["EXPERIMENTS", "run_experiment", "run_all"]
