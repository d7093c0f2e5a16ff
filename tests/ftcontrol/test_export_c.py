"""``ftcontrol export``: the exported C controller in an independent C closed loop reproduces ``simulate``.

Each problem is exported once per (precision, reference) and compiled once with the
hand-written RK4 loop of `c_closed_loop` (module-scoped fixtures). The checks:

* double: states within 1e-9 (relative, per tick) of ``simulate`` until the first
  tick whose trigger decision differs, events within 0.5 %, RMS of ``e_1`` within
  1 %; on the shipped problems no decision differs at all;
* float: events within 5 % and RMS within 1 % of double;
* ``--reference input`` with ``ref`` from the derived reference Functions;
* gcc ``-std=c99 -O2 -Wall -Wextra -Werror -pedantic``; every global symbol carries
  the prefix, nothing lives in writable data; two prefixes link into one program;
* the Python loader and the fault codes.
"""
from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from symbolic.codegen.compiler import find_compiler

pytestmark = pytest.mark.skipif(find_compiler() is None or find_compiler().endswith("/cc"), reason="needs gcc")

ROOT = Path(__file__).resolve().parents[2]
#: The three problems of the float and reference checks: a chain with state-dependent gains, the
#: manipulator (saturation active), the quadrotor (thrust-tilt saturation); all use the dynamic trigger.
PROBLEMS = {"chain4": str(ROOT / "examples" / "chain4.toml"), "manipulator": "manipulator", "quadrotor": "quadrotor"}
#: Further trigger rules and controller states, reproduced in double: the integral trigger with a dwell
#: and vector scope; the fixed-time trigger; the static trigger with saturation and a non-unit input
#: gain (delay removed: the network is not exported); command-filter states (singularity = "filter").
VARIANTS = {
    "arm_dwell_vector": ("manipulator", {"trigger.kind": "integral", "trigger.dwell": 0.005, "trigger.scope": "vector"}),
    "chain4_fixed_time": (str(ROOT / "examples" / "chain4.toml"), {"trigger.kind": "fixed_time", "trigger.mu1": 0.5, "trigger.mu2": 0.5}),
    "pendulum_static": (str(ROOT / "examples" / "pendulum.toml"), {"delay": 0.0, "saturation": (8.0,)}),
    "example_filter": (str(ROOT / "examples" / "example.toml"), {"controller.singularity": "filter"}),
}
PREFIX = {"chain4": "chain", "manipulator": "arm", "quadrotor": "quad", "arm_dwell_vector": "armdv", "chain4_fixed_time": "chft",
          "pendulum_static": "pend", "example_filter": "exf"}
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    from symbolic.problem.file import load_problem

    from ftcontrol.export import export_c
    from ftcontrol.simulation import apply_overrides, simulate

    root = tmp_path_factory.mktemp("export")
    cache: dict = {}

    def problem(key):
        if ("problem", key) not in cache:
            if key in VARIANTS:
                source, overrides = VARIANTS[key]
                cache[("problem", key)] = apply_overrides(load_problem(source), overrides)[0]
            else:
                cache[("problem", key)] = load_problem(PROBLEMS[key])
        return cache[("problem", key)]

    def reference_run(key):
        if ("sim", key) not in cache:
            # the exported C calls scalar libm: its reference is simulate() with the same arithmetic
            cache[("sim", key)] = simulate(problem(key), verify=False, vector_math="exact")
        return cache[("sim", key)]

    def exported(key, precision="double", reference="compiled"):
        k = ("dir", key, precision, reference)
        if k not in cache:
            prefix = PREFIX[key] + ("f" if precision == "float" else "") + ("r" if reference == "input" else "")
            out = root / prefix
            export_c(problem(key), out, prefix, precision, reference)
            cache[k] = (out, prefix)
        return cache[k]

    def c_run(key, precision="double", reference="compiled"):
        k = ("run", key, precision, reference)
        if k not in cache:
            from c_closed_loop import build_harness

            out, prefix = exported(key, precision, reference)
            loop = build_harness(problem(key), out, prefix, out / "harness", reference == "input")
            nz = int(re.search(rf"#define {prefix}_NZ (\d+)", (out / f"{prefix}.h").read_text()).group(1))
            cache[k] = loop.run(problem(key).simulation.samples, nz)
        return cache[k]

    return {"problem": problem, "sim": reference_run, "exported": exported, "run": c_run}


