"""`check(problem) -> GainReport`: every checklist condition and bound of a problem.

Modes
-----
``"corrected"`` (default)
    The conditions of errata R3 (checklist section 6).
``"paper"``
    The paper's literal conditions: Eqs. (38), (39), ``eta < k_n3``, Theorem 1's
    window and ranges, Eq. (12) as printed, Eq. (30) with the paper's constants.
``"compare"``
    Both; the verdict (`GainReport.verdict`) is the corrected one.

The verdict has three levels: ``failed`` when a necessary or sufficient finding
fails or is ``unknown``; ``conditional`` when nothing blocks but a finding holds
only under a named assumption; ``certified`` otherwise. ``ok`` is
``verdict != "failed"``. ``report-only`` and ``estimate`` findings never block;
when they are not met they say ``warn``.
"""
from __future__ import annotations

import json
import math
import os
import re
import sys
from dataclasses import dataclass, field
from typing import Iterable, Optional

from symbolic.errors import FtcontrolError, InputError
from symbolic.design import lyapunov_exponents

from . import controller as ctl
from . import observer as obs
from . import domain, sampling, settling, trigger
from .findings import Finding, fmt
from .inputs import Inputs, read_inputs
from .render import TABLE_WIDTH, bound_lines, VERDICT_COLOR, clean, compare_markdown, compare_rows, decisive, md, message_text, painter, wrapped_rows

MODES = ("corrected", "paper", "compare")

#: Options of `check` with their defaults (documented in docs/verification.md).
DEFAULT_OPTIONS = {
    "phi": 0.9,  # factor of the practical bound T(phi), errata R1
    "rho_D": 1.0,  # Young weight of e_n e_D
    "theta_bar": None,  # sup of theta after T_obs (Girard sign); unknown by default
    "observer_error_bound": None,  # e_D_bar after T_obs; unknown by default (O7)
    "settling_time": None,  # a budget: C5 fails if the chosen bound exceeds it
    "bound": "star",  # which bound the budget is compared with: "star" or "L1"
    "observer_estimate": False,  # run the empirical T_obs estimate (SciPy; slow)
    "theta_update": "euler",  # discretisation of theta for D5: "euler" or "exact"
    "C_H": None,  # Hoelder constant of eps for the MIET (D4)
    "L": None,  # Lipschitz constant of eps for the MIET (D4)
    "sampled": None,  # numbers of the loop that runs (ftcontrol.loop_evidence); None: S2 is conditional
}


class GainConditionError(FtcontrolError, ValueError):
    """Raised by `GainReport.raise_if_failed` when a blocking finding fails."""


