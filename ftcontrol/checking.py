"""`ftcontrol.check`: the verdict on the loop that runs, the same as ``ftcontrol check``.

`verification.check` is numbers-only: without ``sampled=`` it cannot examine the
sampled loop, so its verdict is at best conditional. This wrapper gives it the
numbers of the loop that runs (`ftcontrol.loop_evidence`: the control law at
``x0`` and the compiled nominal run, cached on disk), exactly as the CLI does, so
``ftcontrol.check(problem).verdict`` and ``ftcontrol check FILE`` agree.

>>> import ftcontrol                                          # doctest: +SKIP
>>> ftcontrol.check(ftcontrol.load_problem("manipulator")).verdict   # doctest: +SKIP
'conditional'
"""
from __future__ import annotations

from typing import Iterable


def check(problem, mode: str = "corrected", ignore: Iterable[str] = (), *, run: bool = True, controller: str = "proposed", **options):
    """Check a problem's gains, bounds and sampled loop (what ``ftcontrol check`` reports).

    Parameters
    ----------
    problem : symbolic.problem.Problem
        The problem, e.g. from `ftcontrol.load_problem`.
    mode : {"corrected", "paper", "compare"}
        As `verification.check`.
    ignore : iterable of str
        Finding ids to drop, as `verification.check`.
    run : bool
        Run the compiled nominal loop at the problem's sample time (default; a few
        seconds cold, cached by problem hash). ``run=False`` skips it (like
        ``ftcontrol check --no-run``): the report's ``S2.run`` row then says the
        loop was not run, and the verdict is at best ``"conditional"``.
    controller : str
        A name of `ftcontrol.controllers.CONTROLLERS` (the loop that is examined).
    **options
        As `verification.report.DEFAULT_OPTIONS`; an explicit ``sampled=`` is used
        as given (no evidence is computed).

    Returns
    -------
    verification.report.GainReport
        The same report ``ftcontrol check`` prints.

    Raises
    ------
    InputError
        A setting the problem-file loader would refuse (``controller.k2 = nan``).
    """
    from symbolic.problem.file import revalidate
    from verification.report import check as check_numbers

    # Settings built in Python (dataclasses.replace, a nan gain) meet the loader's rules.
    problem = revalidate(problem, problem.source or "check() argument")
    if "sampled" not in options:
        from .loop_evidence import loop_evidence

        options["sampled"] = loop_evidence(problem, controller, run=run)
    return check_numbers(problem, mode=mode, ignore=ignore, **options)


def verdict_line(report) -> str:
    """The one-line verdict ``ftcontrol simulate`` prints and `ftcontrol.simulate` stores.

    Parameters
    ----------
    report : verification.report.GainReport
        From `check`.

    Returns
    -------
    str
        ``"verification: certified"`` / ``"conditional"``, or ``"verification:
        FAILED <ids of the blocking findings>"``.
    """
    verdict = report.verdict if report.ok else "FAILED " + ", ".join(f.id for f in report.failures)
    return f"verification: {verdict}"


__all__ = ["check", "verdict_line"]