def agreement(problem, result, run) -> dict:
    """Compare a C run with a `SimulationResult`: first differing decision, errors, events, RMS."""
    ev_sim = result.events.any(axis=0)
    ev_c = run["code"] == 1
    n = min(ev_sim.size, ev_c.size)
    differ = np.flatnonzero(ev_sim[:n] != ev_c[:n])
    first = int(differ[0]) if differ.size else n
    xs, xc = result.states[:, :first], run["x"][:, :first]
    scale = np.maximum(np.max(np.abs(xs), axis=0), 1e-300)
    rel = float(np.max(np.max(np.abs(xc - xs), axis=0) / scale)) if first else 0.0
    first_states = [idx[0] for idx in problem.plant.channel_state_index]
    y_r = result.states[first_states] - result.e1  # the reference on the grid
    e1_c = run["x"][first_states] - y_r[:, : run["x"].shape[1]]
    rms_c = np.sqrt(np.mean(e1_c**2, axis=1))
    rms_s = np.sqrt(np.mean(result.e1**2, axis=1))
    return {"first": first, "time": first * result.sample_time, "rel": rel, "events": (int(ev_c.sum()), int(ev_sim.sum())),
            "rms": (rms_c, rms_s), "faults": int(np.count_nonzero(run["code"] < 0))}


@pytest.mark.parametrize("key", [*PROBLEMS, *VARIANTS])
def test_c_closed_loop_reproduces_simulate(store, key):
    problem, result, run = store["problem"](key), store["sim"](key), store["run"](key)
    assert result.status == "ok" and run["x"].shape[1] == problem.simulation.samples
    a = agreement(problem, result, run)
    where = f"first differing trigger decision at tick {a['first']} (t = {a['time']:.4g} s)"
    assert a["faults"] == 0
    assert a["rel"] <= 1e-9, f"{key}: states differ by {a['rel']:.3g} relative before the {where}"
    if a["first"] < problem.simulation.samples:
        # Only a floating-point tie may flip a decision: the states agreed to 1e-9 until then.
        print(f"{key}: {where}")
    ev_c, ev_s = a["events"]
    assert abs(ev_c - ev_s) <= 0.005 * ev_s, f"{key}: {ev_c} events in C, {ev_s} in simulate ({where})"
    np.testing.assert_allclose(a["rms"][0], a["rms"][1], rtol=0.01, err_msg=f"{key}: RMS of e1 ({where})")
    # The commands too (the trigger, hold and saturation are in the exported tick).
    first = a["first"]
    np.testing.assert_allclose(run["u"][:, :first], result.inputs[:, :first], rtol=1e-9, atol=1e-9 * np.abs(result.inputs).max())


@pytest.mark.parametrize("key", list(PROBLEMS))
def test_c_closed_loop_matches_default_simulate_in_events_and_rms(store, key):
    """Against ``simulate`` as it runs by default (glibc's vector libm, a few ulp from scalar libm)."""
    problem, run = store["problem"](key), store["run"](key)
    from ftcontrol.simulation import simulate

    a = agreement(problem, simulate(problem, verify=False), run)
    ev_c, ev_s = a["events"]
    assert abs(ev_c - ev_s) <= 0.005 * ev_s
    np.testing.assert_allclose(a["rms"][0], a["rms"][1], rtol=0.01)