@dataclass(frozen=True)
class GainReport:
    """Findings and bounds of one `check` run.

    Attributes
    ----------
    mode : {"corrected", "paper", "compare"}
        Which conditions were evaluated.
    findings : tuple of Finding
        The findings kept after ``ignore``, in checklist order.
    bounds : dict
        ``T_L1``, ``T_star``, ``T_phi``, ``phi``, ``T_obs``, ``T_obs_status`` and
        details (per channel, stacked, delta terms, rho and its source).
    paper : GainReport or None
        The paper-mode report (``mode="compare"`` only).
    ignored : tuple of str
        Ids dropped with ``ignore``.
    source : str or None
        The problem file the report is about, for messages.
    """

    mode: str
    findings: tuple
    bounds: dict
    paper: Optional["GainReport"] = None
    ignored: tuple = ()
    source: Optional[str] = None

    @property
    def verdict(self) -> str:
        """``"failed"``, ``"conditional"`` or ``"certified"`` (docs/verification.md).

        *failed*: a necessary or sufficient finding fails or cannot be decided
        (this includes the sampled-data rows S2, which predict the sampled loop).
        *conditional*: nothing blocks, but at least one finding holds only under a
        named assumption (status ``"conditional"``, listed by `assumptions`).
        *certified*: neither. Paper mode never certifies: it checks the paper's
        literal conditions only, so at best it is conditional on them.
        """
        if any(f.blocking for f in self.findings):
            return "failed"
        if self.mode == "paper" or any(f.status == "conditional" for f in self.findings):
            return "conditional"
        return "certified"

    @property
    def ok(self) -> bool:
        """``verdict != "failed"``: no necessary or sufficient finding fails or is unknown."""
        return not any(f.blocking for f in self.findings)

    @property
    def assumptions(self) -> tuple:
        """The messages of the ``"conditional"`` findings: what a conditional verdict assumes."""
        paper = ("paper mode: the paper's literal conditions only; the corrections and the sampled loop are not examined",) if self.mode == "paper" else ()
        return paper + tuple(f"{f.id}: {f.message}" for f in self.findings if f.status == "conditional")

    def verdict_reasons(self) -> tuple:
        """The lines under the verdict: the failing rows first (what decided ``failed``), then the assumptions.

        Returns
        -------
        tuple of str
            ``"<id> (<status>): <message>"`` per blocking finding, then `assumptions`.
        """
        return tuple(f"{f.id} ({f.status}): {f.message}" for f in self.failures) + self.assumptions

    def _shown(self, failures_only: bool) -> tuple:
        return tuple(f for f in self.findings if decisive(f)) if failures_only else self.findings

    @property
    def failures(self) -> tuple:
        """The blocking findings."""
        return tuple(f for f in self.findings if f.blocking)

    def raise_if_failed(self) -> None:
        """Raise `GainConditionError` listing the blocking findings, if any.

        Raises
        ------
        GainConditionError
            When `ok` is False; the message holds each failure's id and message.
        """
        if not self.ok:
            lines = "; ".join(f"{f.id}: {f.message}" for f in self.failures)
            raise GainConditionError(f"{len(self.failures)} condition(s) failed: {lines}")

    def __getitem__(self, fid: str) -> Finding:
        """The finding with id ``fid`` (KeyError if absent).

        Parameters
        ----------
        fid : str
            Exact finding id, e.g. ``"C3[q1].2"``.

        Returns
        -------
        Finding
            The first finding with that id.

        Raises
        ------
        KeyError
            If no finding has that id.
        """
        for f in self.findings:
            if f.id == fid:
                return f
        raise KeyError(fid)

    # ------------------------------------------------------------------ output
    def to_dict(self) -> dict:
        """The JSON structure of the issue: ``ok``, ``mode``, ``findings``, ``bounds`` (+ ``paper``).

        Returns
        -------
        dict
            Also ``ignored`` when ids were dropped; non-finite numbers become None.
        """
        d = {"verdict": self.verdict, "ok": self.ok, "assumptions": list(self.assumptions), "mode": self.mode, "findings": [f.to_dict() for f in self.findings], "bounds": clean(self.bounds)}
        if self.ignored:
            d["ignored"] = list(self.ignored)
        if self.paper is not None:
            d["paper"] = self.paper.to_dict()
        return d

    def to_json(self, indent: Optional[int] = 2) -> str:
        """JSON text; non-finite numbers become null (``allow_nan=False``).

        Parameters
        ----------
        indent : int or None
            Passed to `json.dumps`; None gives one line.

        Returns
        -------
        str
            The JSON form of `to_dict`.
        """
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


    def to_markdown(self, failures_only: bool = False) -> str:
        """A Markdown table of the findings followed by the bounds.

        Parameters
        ----------
        failures_only : bool
            Keep only the rows that decide the verdict (blocking or conditional).

        Returns
        -------
        str
            The verdict line, the table (``|`` in cells escaped) and a bullet list
            of the bounds; in compare mode one row per id with both verdicts.
        """
        if self.paper is not None:
            return compare_markdown(self, failures_only)
        lines = [f"**{self.verdict.upper()}** (mode: {self.mode})", *[f"- {a}" for a in self.verdict_reasons()], "", "| id | status | kind | value | requirement | margin | equation | message |", "|---|---|---|---|---|---|---|---|"]
        for f in self._shown(failures_only):
            lines.append(f"| {f.id} | {f.status} | {f.kind} | {fmt(f.value)} | {md(f.requirement)} | {fmt(f.margin)} | {md(f.equation)} | {md(f.message)} |")
        lines += ["", *[f"- {s}" for s in bound_lines(self.bounds)]]
        return "\n".join(lines) + "\n"

    def to_table(self, color: Optional[bool] = None, width: int = TABLE_WIDTH, failures_only: bool = False) -> str:
        """A plain-text table for the terminal; colour only on a TTY without ``NO_COLOR``.

        Parameters
        ----------
        color : bool, optional
            Force ANSI colours on or off; None decides from ``sys.stdout`` and
            the ``NO_COLOR`` environment variable.
        width : int
            Line width; messages are wrapped to fit (default 100 columns).
        failures_only : bool
            Keep only the rows that decide the verdict (`Finding.decisive`).

        Returns
        -------
        str
            Aligned columns, the bounds and the verdict line.
        """
        if color is None:
            color = sys.stdout.isatty() and "NO_COLOR" not in os.environ
        paint = painter(color)
        if self.paper is not None:
            rows = compare_rows(self, failures_only)
            head = ("id", "corrected", "margin", "paper", "margin", "message")
            status_cols = (1, 3)
        else:
            head = ("id", "status", "kind", "margin", "message")
            rows = [(f.id, f.status, f.kind, fmt(f.margin), message_text(f)) for f in self._shown(failures_only)]
            status_cols = (1,)
        out = wrapped_rows(head, rows, status_cols, paint, width)
        head_line = paint(self.verdict.upper(), VERDICT_COLOR[self.verdict]) + f" (mode: {self.mode})"
        if self.paper is not None:
            head_line = (paint(self.verdict.upper(), VERDICT_COLOR[self.verdict]) + " (corrected) / "
                         + paint(self.paper.verdict.upper(), VERDICT_COLOR[self.paper.verdict]) + " (paper)")
        out += ["", *bound_lines(self.bounds), "", head_line]
        import textwrap

        for a in self.verdict_reasons():
            out += textwrap.wrap(a, width, initial_indent="  - ", subsequent_indent="    ")
        return "\n".join(out) + "\n"


