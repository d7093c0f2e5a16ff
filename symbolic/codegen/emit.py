"""C emission: CasADi-generated standalone C of the control law, written atomically."""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Union

import casadi as ca

from ..errors import InputError
from .laws import LawFunctions, check_identifier, law_functions


def _renamed(function: ca.Function, name: str) -> ca.Function:
    if function.name() == name:
        return function
    ins = function.sx_in()
    return ca.Function(name, ins, function.call(ins), function.name_in(), function.name_out())


def emit_c(law_or_function: Any, directory: Union[str, Path], name: str = "u_star") -> Path:
    """Write CasADi-generated C for the control law and return the ``.c`` path.

    Writes ``DIR/<name>.c`` and ``DIR/<name>.h``. The C function ``<name>`` has the
    inputs ``t`` (scalar), ``x`` (n x 1), ``dhat`` (one per channel) and, in filter
    mode, ``z``; its output is ``u``. Both files are written to a temporary
    directory inside ``DIR`` and moved into place with `os.replace`, so an error
    never leaves a half-written file.

    Parameters
    ----------
    law_or_function : LawFunctions, DerivedLaw or casadi.Function
        A `LawFunctions` contributes its ``u_star``; a `DerivedLaw` is converted
        first; a Function (e.g. from `stacked_u_star`) is emitted as given (renamed).
    directory : str or pathlib.Path
        Created if missing.
    name : str
        Name of the C function and of the files (a plain identifier).

    Returns
    -------
    pathlib.Path
        ``directory / (name + ".c")``.

    Raises
    ------
    InputError
        If ``name`` or an input/output name is not a plain identifier, or
        ``directory`` is a file or cannot be created.
    """
    check_identifier(name, "--emit-c function name")
    if isinstance(law_or_function, ca.Function):
        function = law_or_function
    elif isinstance(law_or_function, LawFunctions):
        function = law_or_function.u_star
    else:
        function = law_functions(law_or_function).u_star
    function = _renamed(function, name)
    for io in (*function.name_in(), *function.name_out()):
        check_identifier(io, f"{name}: input/output name")
    target = Path(directory)
    if target.exists() and not target.is_dir():
        raise InputError("--emit-c", f"{target} exists and is not a directory")
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--emit-c", f"cannot create directory {target}: {exc.strerror}") from None
    scratch = Path(tempfile.mkdtemp(prefix=".emit-", dir=target))
    try:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": True, "verbose": False})
        gen.add(function)
        gen.generate(str(scratch) + os.sep)
        for suffix in (".h", ".c"):  # the header first: a .c never refers to a missing .h
            os.replace(scratch / f"{name}{suffix}", target / f"{name}{suffix}")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return target / f"{name}.c"


__all__ = ["emit_c"]
