"""The CLI works without the import side effects of an editable install.

An editable install's ``.pth`` hook imports ``importlib.util`` at start-up, which
hid ``cli.py`` calling ``importlib.util`` after only ``import importlib``: after a
regular ``pip install .`` every command failed. ``python -S`` skips ``site`` (and so
every ``.pth`` file); the packages come from PYTHONPATH instead, as from a wheel.
``.ci/wheel-check`` installs the real wheel into a fresh venv in CI.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _bare_env() -> dict:
    site = sysconfig.get_paths()["purelib"]
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), site])}


@pytest.mark.parametrize("args", [["--help"], ["check", "--help"], ["--version"]])
def test_cli_starts_without_site_hooks(args, tmp_path):
    # As the console script does (not ``-m``: runpy itself imports importlib.util).
    code = "import sys; from ftcontrol.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-S", "-c", code, *args], cwd=tmp_path, env=_bare_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


def test_wheel_check_script_covers_every_subcommand():
    from ftcontrol.cli import COMMANDS

    script = (ROOT / ".ci" / "wheel-check").read_text()
    assert "from ftcontrol.cli import COMMANDS" in script and "check manipulator" in script and " simulate " in script
    assert "-e " not in script.replace("set -euo", "")  # never an editable install
    assert "wheel-check" in (ROOT / ".ci" / "run").read_text()
    assert COMMANDS