#: What ``ignore`` may name: a checklist id (errata R8), optionally with
#: its channel/part suffix (``C3[q1]``, ``D3.39``). A typo must not ignore nothing silently.
_IGNORABLE = re.compile(r"(O[1-8]|C[1-8]|D[1-7]|S[1-3]|T1|G[01])([.\[].*)?")


def _filter(findings: Iterable[Finding], ignore: Iterable[str]) -> tuple[tuple, tuple]:
    ign = tuple(ignore)
    bad = [i for i in ign if not (isinstance(i, str) and _IGNORABLE.fullmatch(i))]
    if bad:
        raise InputError("ignore", f"unknown finding id(s) {', '.join(map(repr, bad))}; allowed: O1-O8, C1-C8, D1-D7, S1-S3, T1, G0, G1 "
                         "(optionally with a suffix such as D3.39 or C3[q1])")

    def hit(fid: str) -> bool:
        return any(fid == i or fid.startswith(i + ".") or fid.startswith(i + "[") for i in ign)

    kept = tuple(f for f in findings if not hit(f.id))
    return kept, ign


def _options(options: dict, source) -> dict:
    unknown = sorted(set(options) - set(DEFAULT_OPTIONS))
    if unknown:
        raise TypeError(f"check() got unknown option(s) {unknown}; allowed: {sorted(DEFAULT_OPTIONS)}")
    opts = {**DEFAULT_OPTIONS, **options}
    if not (isinstance(opts["phi"], (int, float)) and 0 < opts["phi"] < 1):
        raise InputError("phi", f"must lie in (0, 1), got {opts['phi']!r}", source)
    if opts["bound"] not in ("star", "L1"):
        raise InputError("bound", f"must be 'star' or 'L1', got {opts['bound']!r}", source)
    if opts["theta_update"] not in ("euler", "exact"):
        raise InputError("theta_update", f"must be 'euler' or 'exact', got {opts['theta_update']!r}", source)
    for key in ("rho_D",):
        if not (isinstance(opts[key], (int, float)) and math.isfinite(opts[key]) and opts[key] > 0):
            raise InputError(key, f"must be a finite number > 0, got {opts[key]!r}", source)
    # Optional numbers: None (unknown) or finite; a bound, a budget or a constant
    # cannot be negative. A NaN here would otherwise print "V_e <= nan" and pass.
    for key, positive in (("theta_bar", False), ("observer_error_bound", False), ("settling_time", True), ("C_H", True), ("L", True)):
        val = opts[key]
        if val is None:
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) or val < 0 or (positive and val == 0):
            need = "> 0" if positive else ">= 0"
            raise InputError(key, f"must be a finite number {need} (or left out), got {val!r}", source)
    return opts


