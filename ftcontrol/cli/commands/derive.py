"""``ftcontrol derive``: derive the fixed-time controller of a problem; print LaTeX, emit C.

Imports SymPy and CasADi only when it runs (the CLI loads this module for ``--help``).
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Any, List

from .. import options

#: Channels of this order and above use the CasADi-AD route under ``--route auto``
#: Measured with ``benchmarks/derive.py`` (gcc -O1, 2 cores): the SymPy route meets the
#: goals through n = 6 (2.7 s) and its u* has 2-3x fewer instructions (n = 6: 4866 vs
#: 11805), so it stays the default there; at n = 7 it takes 8.4 s against 3.9 s.
AD_ROUTE_FROM_ORDER = 7

DESCRIPTION = """\
Derive the fixed-time backstepping controller of every channel of a problem:
tracking errors e_i, virtual controls alpha_1..alpha_{n-1} with their exact time
derivatives along the known dynamics, and the law u* (paper Eqs. (18)-(25), with
the corrections of the errata). Without options it prints a summary: channels,
orders, modes, the proof status of every input gain g_i, expression sizes and the
derivation's warnings.

singularity modes (controller.singularity in the problem file):
  patched  sig(e, gamma) is replaced by an odd polynomial on |e| < patch_width,
           so u* is bounded (default)
  raw      the paper's law literally; u* is unbounded near e_1 = 0
  filter   command-filtered backstepping; filters replace alpha_{i-1}'

derivative routes (--route):
  sympy    exact SymPy differentiation, then conversion to CasADi
  ad       CasADi automatic differentiation of alpha_{i-1} (no SymPy diff)
  auto     sympy below order %d, ad from order %d on (default); filter mode
           and --latex always use sympy
""" % (AD_ROUTE_FROM_ORDER, AD_ROUTE_FROM_ORDER)

EPILOG = """\
--emit-c DIR writes DIR/u_star.c and DIR/u_star.h: CasADi-generated C with a
function u_star(t, x, dhat) -> u. For one channel x is the channel state (n x 1)
and dhat a scalar; for several channels x is the physical state, dhat has one
entry per channel and u is the physical input after the input map. Compile with
`gcc -shared -fPIC -O2 u_star.c -o libu_star.so -lm` (see docs/codegen.md).
The whole controller (observer, trigger, hold, saturation): `ftcontrol export`.

