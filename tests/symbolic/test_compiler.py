"""Compilation utilities: results equal the CasADi VM; files stay in a private directory."""
from __future__ import annotations

import os
import stat
import warnings

import casadi as ca
import numpy as np
import pytest

from symbolic.codegen import compiler
from symbolic.codegen.compiler import CompilerNotice, compile_function, find_compiler, jit_options, private_directory

needs_gcc = pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")


def _function(name: str = "law") -> ca.Function:
    x = ca.SX.sym("x", 3)
    t = ca.SX.sym("t")
    u = ca.sin(t) * x[0] ** 3 + ca.exp(-x[1] ** 2) / (1 + x[2] ** 2) + ca.if_else(x[0] > 0, ca.sqrt(ca.fabs(x[0])), -x[0])
    return ca.Function(name, [t, x], [u, ca.vertcat(u, 2 * u)], ["t", "x"], ["u", "v"])


@needs_gcc
def test_compiled_function_matches_vm_and_writes_nothing_in_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = _function()
    g = compile_function(f)
    assert g.name_in() == f.name_in() and g.name_out() == f.name_out()
    rng = np.random.default_rng(1)
    for _ in range(10):
        t, x = rng.uniform(-3, 3), rng.uniform(-2, 2, size=3)
        for a, b in zip(f(t, x), g(t, x)):
            np.testing.assert_allclose(np.array(b), np.array(a), rtol=1e-12, atol=1e-14)
    assert list(tmp_path.iterdir()) == []
    mode = stat.S_IMODE(os.stat(private_directory()).st_mode)
    assert mode & 0o077 == 0  # private: no group/other access


@needs_gcc
def test_identical_functions_are_compiled_once():
    compiler.clear_cache()
    compile_function(_function("same"))
    before = sorted(p.name for p in private_directory().glob("lib_*.so"))
    compile_function(_function("same"))
    after = sorted(p.name for p in private_directory().glob("lib_*.so"))
    assert before == after
    compile_function(_function("other"))  # a different name is different C
    assert len(list(private_directory().glob("lib_*.so"))) == len(after) + 1


@needs_gcc
def test_jit_options_compile_into_the_private_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = _function()
    opts = jit_options()
    assert opts["compiler"] == "shell" and opts["jit_options"]["directory"] == str(private_directory())
    ins = f.sx_in()
    g = ca.Function("law_jit", ins, f.call(ins), f.name_in(), f.name_out(), opts)
    t, x = 0.7, np.array([0.3, -1.2, 0.4])
    np.testing.assert_allclose(np.array(g(t, x)[0]), np.array(f(t, x)[0]), rtol=1e-12)
    assert list(tmp_path.iterdir()) == []


def test_falls_back_to_the_vm_with_a_notice(monkeypatch):
    monkeypatch.setattr(compiler, "find_compiler", lambda: None)
    monkeypatch.setitem(compiler._STATE, "noticed", False)
    f = _function()
    with pytest.warns(CompilerNotice, match="virtual machine"):
        g = compile_function(f)
    assert g is f
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert jit_options() == {}  # the notice is given once per process


@pytest.mark.parametrize("opt", ["-O2 -fplugin=evil.so", "-Ofast", "; rm -rf /"])
def test_only_fixed_optimisation_levels(opt):
    with pytest.raises(ValueError, match="not one of"):
        compile_function(_function(), opt=opt)
    with pytest.raises(ValueError, match="not one of"):
        jit_options(opt)
