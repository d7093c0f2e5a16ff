"""``ftcontrol falsify``: search initial states for a run that breaks the certified settling time."""
from __future__ import annotations

import argparse
import json

from .. import options

EPILOG = """\
The search is SciPy's differential evolution over the ball of radius R around
the problem's x0, seeded with the first Monte Carlo states of the same seed; it
spends exactly N simulations on the compiled batch engine and maximises the
settling time (a diverged or non-finite run counts as worst). --out DIR writes
worst.toml (the worst case, replayable with `ftcontrol simulate DIR/worst.toml`),
falsify.json and, with --compare-random, search-vs-random.png.

exit codes: 0 no run settles later than the certified bound; 1 a counterexample
(a run beyond the bound, never settling, or diverging); 2 bad input or usage.
As in `ftcontrol check` (row S3), when a box input limit is active at t = 0 the
bound counts from the time it releases on that run; a run beyond T* from t = 0
but within it from the release is reported as such, exit 0.

example:
  ftcontrol falsify manipulator --radius 0.5 --runs 256 --seed 0 --out fz/ --compare-random
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``falsify``'s options to its parser.

    ``PROBLEM``, the ball (``--radius``), ``--runs`` (>= 8), ``--seed``, ``--bound``,
    ``--compare-random``, ``--out`` and ``--format``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``falsify`` subparser.
    """
    options.problem(p)
    options.radius(p, "ball radius around x0, state units, > 0 (default 0.5)", default=0.5, allowed=options.POSITIVE)
    options.runs(p, "exact number of simulations, >= 8 (default 256)", low=8, default=256)
    options.seed(p, "seed, >= 0; the same seed gives the same result (default 0)")
    options.bound(p, "certified as T* or T_L1, compared with")
    p.add_argument("--compare-random", action="store_true", help="also run Monte Carlo of the same N and seed and compare")
    options.output(p, "write worst.toml, falsify.json (and the plot) into DIR")
    options.output_format(p)


def _fmt(x) -> str:
    return "never" if x is None else f"{x:.6g}"


def plot_comparison(path, search_scores, random_scores, sample_time: float, bound, title: str) -> None:
    """Worst settling time so far against simulations spent: search vs random sampling.

    Parameters
    ----------
    path : path-like
        PNG or PDF file.
    search_scores, random_scores : array_like
        Scores in evaluation order.
    sample_time : float
        Unused except in the label (scores are in seconds).
    bound : float or None
        The certified bound, drawn as a line.
    title : str
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for scores, label in ((search_scores, "falsify (differential evolution)"), (random_scores, "random sampling (Monte Carlo)")):
        s = np.maximum.accumulate(np.asarray(scores, dtype=float))
        ax.step(np.arange(1, s.size + 1), s, where="post", label=label)
    if bound is not None:
        ax.axhline(bound, color="k", ls="--", lw=1, label=f"certified bound {bound:.4g} s")
    ax.set_xlabel("simulations spent [-]")
    ax.set_ylabel(f"worst settling time so far [s] (dt = {sample_time:g} s)")
    from ftcontrol.simulation.plots import keep_span

    keep_span(ax)  # worst times within a few % of each other are not drawn as a jump
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    from symbolic.files import atomic_write

    import io

    buf = io.BytesIO()
    fig.savefig(buf, format=str(path).rsplit(".", 1)[-1].lower())
    plt.close(fig)
    data = buf.getvalue()
    atomic_write(path, lambda fh: fh.write(data))


def run(args: argparse.Namespace) -> int:
    """Search, print the worst case, write the replay.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``radius``, ``runs``, ``seed``, ``bound``,
        ``compare_random``, ``out``/``overwrite`` and ``fmt``.

    Returns
    -------
    int
        1 when the worst run is a counterexample to the certified bound, else 0.
    """
    from pathlib import Path

    from ftcontrol.falsify import falsify, first_reaching, random_scores
    from symbolic.problem.file import load_problem, write_problem

    from ..paths import OutputPlan

    problem = load_problem(args.problem)
    out = None
    if args.out:
        plan = OutputPlan(overwrite=args.overwrite, inputs=[args.problem])
        out = plan.directory(args.out, "--out", ["worst.toml", "falsify.json"] + (["search-vs-random.png"] if args.compare_random else []))
    import sys

    res = falsify(problem, radius=args.radius, runs=args.runs, seed=args.seed, bound=args.bound, progress=sys.stderr.isatty())
    d = res.to_dict(replay=str(Path(args.out) / "worst.toml") if out is not None else None)
    d["worst"]["found_at_run"] = first_reaching(res.scores, res.score)
    if args.compare_random:
        mc = random_scores(problem, args.radius, args.runs, args.seed)
        d["random"] = {"worst_settling_time": mc["worst"], "worst_status": mc["worst_status"], "found_at_run": mc["worst_run"],
                       "runs": args.runs, "seed": args.seed}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_problem(out / "worst.toml", res.problem)
        from symbolic.files import atomic_write

        text = json.dumps(d, indent=2, allow_nan=False).encode()
        atomic_write(out / "falsify.json", lambda fh: fh.write(text))
        if args.compare_random:
            plot_comparison(out / "search-vs-random.png", res.scores, mc["scores"], problem.simulation.sample_time, res.bound["value"],
                            f"{problem.name}: {args.runs} runs, radius {args.radius:g}, seed {args.seed}")
    if args.fmt == "json":
        print(json.dumps(d, indent=2, allow_nan=False))
    else:
        b = res.bound
        print(f"falsify {problem.name}: {res.evaluations} runs in the ball of radius {args.radius:g} around x0 (seed {args.seed})")
        print(f"worst settling time {_fmt(res.settling_time)} s (status {res.status}) at x0 = [{', '.join(f'{v:.6g}' for v in res.x0)}], "
              f"found at run {d['worst']['found_at_run']}")
        print(f"bound {b['name']} = {_fmt(b['value'])} s (check verdict: {b['verdict']}): {res.label}")
        if args.compare_random:
            r = d["random"]
            print(f"random sampling (same {args.runs} runs, seed {args.seed}): worst {_fmt(r['worst_settling_time'])} s "
                  f"(status {r['worst_status']}), reached at run {r['found_at_run']}")
        if out is not None:
            print(f"replay: ftcontrol simulate {out / 'worst.toml'}")
    return 1 if res.counterexample else 0
