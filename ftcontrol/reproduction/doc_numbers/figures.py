"""The reproduction figures of the docs (``docs/_static/reproduction``), rebuilt by one command.

``python -m ftcontrol.reproduction.doc_numbers.figures`` (``make figures``) runs
``ftcontrol reproduce manipulator`` and ``ftcontrol reproduce montecarlo`` into a
temporary directory, copies the four PNGs the docs show and writes ``MANIFEST.json``
beside them: the command, a hash of the code and inputs the figures come from
(`sources`, imports and docstrings left out), the SHA-256 of each PNG, and a fingerprint of the data they plot (numbers
the docs build computes anyway, `fingerprint`).

Two checks use the manifest: ``tests/test_doc_figures.py`` fails when the code hash or a
PNG no longer matches (the figures are stale, or were edited by hand), and the docs build
(``docs/_ext/computed_numbers.py``) warns, so ``sphinx -W`` fails, when the fingerprint
differs from what the code computes now (a change elsewhere, e.g. in the engine, moved
the data). A full rebuild takes minutes, so the docs build does not redo it.
"""
from __future__ import annotations

import ast
import hashlib
import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
TARGET = ROOT / "docs" / "_static" / "reproduction"
MANIFEST = "MANIFEST.json"
COMMAND = "python -m ftcontrol.reproduction.doc_numbers.figures"
#: PNG shown by the docs -> the experiment of ``ftcontrol reproduce`` that writes it.
FIGURES = {"triggering.png": "manipulator", "observer.png": "manipulator", "observer_search.png": "manipulator",
           "settling_vs_radius.png": "montecarlo"}
#: The code and inputs that draw the figures: the reproduction package's modules and the problem file.
SOURCE_GLOBS = ("ftcontrol/reproduction/*.py", "symbolic/problem/builtin/manipulator.toml")


def sources(root: Path = ROOT) -> list:
    """The files of `SOURCE_GLOBS` under ``root``, as sorted relative paths.

    Parameters
    ----------
    root : Path
        The repository's root.

    Returns
    -------
    list of str
        POSIX paths relative to ``root``, sorted.
    """
    return sorted({p.relative_to(root).as_posix() for g in SOURCE_GLOBS for p in root.glob(g)})


def _normalised(path: Path) -> bytes:
    """A Python file's syntax tree without imports and docstrings; other files as they are.

    So moving a module (its imports change) or rewording a docstring leaves the hash alone,
    while any change to what the code does changes it.
    """
    if path.suffix != ".py":
        return path.read_bytes()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if not isinstance(body, list):
            continue
        kept = [n for n in body if not isinstance(n, (ast.Import, ast.ImportFrom))]
        if kept and isinstance(kept[0], ast.Expr) and isinstance(kept[0].value, ast.Constant) and isinstance(kept[0].value.value, str):
            kept = kept[1:]
        node.body = kept or [ast.Pass()]
    return ast.dump(tree).encode()


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def code_hash(root: Path = ROOT) -> str:
    """SHA-256 over `sources` (each file's path and `_normalised` content, in order).

    Parameters
    ----------
    root : Path
        The repository's root, as for `sources`.

    Returns
    -------
    str
        The hex digest, the manifest's ``code_hash``.
    """
    h = hashlib.sha256()
    for rel in sources(root):
        h.update(rel.encode() + b"\0" + _normalised(root / rel) + b"\0")
    return h.hexdigest()


def fingerprint() -> dict:
    """Numbers the figures plot that the docs build computes anyway (cached `.quantities`).

    The proposed run's events and settling time (the triggering and observer figures) and
    the gain search's best closed-loop error (its figure).
    """
    from . import quantities as q

    m = q.proposed_run()[0].metrics()
    return {"proposed.events": int(m["events"]), "proposed.settling_time": m["settling_time"],
            "search.best_error": float(q.best_gain("closed_loop_relative_error"))}


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))
    return a == b


def stale_fingerprint(target: Path = TARGET) -> list:
    """The fingerprint entries whose recorded value differs from the computed one (empty: current).

    Parameters
    ----------
    target : Path
        The figures' directory, holding ``MANIFEST.json``.

    Returns
    -------
    list of str
        One line per differing entry, ``"key: figures <recorded>, code <computed>"``.
    """
    recorded = json.loads((target / MANIFEST).read_text(encoding="utf-8"))["fingerprint"]
    now = fingerprint()
    return [f"{k}: figures {recorded.get(k)!r}, code {now[k]!r}" for k in now if not _same(recorded.get(k), now[k])]


def rebuild(target: Path = TARGET) -> dict:
    """Regenerate the figures into ``target`` and write the manifest; returns the manifest.

    Runs the manipulator and Monte Carlo reproductions (minutes) in a temporary
    directory and copies the PNGs of `FIGURES`.

    Parameters
    ----------
    target : Path
        Directory receiving the PNGs and ``MANIFEST.json`` (created if missing;
        existing files of the same names are replaced).

    Returns
    -------
    dict
        The manifest: ``command``, ``code_hash``, ``sources``, ``files`` (PNG name ->
        SHA-256) and ``fingerprint``.
    """
    from ..manipulator import manipulator
    from ..montecarlo import monte_carlo

    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ftc-figures-") as tmp:
        manipulator(Path(tmp) / "manipulator", progress_bar=False)
        monte_carlo(Path(tmp) / "montecarlo", progress_bar=False)
        for name, experiment in FIGURES.items():
            shutil.copyfile(Path(tmp) / experiment / name, target / name)
    manifest = {"command": COMMAND, "code_hash": code_hash(), "sources": sources(),
                "files": {name: _sha256(target / name) for name in FIGURES}, "fingerprint": fingerprint()}
    (target / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return manifest


if __name__ == "__main__":  # pragma: no cover - the one command behind `make figures`
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else TARGET
    print(json.dumps(rebuild(out), indent=2))
