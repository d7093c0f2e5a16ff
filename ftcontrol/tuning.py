"""`tune_for_loop(problem, T)`: closed-form gains, accepted only if the loop that runs meets the budget.

`verification.tune.tune` sizes the gains so that the continuous-time bound meets
the budget ``T``. Large gains can break the *sampled* loop (the 1 ms budget of
the example gives ``k ~ 4383``, which diverges at the second sample), so here a
proposal is accepted only when, at the problem's own sample time and input limit,

1. `verification.check` with the loop evidence (`ftcontrol.loop_evidence`) is not
   *failed* (sampled-data rows S2, input limit S3, budget C5 included);
2. the compiled nominal run settles within ``T``;
3. `ftcontrol.falsify.falsify` with a small budget finds no run that settles later
   than ``T`` (or diverges) in the ball of radius ``radius`` around ``x0``.

When a proposal is refused, `smallest_budget` finds the smallest budget that is
accepted at this sample time: bisection in ``log T`` on the analytic rows (S2.step,
S2.jump: the law at ``x0`` only, no compilation), then upward steps of 25 % until
the full test passes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional


@dataclass
class LoopTune:
    """A tuning proposal and the evidence about the loop that runs.

    Attributes
    ----------
    result : verification.tune.TuneResult
        The closed-form proposal (gains, tuned problem).
    report : verification.report.GainReport
        Check of the tuned problem with the loop evidence and the budget.
    nominal_settling : float or None
        Settling time of the compiled nominal run (None: never settled or faulted).
    falsify_worst : float or None
        Worst settling time found by the small falsification (None: fault or never).
    falsify_runs : int
        Simulations the falsification spent (0 when it was not reached).
    reasons : list of str
        Why the proposal is refused (empty when accepted).
    smallest : float or None
        After a refusal: the smallest budget accepted at this sample time (None if
        none up to ``1e3`` times the requested budget).
    """

    result: object
    report: object
    nominal_settling: Optional[float]
    falsify_worst: Optional[float]
    falsify_runs: int
    reasons: list = field(default_factory=list)
    smallest: Optional[float] = None

    @property
    def accepted(self) -> bool:
        """True when every test passed."""
        return not self.reasons


def _analytic_ok(problem, T: float, bound: str, stacked: bool) -> bool:
    from verification.report import check
    from verification.tune import tune

    from .loop_evidence import loop_evidence

    res = tune(problem, T, bound=bound, stacked=stacked)
    rep = check(res.problem, settling_time=T, bound=bound, sampled=loop_evidence(res.problem, run=False))
    return not any(f.blocking for f in rep.findings if f.id.startswith("S2"))


def evaluate(problem, settling_time: float, bound: str = "star", stacked: bool = False, radius: float = 0.1, runs: int = 32,
             seed: int = 0) -> LoopTune:
    """Tune in closed form and test the proposal on the loop that runs (see the module docstring).

    Parameters
    ----------
    problem : Problem
        The problem; its sample time, input limit and disturbance are kept.
    settling_time : float
        Budget ``T > 0`` in seconds.
    bound : {"star", "L1"}
        Which bound must meet the budget.
    stacked : bool
        One stacked Lyapunov function (``N = sum n_j``).
    radius : float
        Ball radius of the falsification around ``x0``.
    runs : int
        Simulations of the falsification (``>= 8``).
    seed : int
        Seed of the falsification.

    Returns
    -------
    LoopTune
        The proposal, its report and the reasons for a refusal.
    """
    from verification.report import check
    from verification.tune import tune

    from .falsify import falsify
    from .loop_evidence import loop_evidence

    res = tune(problem, settling_time, bound=bound, stacked=stacked)
    ev = loop_evidence(res.problem)
    rep = check(res.problem, settling_time=settling_time, bound=bound, sampled=ev)
    out = LoopTune(res, rep, (ev["run"] or {}).get("settling_time"), None, 0)
    if not rep.ok:
        out.reasons += [f"{f.id}: {f.message}" for f in rep.failures]
        return out
    run = ev["run"]
    if run["status"] != "ok" or run["settling_time"] is None or run["settling_time"] > settling_time:
        got = "does not settle" if run["settling_time"] is None else f"settles at {run['settling_time']:.6g} s"
        out.reasons.append(f"the compiled nominal run {got}, beyond the budget {settling_time:.6g} s")
        return out
    fz = falsify(res.problem, radius=radius, runs=runs, seed=seed, bound=bound)
    out.falsify_worst, out.falsify_runs = fz.settling_time, fz.evaluations
    if fz.status != "ok" or fz.settling_time is None or fz.settling_time > settling_time:
        got = fz.status if fz.status != "ok" else ("never settles" if fz.settling_time is None else f"settles at {fz.settling_time:.6g} s")
        out.reasons.append(f"falsify ({fz.evaluations} runs, radius {radius:g}) found x0 = [{', '.join(f'{v:.4g}' for v in fz.x0)}] that {got}, "
                           f"beyond the budget {settling_time:.6g} s")
    return out


def smallest_budget(problem, settling_time: float, bound: str = "star", stacked: bool = False, radius: float = 0.1, runs: int = 32,
                    seed: int = 0, max_factor: float = 1e3) -> Optional[float]:
    """The smallest budget (to 3 digits) whose proposal `evaluate` accepts at this sample time.

    Parameters
    ----------
    problem, settling_time, bound, stacked, radius, runs, seed
        As for `evaluate`; ``settling_time`` is the refused budget.
    max_factor : float
        Search up to ``max_factor * settling_time``.

    Returns
    -------
    float or None
        The budget in seconds, or None if none was accepted.
    """
    lo, hi = math.log(settling_time), math.log(settling_time * max_factor)
    if not _analytic_ok(problem, math.exp(hi), bound, stacked):
        return None
    if _analytic_ok(problem, math.exp(lo), bound, stacked):
        hi = lo
    else:
        while hi - lo > math.log(1.001):
            mid = 0.5 * (lo + hi)
            if _analytic_ok(problem, math.exp(mid), bound, stacked):
                hi = mid
            else:
                lo = mid
    T = _ceil3(math.exp(hi))
    while T <= settling_time * max_factor:
        if evaluate(problem, T, bound, stacked, radius, runs, seed).accepted:
            return T
        T = _ceil3(T * 1.25)
    return None


def _ceil3(x: float) -> float:
    """``x`` rounded *up* to 3 significant digits (a budget printed must still be accepted)."""
    step = 10.0 ** (math.floor(math.log10(x)) - 2)
    return float(f"{math.ceil(x / step * (1 - 1e-12)) * step:.3g}")


__all__ = ["LoopTune", "evaluate", "smallest_budget"]