exit codes: 0 success; 2 bad input or usage (the message names the file and field).
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``derive``'s options to its parser.

    ``PROBLEM``, ``--latex``, ``--emit-c DIR``, ``--route`` and ``--overwrite``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``derive`` subparser.
    """
    options.problem(p)
    p.add_argument("--latex", action="store_true", help="print every derived quantity in LaTeX")
    p.add_argument("--emit-c", metavar="DIR", default=None, help="write standalone C for u_star into DIR (created if missing)")
    p.add_argument("--route", choices=("auto", "sympy", "ad"), default="auto", help="derivative route (default: auto)")
    p.add_argument("--overwrite", action="store_true", help="replace existing files in the --emit-c directory (default: refuse them)")


def _route_for(requested: str, n: int, singularity: str, latex: bool) -> str:
    if singularity == "filter" or latex:
        return "sympy"
    if requested == "auto":
        return "ad" if n >= AD_ROUTE_FROM_ORDER else "sympy"
    return requested


def _fmt_gains(values) -> str:
    return ", ".join(f"{v:g}" for v in values)


def _derive_channel(args: argparse.Namespace, problem, j: int) -> tuple:
    """Derive channel ``j``: ``(CasADi law functions, the SymPy law or None, summary lines)``."""
    import warnings

    from symbolic.design.backstepping import SingularityWarning, derive
    from symbolic.codegen.ad import derive_ad
    from symbolic.codegen.laws import law_functions
    from symbolic.errors import InputError, NonSmoothTermError
    from symbolic.problem.smoothness import check_law_derivatives, locate

    settings, plant = problem.controller, problem.plant
    channel, ref = plant.channels[j], problem.references[j]
    route = _route_for(args.route, channel.n, settings.singularity, args.latex)
    if args.route == "ad" and route != "ad":
        raise InputError("--route", f"'ad' cannot derive singularity = {settings.singularity!r}; use sympy")
    start = time.perf_counter()
    notes: List[str] = []
    law = None
    try:  # the user's field, as the file names it, for a term lacking a needed derivative
        check_law_derivatives(channel, ref, settings.singularity)
    except NonSmoothTermError as exc:
        raise locate(exc, j, len(plant.channels), problem.source) from None
    if route == "ad":
        fns = derive_ad(channel, ref, settings)
        if settings.singularity == "raw" and channel.n >= 2:
            notes.append("singularity='raw' (paper-literal): u* is unbounded near e_1 = 0 (errata R5)")
    else:
        with warnings.catch_warnings():
            # The warning is reported in the summary below, not as a Python warning.
            warnings.simplefilter("ignore", SingularityWarning)
            law = derive(channel, ref, settings)
        notes.extend(law.warnings)
        fns = law_functions(law)
    elapsed = time.perf_counter() - start
    k1, k2, k3 = settings.gains_for(channel.n)
    lines = [f"channel {j + 1}: {channel.name}, order n = {channel.n}, states {', '.join(map(str, channel.states))}, input {channel.input}",
             f"  reference y_r = {ref}",
             f"  modes: singularity = {settings.singularity}, coupling = {settings.coupling}, route = {route}",
             f"  gains: k1 = ({_fmt_gains(k1)}), k2 = ({_fmt_gains(k2)}), k3 = ({_fmt_gains(k3)}), "
             f"gamma1 = {settings.gamma1:g}, gamma2 = {settings.gamma2:g}"]
    for proof in channel.gain_proofs():
        lines.append(f"  {proof.term} = {channel.g[int(proof.term[2:-1])]}: {proof.status} ({proof.reason})")
    sizes = ", ".join(f"{f.name()} {f.n_instructions()}" for f in (*fns.alphas, fns.u_star))
    lines.append(f"  size (CasADi instructions): {sizes}")
    lines.append(f"  derived and converted in {elapsed:.2f} s")
    lines.extend(f"  warning: {note}" for note in notes)
    return fns, law, lines


def run(args: argparse.Namespace) -> int:
    """Derive, print the summary or the LaTeX, optionally emit C.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options: ``problem``, ``latex``, ``route``, ``emit_c`` and ``overwrite``.

    Returns
    -------
    int
        0 on success. A derivation that fails raises `DerivationError` (exit 2).
    """
    from symbolic.codegen.emit import emit_c
    from symbolic.codegen.laws import stacked_u_star
    from symbolic.errors import DerivationError
    from symbolic.problem.file import load_problem
    from symbolic.problem.setup_values import check_law

    problem = load_problem(args.problem)
    if args.emit_c is not None:  # before deriving: a bad --emit-c must cost nothing
        from ..paths import OutputPlan

        OutputPlan(args.overwrite, [args.problem]).directory(args.emit_c, "--emit-c", ["u_star.c", "u_star.h"])
    plant = problem.plant
    laws: List[Any] = []
    sympy_laws: List[Any] = []
    lines = [f"problem {problem.name}" + (f" ({problem.source})" if problem.source else ""), f"channels: {len(plant.channels)}"]
    x_start = problem.simulation.x0 or (0.0,) * len(plant.states)
    for j in range(len(plant.channels)):
        fns, law, channel_lines = _derive_channel(args, problem, j)
        ch = plant.channels[j]  # before any C is emitted: the derived u* must be finite at x0
        check_law(fns, [x_start[i] for i in plant.channel_state_index[j]], ch.name, problem.source, ch.states)
        laws.append(fns)
        sympy_laws.extend([law] if law is not None else [])
        lines.extend(channel_lines)

    if args.latex:
        try:
            from symbolic.design.latex import render_latex
        except ImportError:
            raise DerivationError("LaTeX rendering (symbolic.design.latex) is not available in this installation") from None
        for law in sympy_laws:
            print(render_latex(law))
    else:
        print("\n".join(lines))

    if args.emit_c is not None:
        ch = plant.channels[0]
        if len(laws) == 1 and tuple(plant.states) == tuple(ch.states) and tuple(plant.input_map) == (ch.input,):
            target = laws[0]  # the channel is the plant: u = v
        else:
            target = stacked_u_star(plant, laws)  # physical x in, physical u out
        path = emit_c(target, args.emit_c, name="u_star")
        print(f"wrote {path} and {path.with_suffix('.h')}", file=sys.stderr if args.latex else sys.stdout)
    return 0
