"""``ftcontrol examples``: the README's example files reach a regular install, and copying them never overwrites.

Before: the README's shell lines read ``examples/*.toml``, which ``pip install ftcontrol``
did not ship, so they failed from a wheel. ``.ci/wheel-check`` runs the README's commands
from a fresh wheel install; these tests check the pieces in the source tree.
"""
from __future__ import annotations

import re
from pathlib import Path

from ftcontrol.cli import main
from ftcontrol.cli.commands.examples import shipped

ROOT = Path(__file__).resolve().parents[2]
FILES = sorted(p.name for p in (ROOT / "examples").glob("*.toml"))


def test_the_shipped_examples_are_the_repository_examples_byte_for_byte():
    assert list(shipped()) == FILES and FILES
    for name, data in shipped().items():
        assert data == (ROOT / "examples" / name).read_bytes()
    # One copy in the tree: the package data folder is a link to examples/.
    assert (ROOT / "ftcontrol" / "examples").is_symlink()
    assert (ROOT / "ftcontrol" / "examples").resolve() == (ROOT / "examples").resolve()
    assert '"examples/*.toml"' in (ROOT / "pyproject.toml").read_text()


def test_list_names_every_file(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in FILES)


def test_copy_then_rerun_is_a_no_op(tmp_path, capsys):
    dest = tmp_path / "ex"
    assert main(["examples", "--to", str(dest)]) == 0
    assert sorted(p.name for p in dest.iterdir()) == FILES
    assert all((dest / n).read_bytes() == (ROOT / "examples" / n).read_bytes() for n in FILES)
    stamps = {n: (dest / n).stat().st_mtime_ns for n in FILES}
    capsys.readouterr()
    assert main(["examples", "--to", str(dest)]) == 0  # as in a clone, where examples/ already holds them
    assert "identical" in capsys.readouterr().out
    assert {n: (dest / n).stat().st_mtime_ns for n in FILES} == stamps


def test_a_different_file_is_refused_and_nothing_is_copied(tmp_path, capsys):
    dest = tmp_path / "ex"
    dest.mkdir()
    (dest / FILES[-1]).write_text("# mine\n")
    assert main(["examples", "--to", str(dest)]) == 2
    err = capsys.readouterr().err
    assert "--to" in err and FILES[-1] in err and "--overwrite" in err
    assert sorted(p.name for p in dest.iterdir()) == [FILES[-1]]  # refused before any write
    assert (dest / FILES[-1]).read_text() == "# mine\n"
    assert main(["examples", "--to", str(dest), "--overwrite"]) == 0
    assert (dest / FILES[-1]).read_bytes() == (ROOT / "examples" / FILES[-1]).read_bytes()


def test_the_readme_copies_the_examples_before_it_reads_them():
    text = (ROOT / "README.md").read_text()
    shell = [l.strip() for b in re.findall(r"```bash\n(.*?)```", text, re.S) for l in b.splitlines()]
    cmds = [l for l in shell if l.startswith("ftcontrol ")]
    assert cmds[0] == "ftcontrol examples --to examples"
    used = set(re.findall(r"examples/([\w-]+\.toml)", text))
    assert used and used <= set(FILES)
