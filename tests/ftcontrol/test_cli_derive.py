"""``ftcontrol derive`` end to end: summary, routes, --emit-c, bad input (exit 2)."""
from __future__ import annotations

import subprocess
import textwrap

import casadi as ca
import numpy as np
import pytest

from ftcontrol.cli import main
from symbolic.codegen.compiler import find_compiler

PROBLEM = textwrap.dedent(
    """\
    [plant]
    name = "example"
    states = ["x1", "x2", "x3"]
    input = "u"
    f = ["a*x1**2", "x1*x2 - sin(x1)", "-x3"]
    g = ["1", "1", "2 + sin(x2)"]
    [plant.parameters]
    a = 0.3
    [reference]
    y = "0.5*sin(t)"
    [controller]
    k1 = 5.0
    k2 = 3.0
    k3 = 4.0
    gamma1 = 0.6
    gamma2 = 1.4
    coupling = "standard"
    singularity = "patched"
    patch_width = 0.02
    """
)


@pytest.fixture
def problem(tmp_path):
    path = tmp_path / "example.toml"
    path.write_text(PROBLEM)
    return path


def test_help_explains_modes_routes_and_exit_codes(capsys):
    with pytest.raises(SystemExit) as info:
        main(["derive", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for word in ("patched", "raw", "filter", "--route", "--latex", "--emit-c", "exit codes", "u_star(t, x, dhat)"):
        assert word in out


def test_summary_names_channels_modes_and_gain_proofs(problem, capsys):
    assert main(["derive", str(problem)]) == 0
    out = capsys.readouterr().out
    assert "order n = 3" in out and "singularity = patched" in out and "route = sympy" in out
    assert "g[2] = sin(x2) + 2: nonzero" in out
    assert "u_star" in out


@pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")
@pytest.mark.parametrize("route", ["sympy", "ad"])
def test_emit_c_gives_the_contract_signature_and_the_routes_agree(problem, tmp_path, capsys, route):
    out_dir = tmp_path / f"c_{route}"
    assert main(["derive", str(problem), "--route", route, "--emit-c", str(out_dir)]) == 0
    lib = tmp_path / f"lib_{route}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-o", str(lib), str(out_dir / "u_star.c"), "-lm"], check=True)
    f = ca.external("u_star", str(lib))
    assert f.name_in() == ["t", "x", "dhat"] and f.name_out() == ["u"] and f.size_in(1) == (3, 1)
    # Both routes must emit the same law: compare against a fixed sympy-route build.
    if route == "ad":
        ref_dir = tmp_path / "c_ref"
        assert main(["derive", str(problem), "--route", "sympy", "--emit-c", str(ref_dir)]) == 0
        ref_lib = tmp_path / "lib_ref.so"
        subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(ref_lib), str(ref_dir / "u_star.c"), "-lm"], check=True)
        g = ca.external("u_star", str(ref_lib))
        rng = np.random.default_rng(4)
        for _ in range(10):
            t, x, d = rng.uniform(0, 3), rng.uniform(-1, 1, size=3), rng.uniform(-1, 1)
            assert float(f(t, x, d)) == pytest.approx(float(g(t, x, d)), rel=1e-10, abs=1e-10)


def test_bad_expression_exits_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(PROBLEM.replace('"-x3"', '"__import__(1)"'))
    assert main(["derive", str(bad), "--emit-c", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "plant.f[2]" in err and "bad.toml" in err
    assert not (tmp_path / "out").exists()


def test_non_strict_feedback_exits_2(tmp_path, capsys):
    bad = tmp_path / "nsf.toml"
    bad.write_text(PROBLEM.replace('"a*x1**2"', '"a*x2"'))
    assert main(["derive", str(bad)]) == 2
    assert "f[0]" in capsys.readouterr().err


def test_ad_route_refuses_filter_mode_with_exit_2(tmp_path, capsys):
    path = tmp_path / "filter.toml"
    path.write_text(PROBLEM.replace('singularity = "patched"', 'singularity = "filter"'))
    assert main(["derive", str(path), "--route", "ad"]) == 2
    assert "--route" in capsys.readouterr().err


def test_emit_c_into_a_file_exits_2(problem, tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("keep")
    assert main(["derive", str(problem), "--emit-c", str(blocker)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "keep"


@pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")
def test_multichannel_emit_c_maps_to_the_physical_input(tmp_path, capsys):
    """Built-in manipulator: u_star(t, x[4], dhat[2]) -> u[2] equals input_map(v)."""
    from symbolic.design.backstepping import derive_channels
    from symbolic.codegen.laws import expr_function, law_functions
    from symbolic.problem.file import load_problem

    assert main(["derive", "manipulator", "--emit-c", str(tmp_path)]) == 0
    lib = tmp_path / "lib.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(lib), str(tmp_path / "u_star.c"), "-lm"], check=True)
    f = ca.external("u_star", str(lib))
    assert f.size_in(1) == (4, 1) and f.size_in(2) == (2, 1) and f.size_out(0) == (2, 1)
    problem = load_problem("manipulator")
    plant = problem.plant
    laws = [law_functions(law) for law in derive_channels(problem)]
    phi = expr_function("phi", list(plant.input_map), {"t": [plant.time], "x": list(plant.states), "v": list(plant.channel_inputs)}, plant.parameters)
    rng = np.random.default_rng(2)
    t, x, d = 0.4, rng.uniform(-1, 1, size=4), rng.uniform(-1, 1, size=2)
    v = [float(law.u_star(t, x[list(idx)], d[j])) for j, (law, idx) in enumerate(zip(laws, plant.channel_state_index))]
    np.testing.assert_allclose(np.array(f(t, x, d)).ravel(), np.array(phi(t, x, v)).ravel(), rtol=1e-12)


def test_latex_prints_the_derivation(problem, capsys):
    import symbolic.design.latex  # noqa: F401  (an in-repo module: a broken import must fail, not skip)
    assert main(["derive", str(problem), "--latex"]) == 0
    assert "\\alpha" in capsys.readouterr().out
