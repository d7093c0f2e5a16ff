"""The whole controller as embeddable C: `export_c` writes it, `load` drives it from Python.

``ftcontrol export PROBLEM --target c --prefix NAME --out DIR`` writes

* ``DIR/NAME.h``: the contract (types, sizes, ``NAME_state``, ``NAME_init``,
  ``NAME_step``), with the units, gains and problem hash in its comments;
* ``DIR/NAME.c``: the finiteness checks and the state commit around the tick;
* ``DIR/NAME_tick.c`` / ``NAME_tick.h``: CasADi's code generation of the
  simulator's controller tick (`ftcontrol.simulation.controller_tick`,
  adapted by `ftcontrol.export.tick`), so the C runs exactly the computation
  ``ftcontrol simulate`` runs.

See ``docs/how-to/export-c.md`` for a firmware main loop.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import List, Union

from .loader import ExportedController, load

#: Accepted values of the options, in the order ``--help`` lists them.
PRECISIONS = ("double", "float")
REFERENCES = ("compiled", "input")
TARGETS = ("c",)


def check_prefix(prefix: str) -> str:
    """Return ``prefix`` if it can start every C symbol of an export, else raise `InputError`.

    Parameters
    ----------
    prefix : str
        A C identifier: a letter, then up to 23 letters, digits or ``_``, not ending
        in ``_``, no ``__``, not a C keyword. The length limit keeps the longest
        generated name (``NAME_start_sparsity_out``) within 43 characters (C99 promises 31
        significant characters for external names; current toolchains take far more).

    Raises
    ------
    symbolic.errors.InputError
        Naming ``--prefix``.
    """
    import re

    from symbolic.codegen.laws import check_identifier
    from symbolic.errors import InputError

    if not isinstance(prefix, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,23}", prefix or "") or prefix.endswith("_"):
        raise InputError("--prefix", f"{prefix!r} is not allowed; use a C identifier: a letter, then up to 23 letters, digits "
                         "or '_' (not ending in '_', no '__'), e.g. arm_ctl")
    return check_identifier(prefix, "--prefix")


def export_c(problem, out: Union[str, Path], prefix: str, precision: str = "double", reference: str = "compiled",
             overwrite: bool = False) -> List[Path]:
    """Write the exported controller of ``problem`` into the directory ``out``.

    Parameters
    ----------
    problem : symbolic.problem.Problem
        Any problem ``ftcontrol simulate`` accepts; the controller is ``"proposed"``
        (the derived law, the problem's observer and trigger).
    out : str or pathlib.Path
        A directory that does not exist yet (or any directory with ``overwrite``).
    prefix : str
        ``NAME``: every C symbol starts with it (`check_prefix`).
    precision : {"double", "float"}
        ``NAME_real``; ``float`` for targets without a double-precision FPU.
    reference : {"compiled", "input"}
        ``y_r(t)`` and its derivatives computed inside from ``t``, or passed in ``ref``.
    overwrite : bool
        Replace the controller's files in an existing ``out``.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    symbolic.errors.InputError
        A bad option (naming it), an existing ``out`` without ``overwrite``, a
        problem the simulator refuses, or ``reference = "input"`` in filter mode.
    """
    from symbolic.errors import InputError

    from .. import __version__
    from ..simulation import build_loop, problem_hash, validate_simulation
    from .tick import build_exported_tick
    from .writer import check_output, render_sources, write_directory

    check_prefix(prefix)
    if precision not in PRECISIONS:
        raise InputError("--precision", f"{precision!r} is not allowed; allowed: {', '.join(PRECISIONS)}")
    if reference not in REFERENCES:
        raise InputError("--reference", f"{reference!r} is not allowed; allowed: {', '.join(REFERENCES)}")
    out = check_output(out, overwrite)
    if reference == "input" and problem.controller.singularity == "filter":
        raise InputError("--reference", "'input' is not available with controller.singularity = 'filter' (its command filter "
                         "is driven by y_r(t) itself); use --reference compiled")
    validate_simulation(problem)
    model = build_loop(problem, "proposed")
    exported = build_exported_tick(problem, model, reference, prefix)
    with tempfile.TemporaryDirectory(prefix="ftcontrol-export-") as scratch:
        files = render_sources(problem, exported, prefix, precision, reference, problem_hash(problem), __version__, Path(scratch))
    return write_directory(files, out, overwrite)


__all__ = ["PRECISIONS", "REFERENCES", "TARGETS", "ExportedController", "check_prefix", "export_c", "load"]
