"""Exceptions shared by the symbolic pipeline.

Every error that concerns user input carries *where* (a file and a dotted field
such as ``plant.f[1]``) and *what is allowed*, so that the CLI can print one clear
line and exit with code 2.
"""
from __future__ import annotations

from typing import Optional


class FtcontrolError(Exception):
    """Base class of all ftcontrol errors."""


class InputError(FtcontrolError, ValueError):
    """Bad user input: a problem file, an expression or an argument.

    Parameters
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"plant.f[1]"``.
    message : str
        What is wrong and what is allowed.
    source : str, optional
        The file the field comes from.
    """

    def __init__(self, field: str, message: str, source: Optional[str] = None):
        self.field = field
        self.message = message
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field}: {message}")

    def located(self, source: str, prefix: str = "") -> "InputError":
        """Return a copy placed in ``source`` with ``prefix`` prepended to the field.

        Parameters
        ----------
        source : str
            The file the error is to be reported in (replaces any previous source).
        prefix : str, optional
            Text put in front of `field`, e.g. ``"plant."``; ``""`` keeps the field.

        Returns
        -------
        InputError
            A new error of the same type with the same message; ``self`` is unchanged.
        """
        fld = f"{prefix}{self.field}" if prefix else self.field
        err = type(self)(fld, self.message, source)
        return err


class ExpressionError(InputError):
    """An expression string is not plain arithmetic on known names."""


class PlantStructureError(InputError):
    """A plant is not in strict-feedback form (the field names the term)."""


class NonSmoothTermError(InputError):
    """A plant or reference term lacks a derivative that the backstepping law needs.

    The field names the user's term (``plant.f[0]``, ``reference.y``), not the derived
    quantity in which the missing derivative would surface.
    """


class CompilerError(FtcontrolError, RuntimeError):
    """The C compiler was found but failed (a fault of the machine, not of the input).

    Parameters
    ----------
    message : str
        The command and the compiler's first error lines.
    reason : str
        The compiler's first error line, for a one-line report.
    """

    def __init__(self, message: str, reason: str = ""):
        self.reason = reason
        super().__init__(message)


class DerivationError(FtcontrolError):
    """The controller could not be derived for this plant and settings."""


__all__ = ["FtcontrolError", "InputError", "ExpressionError", "PlantStructureError", "NonSmoothTermError", "CompilerError", "DerivationError"]
