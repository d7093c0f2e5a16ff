"""Which front end started a batch, so that a message names the option as that caller writes it.

The batch layer serves the command line (``ftcontrol montecarlo --resume``) and the
Python API (``ftcontrol.monte_carlo(resume=True)``). A message telling the user what to
pass says ``--resume`` to the first and ``resume=True`` to the second: `option` spells
it for whichever front end is calling. The CLI's batch commands run inside
`command_line`; everything else is the API (the default).
"""
from __future__ import annotations

import contextlib
import contextvars
from typing import Iterator

_FRONT_END: contextvars.ContextVar = contextvars.ContextVar("ftcontrol_batch_front_end", default="api")


@contextlib.contextmanager
def command_line() -> Iterator[None]:
    """Within this block, batch messages spell options as command-line flags."""
    token = _FRONT_END.set("cli")
    try:
        yield
    finally:
        _FRONT_END.reset(token)


def option(name: str, value: object = True) -> str:
    """``name`` set to ``value`` as the calling front end spells it.

    Parameters
    ----------
    name : str
        The keyword of `ftcontrol.monte_carlo` / `ftcontrol.sweep` (``resume``,
        ``overwrite``, ``scheduler``, ...); its flag is ``--`` + name with ``-`` for ``_``.
    value : object
        ``True`` for a switch (``--resume`` / ``resume=True``), else the value
        (``--scheduler processes`` / ``scheduler='processes'``).

    Returns
    -------
    str
    """
    if _FRONT_END.get() == "cli":
        flag = "--" + name.replace("_", "-")
        return flag if value is True else f"{flag} {value}"
    return f"{name}={value!r}"


def leave_out(name: str) -> str:
    """How to not give an option: ``leave --scheduler out`` or ``leave scheduler=None``.

    Parameters
    ----------
    name : str
    """
    if _FRONT_END.get() == "cli":
        return f"leave --{name.replace('_', '-')} out"
    return f"leave {name}=None"


__all__ = ["command_line", "option", "leave_out"]