def test_the_runs_exercise_saturation_and_the_dynamic_trigger(store):
    """The comparison above would be weak if the saturation never acted or the trigger always fired."""
    arm, quad = store["sim"]("manipulator"), store["sim"]("quadrotor")
    assert np.any(np.isclose(np.abs(arm.inputs), 30.0, rtol=0, atol=1e-12))  # |tau| <= 30 N m active
    assert np.any(np.isclose(np.linalg.norm(quad.inputs, axis=0), 35.0, rtol=0, atol=1e-9))  # thrust <= 35 N active
    for key in PROBLEMS:
        p, r = store["problem"](key), store["sim"](key)
        assert p.trigger.kind == "dynamic"
        assert 0 < r.events.any(axis=0).sum() < 0.5 * p.simulation.samples
    pend = store["sim"]("pendulum_static")
    assert np.any(np.isclose(np.abs(pend.inputs), 8.0, rtol=0, atol=1e-12))  # |tau| <= 8 (tightened) active
    gaps = np.diff(np.flatnonzero(store["sim"]("arm_dwell_vector").events.any(axis=0)))
    assert gaps.min() >= 5  # the dwell of 5 ticks acts


@pytest.mark.parametrize("key", list(PROBLEMS))
def test_float_variant_tracks_double(store, key):
    problem = store["problem"](key)
    double, single = store["run"](key), store["run"](key, "float")
    result = store["sim"](key)
    a = agreement(problem, result, single)
    assert a["faults"] == 0 and single["x"].shape[1] == problem.simulation.samples
    ev_f, ev_d = int(np.count_nonzero(single["code"] == 1)), int(np.count_nonzero(double["code"] == 1))
    print(f"{key}: float {ev_f} events vs double {ev_d}; RMS e1 float {a['rms'][0]} vs {a['rms'][1]}; "
          f"first differing decision at t = {a['time']:.4g} s")
    assert abs(ev_f - ev_d) <= 0.05 * ev_d
    np.testing.assert_allclose(a["rms"][0], a["rms"][1], rtol=0.01)
    # Single precision really is single: the trajectories are not bit-identical to double.
    assert np.max(np.abs(single["x"] - double["x"])) > 0


def test_reference_input_reproduces_simulate(store):
    """--reference input: y_r and its derivatives per channel from ref give the same loop."""
    problem, result, run = store["problem"]("manipulator"), store["sim"]("manipulator"), store["run"]("manipulator", "double", "input")
    out, prefix = store["exported"]("manipulator", "double", "input")
    assert f"#define {prefix}_NREF 6 " in (out / f"{prefix}.h").read_text()  # 2 channels x (y_r, y_r', y_r'')
    a = agreement(problem, result, run)
    assert a["rel"] <= 1e-9 and abs(a["events"][0] - a["events"][1]) <= 0.005 * a["events"][1]
    np.testing.assert_allclose(a["rms"][0], a["rms"][1], rtol=0.01)


