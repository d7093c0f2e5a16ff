"""Problem files that used to crash, hang or mislead: each is refused with the field, the number and the limit.

A FIFO or a device as the problem file, TOML nested 900 deep, expressions nested past what
the derivation can differentiate, a repeated key, a name declared twice, a byte-order mark,
and look-alike letters that Python's parser folds into other names.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from symbolic.errors import InputError
from symbolic.problem.expressions import MAX_EXPRESSION_DEPTH
from symbolic.problem.file import MAX_TOML_NESTING, load_problem, loads_problem

CHAIN = '[plant]\nstates = ["x1", "x2"]\ninput = "u"\nf = ["{f}", "0"]\n[simulation]\nduration = 0.2\nx0 = [0.1, 0.0]\n'


def test_a_fifo_as_problem_file_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    code = "import sys; from symbolic.problem.file import load_problem; load_problem(sys.argv[1])"
    proc = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": os.getcwd()})
    assert "is a FIFO (named pipe); a problem file must be a regular file" in proc.stderr


def test_a_device_as_problem_file_is_refused_without_reading_it():
    with pytest.raises(InputError, match="is a device"):
        load_problem("/dev/zero")


def test_toml_nested_900_deep_is_refused_with_the_limit():
    with pytest.raises(InputError, match=f"nested 900 deep; .* {MAX_TOML_NESTING} are allowed"):
        loads_problem("a = " + "[" * 900 + "]" * 900)


def test_a_repeated_key_is_named():
    with pytest.raises(InputError, match="the key 'simulation.duration' is given twice"):
        loads_problem(CHAIN.format(f="x1") + "duration = 0.3\n")


def test_a_name_clash_names_both_declarations():
    with pytest.raises(InputError, match=r"first at plant.states\[0\], again at plant.parameters.x1"):
        loads_problem(CHAIN.format(f="x1").replace("[simulation]", "[plant.parameters]\nx1 = 1.0\n[simulation]"))


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + CHAIN.format(f="x1").encode())
    assert load_problem(path).plant.states[0].name == "x1"


@pytest.mark.parametrize("text, code", [("\uff581", "U+FF58"), ("\U0001d4651", "U+1D465"), ("x1\u00b2", "U+00B2")])
def test_look_alike_letters_are_refused_not_folded(text, code):
    """Python's parser NFKC-folds full-width and mathematical letters (x1 written as fullwidth x1 is x1)."""
    with pytest.raises(InputError, match=re.escape(code) + ".*plain ASCII"):
        loads_problem(CHAIN.format(f=text))


def _nested(depth: int) -> str:
    e = "x1"
    for _ in range(depth - 1):
        e = f"sin({e})"
    return e


def test_the_deepest_accepted_expression_derives_checks_and_simulates(tmp_path, capsys):
    """At the limit nothing hits Python's recursion limit (SymPy differentiates recursively)."""
    from ftcontrol.cli import main

    path = tmp_path / "deep.toml"
    path.write_text(CHAIN.format(f=_nested(MAX_EXPRESSION_DEPTH)) + 'disturbance = "0.1*sin(t)"\n')
    for argv in (["derive", str(path)], ["check", str(path)], ["simulate", str(path)]):
        assert main(argv) in (0, 1), capsys.readouterr().err
        assert "RecursionError" not in capsys.readouterr().err
    with pytest.raises(InputError, match=f"nested {MAX_EXPRESSION_DEPTH + 1} levels deep.*at most {MAX_EXPRESSION_DEPTH}"):
        loads_problem(CHAIN.format(f=_nested(MAX_EXPRESSION_DEPTH + 1)))


def _chain(n: int, f1: str) -> str:
    states = ", ".join(f'"x{i + 1}"' for i in range(n))
    f = ", ".join([f'"{f1}"'] + ['"0"'] * (n - 1))
    return f'[plant]\nstates = [{states}]\ninput = "u"\nf = [{f}]\n'


def test_derivation_work_is_bounded_by_depth_times_derivatives():
    """f_1 of a third-order chain is differentiated twice: depth 50 derives, 51 is refused naming the budget."""
    from symbolic.design.backstepping import derive_channels
    from symbolic.problem.plant import MAX_DEPTH_TIMES_DERIVATIVES

    limit = MAX_DEPTH_TIMES_DERIVATIVES // 2
    (law,) = derive_channels(loads_problem(_chain(3, _nested(limit))))
    assert law.u_star.free_symbols
    with pytest.raises(InputError, match=rf"plant.f\[0\]: is nested {limit + 1} levels deep .* 2 time\(s\)"):
        loads_problem(_chain(3, _nested(limit + 1)))
