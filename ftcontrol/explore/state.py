"""What is on the explorer's screen, as plain data: field texts -> a validated `Problem`.

No widget code here: the Panel app (`ftcontrol.explore.app`) only copies widget
values into an `ExplorerState` and shows what `build` returns, so every rule is
testable without a browser. Validation is the problem-file loader's own
(`symbolic.problem.file.revalidate`) plus `ftcontrol.simulation.validate_simulation`,
so a bad value gets, next to its field, the very message ``ftcontrol check FILE`` or
``ftcontrol simulate FILE`` prints for the same value in a file.
"""
from __future__ import annotations

import dataclasses
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Optional

from symbolic.errors import InputError
from symbolic.problem import Problem

from .fields import FIELDS, TRIGGER_KIND, X0, element, format_value, initial_state_fields, parse_text

#: Where an error that belongs to no single field is shown.
GENERAL = "problem"

_INDEX = re.compile(r"\[\d+\]$")


def x0_fields(problem: Problem):
    """The initial-state fields of a problem's plant (`fields.initial_state_fields`).

    Parameters
    ----------
    problem : Problem
    """
    plant = problem.plant
    return initial_state_fields([str(x) for x in plant.states], [str(u) for u in plant.state_units] if plant.state_units else None)


@dataclass(frozen=True)
class Built:
    """The outcome of `build`: a problem to run, or the errors to show.

    Attributes
    ----------
    problem : Problem or None
        The validated problem; None when any field is bad (nothing runs on a
        value the user did not type).
    errors : dict
        Field key (``"controller.k1"``, or `GENERAL`) -> the message, ``"<dotted
        field>: <what is wrong and what is allowed>"``, exactly as the CLI prints it
        after the file name.
    """

    problem: Optional[Problem]
    errors: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the problem was built (no error)."""
        return self.problem is not None and not self.errors


def initial_texts(problem: Problem) -> dict:
    """The text of every exposed field for a problem's current settings.

    Parameters
    ----------
    problem : Problem
        A loaded problem.

    Returns
    -------
    dict
        Key (``"controller.k1"``, ..., ``"simulation.x0[0]"``, ..., ``"trigger.kind"``)
        -> text (see `format_value`); one ``x0`` field per state, zeros when the problem
        sets no ``x0``.
    """
    texts = {f.key: format_value(getattr(getattr(problem, f.section), f.name)) for f in FIELDS}
    texts[TRIGGER_KIND] = problem.trigger.kind
    limits = problem.simulation.saturation
    if limits and len(set(limits)) == 1:  # the loader broadcasts one number to every input
        texts["simulation.saturation"] = format_value(limits[0])
    x0 = problem.simulation.x0 or (0.0,) * len(problem.plant.states)
    texts.update({f.key: format_value(float(v)) for f, v in zip(x0_fields(problem), x0)})
    return texts


#: Fields whose empty text means "not set" (None in the settings): no limit.
OPTIONAL = ("simulation.saturation",)


def _parse(key: str, text: str):
    value = parse_text(text)
    if value == "":
        if key in OPTIONAL:
            return None
        raise InputError(key, "is empty; give a value (as in the problem file)")
    return value


def _message(exc: InputError) -> str:
    return f"{exc.field}: {exc.message}"


def _widget_key(error_field: str, keys) -> Optional[str]:
    """The exposed key an error's dotted field belongs to.

    ``simulation.x0[2]`` is a field of its own; ``controller.k1[2]`` belongs to
    ``controller.k1`` (one field holds the list).
    """
    if error_field in keys:
        return error_field
    key = _INDEX.sub("", error_field)
    return key if key in keys else None


def _gather(base: Problem, values: Mapping[str, object]) -> dict:
    """The values by problem-file key: the ``x0[i]`` fields become one ``x0`` list.

    An element without a value (its field was refused) keeps ``base``'s, so the
    other fields can still be checked.
    """
    out = {key: value for key, value in values.items() if element(key) is None}
    items = {element(key)[1]: value for key, value in values.items() if element(key) is not None}
    if items:
        x0 = list(base.simulation.x0 or (0.0,) * len(base.plant.states))
        for i, value in items.items():
            x0[i] = value
        out[X0] = x0
    return out


def _apply(base: Problem, values: Mapping[str, object]) -> Problem:
    """``base`` with the raw values set, validated by the problem-file rules."""
    from symbolic.problem.file import revalidate

    from ftcontrol.simulation import validate_simulation

    sections: dict = {}
    for key, value in _gather(base, values).items():
        section, name = key.split(".", 1)
        current = sections.get(section, getattr(base, section))
        # A list stays a list: the loader turns it into the settings' tuple (and an empty
        # tuple would be dropped by settings_to_raw as "not set" instead of refused).
        sections[section] = dataclasses.replace(current, **{name: value})
    problem = revalidate(base.replace(**sections), source=base.source or "<explorer>")
    validate_simulation(problem)
    return problem


def build(base: Problem, texts: Mapping[str, str]) -> Built:
    """Validate the field texts against ``base``; return the problem or every error.

    Each text is read as a TOML value (`ftcontrol.explore.fields.parse_text`). An
    error is attributed to the field its dotted name points at; that field is then
    set back to ``base`` and the others are checked again, so several bad fields
    are all reported at once.

    Parameters
    ----------
    base : Problem
        The problem the fields modify (its plant and references are kept).
    texts : mapping
        Key -> text, as `initial_texts` returns (missing keys keep ``base``).

    Returns
    -------
    Built
        ``problem`` set when every field is valid, else ``errors``.
    """
    pending: dict = {}
    errors: dict = {}
    for key, text in texts.items():
        try:
            pending[key] = _parse(key, text)
        except InputError as exc:
            errors[key] = _message(exc)
    for _ in range(len(pending) + 1):
        try:
            problem = _apply(base, pending)
        except InputError as exc:
            key = _widget_key(exc.field, pending)
            if key is None:
                errors[GENERAL] = _message(exc)
                return Built(None, errors)
            errors[key] = _message(exc)
            pending.pop(key)
            continue
        return Built(None if errors else problem, errors)
    return Built(None, errors)  # pragma: no cover - each pass removes one key


# ---------------------------------------------------------------------- files
def save_problem(problem: Problem, path, overwrite: bool = False) -> Path:
    """Write the problem on screen as a problem file; never replace one silently.

    Parameters
    ----------
    problem : Problem
        A problem from `build` (its plant came from a file or a built-in).
    path : str or path-like
        The file to write (``.toml``); its directory must exist.
    overwrite : bool
        Replace an existing file (the user ticked "overwrite").

    Returns
    -------
    pathlib.Path
        The written path (atomic write, read back before it replaces anything).

    Raises
    ------
    InputError
        Field ``save``: an existing file without ``overwrite``, a name that is not
        ``.toml``, a missing or unwritable directory.
    """
    from symbolic.problem.file import write_problem

    from ftcontrol.cli.paths import output_file

    text = str(path).strip()
    if not text:
        raise InputError("save", "give a file name such as explored.toml")
    out = output_file(Path(text).expanduser(), option="save")
    if out.suffix != ".toml":
        raise InputError("save", f"{out} is not a .toml file; problem files end in .toml")
    if out.exists() and not overwrite:
        raise InputError("save", f"{out} exists; tick 'overwrite' to replace it, or give another name")
    return write_problem(out, problem)


_HEREDOC = "FTCONTROL_PROBLEM"


def cli_command(problem: Problem, origin: Optional[str] = None, path: str = "explored.toml", origin_text: Optional[str] = None) -> str:
    """The shell commands that reproduce what is on screen.

    Parameters
    ----------
    problem : Problem
        The problem on screen.
    origin : str, optional
        The built-in name or file it was loaded from, used as is when the problem
        on screen is exactly that file's content (nothing changed, or just saved).
    path : str
        The file name used when the settings differ from ``origin``: the commands
        first write the problem there (a here-document), then check and simulate it.
    origin_text : str, optional
        ``dump_problem`` of ``origin``'s problem, when the caller has it (the app keeps
        it: loading the manipulator again costs about 0.25 s, on every change).

    Returns
    -------
    str
        ``ftcontrol check ...`` and ``ftcontrol simulate ... --plot`` lines, preceded
        by ``cat > PATH <<'FTCONTROL_PROBLEM'`` ... when a file must be written first.
    """
    from symbolic.problem.file import builtin_problems, dump_problem, load_problem

    text = dump_problem(problem)
    target = None
    if origin:
        try:
            same = (origin_text if origin_text is not None else dump_problem(load_problem(origin))) == text
        except (InputError, ValueError):
            same = False
        if same:
            target = origin if origin in builtin_problems() else shlex.quote(origin)
    lines = []
    if target is None:
        target = shlex.quote(path or "explored.toml")
        lines += [f"cat > {target} <<'{_HEREDOC}'", text.rstrip("\n"), _HEREDOC]
    lines += [f"ftcontrol check {target}", f"ftcontrol simulate {target} --plot"]
    return "\n".join(lines) + "\n"


__all__ = ["GENERAL", "OPTIONAL", "Built", "x0_fields", "initial_texts", "build", "save_problem", "cli_command"]