def check(problem, mode: str = "corrected", ignore: Iterable[str] = (), **options) -> GainReport:
    """Check a problem's gains and compute its settling-time bounds.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem; its settings are read with `read_inputs`.
    mode : {"corrected", "paper", "compare"}
        Which conditions to evaluate (see the module docstring).
    ignore : iterable of str
        Finding ids to drop; ``"D3"`` drops ``D3.39`` and ``D3[q1].38`` too.
    **options
        See `DEFAULT_OPTIONS`.

    Returns
    -------
    GainReport
        In compare mode the corrected report with the paper report in ``paper``.

    Raises
    ------
    symbolic.errors.InputError
        For a missing, non-finite or wrongly typed setting, naming its field, an
        unknown ``mode``, or an invalid option value (``phi``, ``bound``,
        ``theta_update``, ``rho_D``).
    TypeError
        For an unknown option name.
    """
    if mode not in MODES:
        raise InputError("mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    inp = read_inputs(problem)
    # The options are keywords of this call, not fields of the problem file: name them so.
    opts = _options(options, "check() argument")
    ev = opts["sampled"]
    # The paper mode stays literal: estimates of D replace nothing there.
    cinp, o8 = obs.disturbance_rows(inp, ev.get("run") if ev else None)
    loop_rows = domain.gain_findings(problem) + sampling.sampled_findings(cinp, ev) + o8
    if mode == "compare":
        corr = _corrected(cinp, opts)
        corr[0].extend(loop_rows)
        pap = _paper(inp, opts)
        kept, ign = _filter(corr[0], ignore)
        pkept, _ = _filter(pap[0], ignore)
        return GainReport("compare", kept, corr[1], GainReport("paper", pkept, pap[1], ignored=ign, source=inp.source), ign, inp.source)
    findings, bounds = _corrected(cinp, opts) if mode == "corrected" else _paper(inp, opts)
    if mode == "corrected":
        findings.extend(loop_rows)
    kept, ign = _filter(findings, ignore)
    return GainReport(mode, kept, bounds, None, ign, inp.source)


# ---------------------------------------------------------------------- corrected
def _corrected(inp: Inputs, opts: dict) -> tuple[list, dict]:
    phi, rho_D = float(opts["phi"]), float(opts["rho_D"])
    findings, bounds = obs.observer_findings(inp, "corrected")
    bounds = {"T_L1": None, "T_star": None, "T_phi": None, "phi": phi, **bounds}
    bounds.update(rho=inp.rho, rho_source="given" if inp.rho_given else "sqrt(eta)", rho_D=rho_D, coupling=inp.coupling)
    if opts["observer_estimate"] and all(f.status == "pass" for f in findings if f.id.startswith(("O1", "O2", "O3"))):
        est = obs.empirical_observer_time(inp)
        bounds["T_obs_estimate"] = est
        findings.append(Finding("O5.estimate", "info", est, "sup over simulated circles of time to ||e|| <= 1e-3", None, "errata R2", "estimate",
                                f"empirical observer settling time {fmt(est)} s (radii up to 1e4): an ESTIMATE, not a bound"))
    c1 = ctl.exponent_findings(inp)
    c2 = ctl.gain_sign_findings(inp)
    findings += c1 + c2
    precond = all(f.status == "pass" for f in c1 + c2)
    channel_bounds, k1_all, k2_all, absorbed_ok, residuals = [], (), (), precond, []
    if precond:
        fs, channel_bounds, k1_all, k2_all, absorbed_ok, residuals = settling.channel_terms(inp, opts, phi, rho_D)
        findings += fs
    p, q = lyapunov_exponents(inp.gamma1, inp.gamma2)
    bounds.update(p=p, q=q, channels=[cb.to_dict() for cb in channel_bounds])
    if precond and absorbed_ok and channel_bounds:
        findings += settling.settling_findings(inp, opts, channel_bounds, (k1_all, k2_all), residuals, bounds)
    elif precond:
        findings.append(Finding("C5", "fail", None, "C3 must hold (or its deficit be absorbable)", None, "(30)", "sufficient", "no settling-time bound: a linear-gain deficit cannot be absorbed"))
    findings += ctl.smoothness_findings(inp)
    findings += trigger.parameter_findings(inp) + trigger.sign_finding(inp) + trigger.paper_findings(inp, "corrected")
    findings += trigger.zeno_finding(inp, opts["C_H"], opts["L"]) + sampling.theta_findings(inp, opts["theta_update"]) + trigger.ft_findings(inp)
    findings += trigger.rule_findings(inp)
    findings += sampling.euler_findings(inp)
    return findings, bounds


# ---------------------------------------------------------------------- paper
def _paper(inp: Inputs, opts: dict) -> tuple[list, dict]:
    findings, bounds = obs.observer_findings(inp, "paper")
    bounds = {"T_L1": None, "T_star": None, "T_phi": None, "phi": None, **bounds}
    c1 = ctl.exponent_findings(inp)
    c2 = [f for f in ctl.gain_sign_findings(inp) if not f.id.endswith(".k3")]
    findings += c1 + c2
    if all(f.status == "pass" for f in c1 + c2):
        pb = ctl.paper_bounds(inp)
        bounds.update(p=pb["p"], q=pb["q"], a1=pb["a1"], a2=pb["a2"], T_L1=pb["T_L1"], T_star=pb["T_star"])
        findings.append(Finding("C4", "info", pb["a2"], f"a1 = 2^p min k1 = {fmt(pb['a1'])}, a2 = 2^q min k2 = {fmt(pb['a2'])}", None, "(40)", "report-only",
                                "the paper's constants (a2 lacks the factor N^(1-q), errata C5)"))
        findings.append(Finding("C5", "pass", pb["T_L1"], f"T_max = 1/(a1(1-p)) + 1/(a2(q-1)) = {fmt(pb['T_L1'])} s", None, "(30)", "sufficient",
                                f"the paper's Eq. (30) gives T_max = {fmt(pb['T_L1'])} s"))
    findings += trigger.parameter_findings(inp) + trigger.paper_findings(inp, "paper")
    return findings, bounds


__all__ = ["check", "GainReport", "GainConditionError", "MODES", "DEFAULT_OPTIONS"]