def _compile(args, cwd):
    proc = subprocess.run(["gcc", *args], cwd=cwd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc


@pytest.mark.parametrize("precision", ["double", "float"])
def test_sources_compile_strictly_with_prefixed_symbols_and_no_writable_data(store, precision, tmp_path):
    out, prefix = store["exported"]("manipulator", precision)
    main = tmp_path / "main.c"
    main.write_text(f'#include "{prefix}.h"\nint main(void) {{ {prefix}_state s; {prefix}_real x[{prefix}_NX] = {{0}}, '
                    f'u[{prefix}_NU]; {prefix}_init(&s, x); return {prefix}_step(&s, 0, x, 0, u) == 1 ? 0 : 1; }}\n')
    objects = []
    for src in (out / f"{prefix}.c", out / f"{prefix}_tick.c", main):
        obj = tmp_path / (src.stem + ".o")
        _compile([*STRICT, "-I", str(out), "-c", str(src), "-o", str(obj)], tmp_path)
        objects.append(obj)
    _compile([*map(str, objects), "-o", str(tmp_path / "main"), "-lm"], tmp_path)
    assert subprocess.run([str(tmp_path / "main")]).returncode == 0
    for obj in objects[:2]:
        table = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
        defined = [line.split() for line in table if len(line.split()) == 3]
        exported = [name for _, kind, name in defined if kind.isupper() and kind not in "U"]
        assert exported and all(name.startswith(prefix + "_") for name in exported), exported
        writable = [name for _, kind, name in defined if kind in "DdBbCGgSs"]  # data, bss, common, small data
        assert not writable, f"mutable globals in {obj.name}: {writable}"


def test_two_prefixes_link_into_one_program(store, tmp_path):
    """A double chain controller and a float manipulator controller in one translation unit and one binary."""
    from ftcontrol.export import load

    (a, pa), (b, pb) = store["exported"]("chain4"), store["exported"]("manipulator", "float")
    main = tmp_path / "two.c"
    main.write_text(
        "#include <stdio.h>\n"
        f'#include "{pa}.h"\n#include "{pb}.h"\n'
        "int main(void) {\n"
        f"    {pa}_state sa; {pb}_state sb;\n"
        f"    {pa}_real xa[{pa}_NX] = {{0.5, 0.0, -0.2, 0.1}}, ua[{pa}_NU];\n"
        f"    {pb}_real xb[{pb}_NX] = {{-1.5f, 0.0f, 2.0f, 0.0f}}, ub[{pb}_NU];\n"
        f"    int ca, cb;\n    {pa}_init(&sa, xa); {pb}_init(&sb, xb);\n"
        f"    ca = {pa}_step(&sa, 0, xa, NULL, ua); cb = {pb}_step(&sb, 0, xb, NULL, ub);\n"
        f'    printf("%d %d %.17g %.9g %.9g\\n", ca, cb, ua[0], (double)ub[0], (double)ub[1]);\n'
        "    return 0;\n}\n")
    sources = [main, a / f"{pa}.c", a / f"{pa}_tick.c", b / f"{pb}.c", b / f"{pb}_tick.c"]
    _compile([*STRICT, "-I", str(a), "-I", str(b), *map(str, sources), "-o", str(tmp_path / "two"), "-lm"], tmp_path)
    fields = subprocess.run([str(tmp_path / "two")], capture_output=True, text=True, check=True).stdout.split()
    assert fields[:2] == ["1", "1"]  # the first tick always transmits
    ctl_a, ctl_b = load(a), load(b)
    ctl_a.init([0.5, 0.0, -0.2, 0.1]); ctl_b.init([-1.5, 0.0, 2.0, 0.0])
    _, u_a = ctl_a.step(0.0, [0.5, 0.0, -0.2, 0.1])
    _, u_b = ctl_b.step(0.0, [-1.5, 0.0, 2.0, 0.0])
    assert float(fields[2]) == u_a[0]
    np.testing.assert_allclose([float(fields[3]), float(fields[4])], u_b, rtol=1e-6)


def test_loader_replays_the_simulated_commands(store):
    """Fed the simulated states, the loaded controller returns the simulated commands, events and estimates."""
    from ftcontrol.export import load

    problem, result = store["problem"]("manipulator"), store["sim"]("manipulator")
    out, prefix = store["exported"]("manipulator")
    ctl = load(out)
    assert (ctl.prefix, ctl.precision, ctl.nx, ctl.nu, ctl.nref) == (prefix, "double", 4, 2, 0)
    assert ctl.sample_time == problem.simulation.sample_time
    ctl.init(result.states[:, 0])
    for j in range(400):
        dhat = ctl.block("dhat")
        code, u = ctl.step(result.time[j], result.states[:, j])
        assert code == int(result.events[:, j].any())
        np.testing.assert_allclose(u, result.inputs[:, j], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(dhat, result.dhat[:, j], rtol=1e-12, atol=1e-12)


def test_fault_codes_keep_the_last_finite_command_and_the_state(store):
    from ftcontrol.export import load

    out, _ = store["exported"]("manipulator", "double", "input")
    ctl = load(out)
    x0 = [-1.5, 0.0, 2.0, 0.0]
    ref = [0.0, 1.0, 0.0, 1.0, 0.0, -1.0]  # sin and cos at t = 0 with their derivatives
    ctl.init(x0)
    code, u_ok = ctl.step(0.0, x0, ref)
    assert code == 1 and np.all(np.isfinite(u_ok))
    z = ctl.z
    for bad_x, bad_ref, t in (([np.nan, 0, 2, 0], ref, 0.001), (x0, [np.inf] + ref[1:], 0.001), (x0, None, 0.001), (x0, ref, np.nan)):
        code, u = ctl.step(t, bad_x, bad_ref)
        assert code == -1
        np.testing.assert_array_equal(u, u_ok)
        np.testing.assert_array_equal(ctl.z, z)
    code, _ = ctl.step(0.001, x0, ref)
    assert code in (0, 1)


def test_header_documents_the_contract_units_gains_and_hash(store):
    from ftcontrol.simulation import problem_hash

    problem = store["problem"]("manipulator")
    out, P = store["exported"]("manipulator")
    text = (out / f"{P}.h").read_text()
    for line in (f"typedef double {P}_real;", f"#define {P}_NX 4", f"#define {P}_NU 2", f"#define {P}_NREF 0",
                 f"#define {P}_SAMPLE_TIME 0.001", f"}} {P}_state;", f"void {P}_init({P}_state *s, const {P}_real *x0);",
                 f"int {P}_step({P}_state *s, {P}_real t, const {P}_real *x, const {P}_real *ref, {P}_real *u);"):
        assert line in text
    for phrase in ("/* float with --precision float */", "/* measured states, in the problem's order */", "/* physical inputs */",
                   "/* reference values per call (0 with --reference compiled) */", f"/* seconds; call {P}_step once per sample */",
                   "/* complete, so callers can allocate it statically */", "leaving u at its last finite value",
                   "Network delay", "x[0] = q1 [rad]", "u[1] = tau2 [N m]", problem_hash(problem), "k1 = (5.0)", "l1 = 8.0, l2 = 5.0, l3 = 10.0, l4 = 6.0",
                   "eta = 0.3", "limit = 30.0"):
        assert phrase in text, phrase
    float_text = (store["exported"]("manipulator", "float")[0] / "armf.h").read_text()
    assert "typedef float armf_real;" in float_text


def test_start_state_is_the_simulators_initial_state():
    """NAME_init's z0 equals the controller blocks of the engine's initial state, for a state-dependent xi."""
    from symbolic.problem.file import load_problem

    from ftcontrol.export.tick import build_exported_tick
    from ftcontrol.simulation import build_loop
    from ftcontrol.simulation.layout import StateLayout
    from ftcontrol.simulation.runner import initial_state

    problem = load_problem(PROBLEMS["chain4"])
    model = build_loop(problem, "proposed")
    exported = build_exported_tick(problem, model)
    x0 = [0.3, -0.7, 0.2, 0.9]
    engine = StateLayout.of(model).split(initial_state(model, x0))
    z0 = np.asarray(exported.start(x0)).ravel()
    k = 0
    for name, n in exported.blocks:
        np.testing.assert_array_equal(z0[k : k + n], engine[name], err_msg=name)
        k += n
    assert z0[0] == 0.9  # xi = x_n(0)


def _docs_rows() -> dict:
    """The fidelity table of docs/how-to/export-c.md: (problem, precision) -> its cells."""
    text = (ROOT / "docs" / "how-to" / "export-c.md").read_text(encoding="utf-8")
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[1] in ("double", "float"):
            rows[(cells[0].split(" (")[0], cells[1])] = cells[2:]
    return rows


def _same_as_printed(value: float, printed: str) -> bool:
    """``value`` rounds to the number the page prints; at rounding level (<= 1e-12) the page gives its order."""
    token = printed.split(" ")[0]
    shown = float(token)
    if shown <= 1e-12:
        return value <= 10 * shown
    digits = len(token.split("e")[0].replace(".", "").lstrip("0"))
    return math.isclose(float(f"{value:.{digits}g}"), shown, rel_tol=1e-9)


def test_docs_fidelity_table_is_this_run(store):
    """Every cell of the docs' C-vs-simulate table is what this test's closed loops give (issue 15)."""
    rows = _docs_rows()
    assert len(rows) == 6
    counts, rms_float = [], []
    for (key, precision), (first, rel, events, rms) in rows.items():
        problem, result = store["problem"](key), store["sim"](key)
        a = agreement(problem, result, store["run"](key, precision))
        where = f"docs/how-to/export-c.md row {key} {precision}"
        if first == "none":
            assert a["first"] == problem.simulation.samples, where
        else:
            assert f"{a['time']:.4g}" == first.removeprefix("t = ").removesuffix(" s"), (where, a["time"])
        # Over the whole run (for float, past the first differing decision too).
        xs, xc = result.states, store["run"](key, precision)["x"]
        whole = float(np.max(np.max(np.abs(xc - xs), axis=0) / np.maximum(np.max(np.abs(xs), axis=0), 1e-300)))
        assert _same_as_printed(whole, rel), (where, whole, rel)
        assert events == f"{a['events'][0]} / {a['events'][1]}", (where, a["events"])
        diff = float(np.max(np.abs(a["rms"][0] - a["rms"][1]) / a["rms"][1]))
        assert _same_as_printed(diff, rms), (where, diff, rms)
        if precision == "float":
            counts.append(abs(a["events"][0] - a["events"][1]) / a["events"][1])
            rms_float.append(diff)
    text = " ".join((ROOT / "docs" / "how-to" / "export-c.md").read_text(encoding="utf-8").split())
    count_pct = re.search(r"event sequences differ \(up to ([0-9.]+) % in count\)", text).group(1)
    rms_pct = re.search(r"agrees with double to within ([0-9.]+) %", text).group(1)
    assert _same_as_printed(100 * max(counts), count_pct) and _same_as_printed(100 * max(rms_float), rms_pct), (counts, rms_float)


def test_docs_variant_event_counts_are_this_run(store):
    """The event counts of the four further loops the docs name (identical in C and simulate)."""
    text = " ".join((ROOT / "docs" / "how-to" / "export-c.md").read_text(encoding="utf-8").split())
    for key, phrase in (("arm_dwell_vector", r"`scope = \"vector\"` \((\d+) events\)"), ("chain4_fixed_time", r"fixed-time trigger \((\d+) events\)"),
                        ("pendulum_static", r"acts \((\d+) events\)"), ("example_filter", r"command-filter mode \((\d+) events\)")):
        a = agreement(store["problem"](key), store["sim"](key), store["run"](key))
        assert a["events"][0] == a["events"][1] == int(re.search(phrase, text).group(1)), (key, a["events"])


def test_docs_default_arithmetic_paragraph_is_this_run(store):
    """The docs' paragraph on C against ``simulate`` with its default (libmvec) arithmetic, all seven loops.

    The states are compared up to the first differing trigger decision (after it, the two runs are different runs).
    """
    from ftcontrol.simulation import simulate

    text = " ".join((ROOT / "docs" / "how-to" / "export-c.md").read_text(encoding="utf-8").split())
    m = re.search(r"the seven loops give the same event counts and RMS of \$e_1\$ within ([0-9.e-]+) \(relative\); "
                  r"the states differ by up to ([0-9.e-]+) \(relative, before a loop's first different trigger decision; "
                  r"([0-9.e-]+) on the manipulator\)", text)
    firsts = dict(re.findall(r"(quadrotor|chain4 with the fixed-time trigger) at \$t = ([0-9.]+)\$ s", text))
    rms_bound, state_max, state_arm = float(m.group(1)), m.group(2), m.group(3)
    rels, decisions = {}, {}
    for key in [*PROBLEMS, *VARIANTS]:
        problem, run = store["problem"](key), store["run"](key)
        result = simulate(problem, verify=False)
        a = agreement(problem, result, run)
        assert a["events"][0] == a["events"][1], key
        assert float(np.max(np.abs(a["rms"][0] - a["rms"][1]) / a["rms"][1])) <= rms_bound, key
        rels[key] = a["rel"]  # up to the first differing decision
        if a["first"] < problem.simulation.samples:
            decisions[key] = f"{a['time']:.4g}"
    assert _same_as_printed(max(rels.values()), state_max) and _same_as_printed(rels["manipulator"], state_arm), rels
    assert decisions == {"quadrotor": firsts["quadrotor"], "chain4_fixed_time": firsts["chain4 with the fixed-time trigger"]}, decisions
