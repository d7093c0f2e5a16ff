"""How a command's failures and warnings reach the terminal: one line each, with an exit code.

A user of the command line should never read a Python traceback or a warning's
``file:line: Category: text`` plus source line: `failure` maps what a command raised
to an exit code and one line; `warnings_as_lines` prints each warning as
``ftcontrol CMD: warning: text``. ``--debug`` restores the Python forms.
"""
from __future__ import annotations

import contextlib
import sys
import warnings
from typing import Iterator

#: Exit code of faults of the machine rather than of the input.
EXIT_ENVIRONMENT = 3
#: Exit code of an unexpected exception (a bug in ftcontrol).
EXIT_INTERNAL = 70
#: Exit code after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


@contextlib.contextmanager
def warnings_as_lines(prefix: str, debug: bool = False) -> Iterator[None]:
    """Within the block, print every warning as one line ``PREFIX: warning: text`` on stderr.

    The text is the warning's message with its whitespace collapsed; a category other
    than `UserWarning` is named (``warning (FutureWarning): ...``), since it says what
    kind of notice it is (a deprecated spelling, a runtime fault). While a tqdm progress
    bar is on screen the line goes through ``tqdm.write``, so it is not appended to the
    bar. Python's filters still decide which warnings are shown (each once per place by
    default).

    Parameters
    ----------
    prefix : str
        What starts the line, e.g. ``"ftcontrol demo"``.
    debug : bool
        Keep Python's own format (file, line and source) instead.
    """
    with warnings.catch_warnings():  # restores showwarning on exit, also after an exception
        if not debug:
            def show(message, category, filename, lineno, file=None, line=None) -> None:
                kind = "" if category is UserWarning else f" ({category.__name__})"
                text = f"{prefix}: warning{kind}: {' '.join(str(message).split())}"
                bars = sys.modules.get("tqdm")
                if bars is not None and getattr(bars.tqdm, "_instances", None):
                    bars.tqdm.write(text, file=file or sys.stderr)  # on its own line, the bars redrawn below
                else:
                    print(text, file=file or sys.stderr)

            warnings.showwarning = show
        yield


def failure(exc: BaseException) -> tuple[int, str]:
    """The exit code and the one-line message of an exception that ended a command.

    Parameters
    ----------
    exc : BaseException
        What the command raised.

    Returns
    -------
    (int, str)
        2 for an `InputError` or a `DerivationError` (the problem cannot be
        derived as asked); `EXIT_INTERRUPTED` for Ctrl-C; `EXIT_ENVIRONMENT`
        for an `OSError` (the file and the system's reason, with what to do for a
        full disk or a read-only place) or a compiler failure; `EXIT_INTERNAL`
        otherwise (the exception type and message; ``--debug`` shows where).
    """
    import errno

    from symbolic.errors import DerivationError, InputError

    if isinstance(exc, (InputError, DerivationError)):
        return 2, f"error: {exc}"
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "interrupted"
    if isinstance(exc, OSError):
        where = f" {exc.filename}" if exc.filename else ""
        reason = exc.strerror or str(exc) or type(exc).__name__
        advice = {errno.ENOSPC: "free some space (or choose another --out) and rerun",
                  errno.EDQUOT: "free some space (or choose another --out) and rerun",
                  errno.EROFS: "choose a writable location",
                  errno.EACCES: "choose a location you may write to",
                  errno.EPERM: "choose a location you may write to"}.get(exc.errno, "")
        return EXIT_ENVIRONMENT, f"error:{where and ' ' + where.strip() + ':'} {reason}{'; ' + advice if advice else ''}"
    from symbolic.errors import CompilerError

    if isinstance(exc, CompilerError):
        return EXIT_ENVIRONMENT, (f"error: the C compiler failed ({exc.reason or 'see --debug'}); repair it, or take it off "
                                  "PATH (without a compiler the CasADi virtual machine runs the loop)")
    text = str(exc).strip().splitlines()[0][:300] if str(exc).strip() else ""
    return EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {text} (a bug in ftcontrol; rerun with --debug for the traceback)"


__all__ = ["EXIT_ENVIRONMENT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "failure", "warnings_as_lines"]
