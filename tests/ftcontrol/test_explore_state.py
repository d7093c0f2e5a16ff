"""The explorer's logic without a browser: field texts -> problem, the CLI's messages, save, command."""
from __future__ import annotations

import dataclasses
import subprocess
import threading
import time

import numpy as np
import pytest

from ftcontrol.cli import main
from ftcontrol.explore import evaluate
from ftcontrol.explore.fields import FIELDS, format_value, parse_text, slider_value, trigger_kinds
from ftcontrol.explore.state import GENERAL, build, cli_command, initial_texts, save_problem, x0_fields
from ftcontrol.explore.worker import LatestWorker
from symbolic.errors import InputError
from symbolic.problem.file import dump_problem, load_problem, problem_to_raw

SECTIONS = ("controller", "observer", "trigger", "simulation")


@pytest.fixture(scope="module")
def manipulator():
    return load_problem("manipulator")


def _settings(problem):
    return {s: dataclasses.asdict(getattr(problem, s)) for s in SECTIONS}


def test_text_round_trip():
    for value in (5.0, 0.6, (5.0,), (1.0, 2.5), (-1.5, 0.0, 2.0, 0.0), "dynamic", 1e-3):
        text = format_value(value)
        back = parse_text(text)
        expected = list(value) if isinstance(value, tuple) and len(value) > 1 else (value[0] if isinstance(value, tuple) else value)
        assert back == expected, (value, text, back)
    assert parse_text("abc") == "abc" and parse_text("1e400") == float("inf")
    assert slider_value([4.0]) == 4.0 and slider_value([1, 2]) is None and slider_value("x") is None


def test_the_fields_of_a_problem_build_the_same_problem(manipulator):
    built = build(manipulator, initial_texts(manipulator))
    assert built.ok and built.errors == {}
    assert _settings(built.problem) == _settings(manipulator)
    assert set(trigger_kinds()) >= {"periodic", "static", "dynamic"}


def test_a_changed_field_changes_only_that_setting(manipulator):
    texts = dict(initial_texts(manipulator), **{"controller.k1": "[6, 7]", "trigger.kind": "static", "simulation.sample_time": "0.002"})
    p = build(manipulator, texts).problem
    assert p.controller.k1 == (6.0, 7.0) and p.trigger.kind == "static" and p.simulation.sample_time == 0.002
    assert p.controller.k2 == manipulator.controller.k2 and p.plant is manipulator.plant


# (field, what the user types, the same value as written in a problem file)
BAD = [
    ("controller.k1", "abc", '"abc"'),
    ("controller.k1", "[1, 2, 3]", "[1, 2, 3]"),
    ("controller.gamma1", "1e400", "1e400"),
    ("simulation.sample_time", "-0.001", "-0.001"),
    ("simulation.x0[1]", "abc", '[-1.5, "abc", 2, 0]'),
    ("simulation.x0[2]", "1e400", "[-1.5, 0, 1e400, 0]"),
    ("simulation.x0[3]", "[1]", "[-1.5, 0, 2, [1]]"),
    ("trigger.kind", '"dynamc"', '"dynamc"'),
    ("simulation.duration", "0.0001", "0.0001"),
]


@pytest.mark.parametrize("key, typed, literal", BAD)
def test_a_bad_value_gets_the_message_the_cli_prints(manipulator, tmp_path, capsys, key, typed, literal):
    built = build(manipulator, dict(initial_texts(manipulator), **{key: typed}))
    assert built.problem is None and set(built.errors) == {key}
    section, name = key.split("[")[0].split(".")  # an x0[i] field: the file holds the whole list
    raw = problem_to_raw(manipulator)
    del raw[section][name]
    text = dump_problem(raw).replace(f"\n[{section}]\n", f"\n[{section}]\n{name} = {literal}\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert built.errors[key] in err, (built.errors[key], err)


def test_every_bad_field_is_reported_at_once(manipulator):
    texts = dict(initial_texts(manipulator), **{"controller.k1": "x", "observer.l1": "[]", "trigger.eta": "true",
                                                "simulation.x0[1]": "", "simulation.x0[3]": "nan"})
    built = build(manipulator, texts)
    assert set(built.errors) == {"controller.k1", "observer.l1", "trigger.eta", "simulation.x0[1]", "simulation.x0[3]"}
    assert built.errors["trigger.eta"] == "trigger.eta: expected a number, got a boolean (true)"
    assert built.errors["simulation.x0[3]"].startswith("simulation.x0[3]: ") and "finite" in built.errors["simulation.x0[3]"]
    empty = build(manipulator, dict(initial_texts(manipulator), **{"controller.k2": " "}))
    assert "controller.k2" in empty.errors and GENERAL not in empty.errors


def test_save_never_overwrites_silently(manipulator, tmp_path):
    p = build(manipulator, dict(initial_texts(manipulator), **{"controller.k3": "4.5"})).problem
    path = tmp_path / "mine.toml"
    assert save_problem(p, path) == path
    assert _settings(load_problem(path)) == _settings(p)
    before = path.read_bytes()
    q = build(manipulator, initial_texts(manipulator)).problem
    with pytest.raises(InputError, match="exists; tick 'overwrite'"):
        save_problem(q, path)
    assert path.read_bytes() == before
    save_problem(q, path, overwrite=True)
    assert load_problem(path).controller.k3 == manipulator.controller.k3
    for bad, words in ((tmp_path / "x.txt", "not a .toml"), (tmp_path / "no" / "x.toml", "does not exist"), ("", "give a file name")):
        with pytest.raises(InputError, match=words):
            save_problem(q, bad)


def test_the_cli_command_reproduces_the_screen(manipulator, tmp_path):
    assert cli_command(manipulator, "manipulator") == "ftcontrol check manipulator\nftcontrol simulate manipulator --plot\n"
    p = build(manipulator, dict(initial_texts(manipulator), **{"trigger.eta": "0.2", "simulation.x0": "[1, 0, 0.5, 0]"})).problem
    command = cli_command(p, "manipulator", "my run.toml")
    assert command.endswith("ftcontrol check 'my run.toml'\nftcontrol simulate 'my run.toml' --plot\n")
    script = command.split("\nftcontrol check")[0]
    subprocess.run(["bash", "-c", script], cwd=tmp_path, check=True)
    assert _settings(load_problem(tmp_path / "my run.toml")) == _settings(p)
    save_problem(p, tmp_path / "saved.toml")
    assert cli_command(p, str(tmp_path / "saved.toml")).startswith("ftcontrol check ")


def test_worker_computes_only_the_newest_value_and_publishes_it_last():
    seen, published, lock = [], [], threading.Lock()

    def compute(v):
        seen.append(v)
        time.sleep(0.02)
        if v == "boom":
            raise ValueError("bad")
        return v * 2

    def publish(generation, result):
        with lock:
            published.append((generation, result))

    w = LatestWorker(compute, publish, delay=0.05)
    try:
        for v in range(50):
            w.submit(v)
        assert w.wait_idle(10)
        assert published[-1] == (50, 98) and len(seen) < 10
        w.submit("boom")
        assert w.wait_idle(10) and isinstance(published[-1][1], ValueError)
    finally:
        w.stop()


def test_the_verdict_is_the_reports_and_judges_the_run_on_screen(manipulator):
    run = evaluate.run_view(manipulator)
    with_run = evaluate.check_view(manipulator, run.result)
    import ftcontrol
    from ftcontrol.loop_evidence import loop_evidence

    cli = ftcontrol.check(manipulator, sampled=loop_evidence(manipulator))  # what `ftcontrol check` judges
    assert with_run.verdict == cli.verdict in ("certified", "conditional", "failed")
    assert [r["id"] for r in with_run.rows] == [f.id for f in cli.findings if f.blocking or f.status in ("fail", "unknown", "conditional")]


def test_check_view_lists_the_failing_rows(manipulator):
    p = build(manipulator, dict(initial_texts(manipulator), **{"controller.gamma1": "1.2"})).problem
    view = evaluate.check_view(p)
    assert view.verdict == "failed"
    assert view.rows and view.rows[0]["id"].startswith("C1") and view.rows[0]["status"] == "fail"
    ok = evaluate.check_view(manipulator)
    assert ok.verdict != "failed" and ok.bounds["T_star"] < ok.bounds["T_L1"]


def test_plot_series_against_the_reference_and_the_limit(manipulator):
    p = build(manipulator, dict(initial_texts(manipulator), **{"simulation.duration": "2"})).problem
    view = evaluate.run_view(p)
    s = view.series
    assert view.status == "ok" and len(s["t"]) <= evaluate.PLOT_POINTS
    # the references of the manipulator are sin(t) and cos(t): y_ref = y - e1 must be them
    np.testing.assert_allclose(s["y_ref"][0], np.sin(s["t"]), atol=1e-9)
    np.testing.assert_allclose(s["y_ref"][1], np.cos(s["t"]), atol=1e-9)
    assert s["limit"] == [30.0, 30.0] and max(np.abs(u).max() for u in s["u"]) <= 30.0 + 1e-9
    assert all(np.all(np.diff(ev) > 0) for ev in s["events"])
    assert f"<tr><td>settling_time</td><td>{view.metrics['settling_time']:.6g}</td></tr>" in evaluate.metrics_html(view.metrics)


def test_latex_has_one_line_per_quantity(manipulator):
    lines = evaluate.law_latex(manipulator)
    assert all(line.startswith("$") and line.endswith("$") for line in lines)
    assert sum("u^{*}" in line for line in lines) == manipulator.n_channels


def test_every_exposed_field_is_a_settings_field(manipulator):
    for f in FIELDS:
        assert hasattr(getattr(manipulator, f.section), f.name), f.key
        if f.has_slider:
            assert f.low < f.high and f.step > 0


def test_one_initial_state_field_per_state_named_with_its_unit(manipulator, tmp_path):
    fields = x0_fields(manipulator)
    assert [f.label for f in fields] == ["q1(0) [rad]", "q1d(0) [rad/s]", "q2(0) [rad]", "q2d(0) [rad/s]"]
    texts = initial_texts(manipulator)
    assert [float(texts[f.key]) for f in fields] == list(manipulator.simulation.x0)
    p = build(manipulator, dict(texts, **{"simulation.x0[0]": "-1", "simulation.x0[3]": "0.25"})).problem
    assert p.simulation.x0 == (-1.0, 0.0, 2.0, 0.25)  # the other states keep theirs
    path = save_problem(p, tmp_path / "x0.toml")
    assert load_problem(path).simulation.x0 == (-1.0, 0.0, 2.0, 0.25)


def test_a_new_structure_runs_on_the_vm_until_its_compiled_loop_is_ready(manipulator):
    from ftcontrol.explore.compiles import COMPILES
    from ftcontrol.simulation.cache import COMPILE_COUNTS

    texts = dict(initial_texts(manipulator), **{"controller.k3": "4.37", "simulation.duration": "3"})  # a loop new to this process
    p = build(manipulator, texts).problem
    vm = evaluate.run_view(p, wait=0)
    assert vm.engine == "vm" and vm.compiling is not None
    assert vm.compiling.result(timeout=600) is True
    compiled = evaluate.run_view(p, wait=0)
    assert compiled.engine == "compiled" and compiled.compiling is None
    # the same loop on two engines (scalar libm on the VM, glibc's vector math in C): the same run up to rounding
    np.testing.assert_allclose(compiled.series["e1"][0], vm.series["e1"][0], rtol=0, atol=1e-6)
    assert compiled.settling_time == pytest.approx(vm.settling_time, abs=2e-3)
    kernels, started = COMPILE_COUNTS["segment"], COMPILES.started
    tuned = build(manipulator, dict(texts, **{"trigger.eta": "0.31", "observer.l2": "7", "simulation.x0[0]": "-1"})).problem
    again = evaluate.run_view(tuned, wait=0)  # runtime gains and the initial state: the same compiled loop
    assert again.engine == "compiled" and COMPILE_COUNTS["segment"] == kernels and COMPILES.started == started
    assert again.series["y"][0][0] == -1.0 and not np.array_equal(again.series["e1"][0], compiled.series["e1"][0])


def test_background_compiles_build_the_newest_request_and_cancel_the_overtaken():
    from ftcontrol.explore.compiles import BackgroundCompiles

    release, built = threading.Event(), []

    class Fake:  # an engine whose kernel() we control
        def __init__(self, name, block=False):
            self.name, self.block = name, block

        def kernel(self):
            if self.block:
                release.wait(10)
            if self.name == "bad":
                raise RuntimeError("gcc failed")
            built.append(self.name)

    compiles = BackgroundCompiles(size=2)
    first = compiles.future("a", Fake("a", block=True))
    while not first.running():
        time.sleep(0.01)
    overtaken = compiles.future("b", Fake("b"))
    newest = compiles.future("c", Fake("c"))
    assert overtaken.cancelled() and compiles.future("c", Fake("never")) is newest  # one compile per key
    release.set()
    assert first.result(10) is True and newest.result(10) is True and built == ["a", "c"]
    failed = compiles.future("bad", Fake("bad"))
    with pytest.raises(RuntimeError, match="gcc failed"):
        failed.result(10)
    compiles.future("d", Fake("d")).result(10)
    assert len(compiles._futures) <= 2 and compiles.started == 4  # finished entries beyond the size are dropped
