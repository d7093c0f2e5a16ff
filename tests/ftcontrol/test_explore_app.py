"""The Panel page's wiring without a browser: widgets -> worker -> panes (no server session)."""
from __future__ import annotations

import time

import pytest

pytest.importorskip("panel")

from ftcontrol.explore.app import ExplorerApp  # noqa: E402


def final(app, timeout: float = 300.0) -> str:
    """Wait until the status line is final (not computing, compiling or the VM's provisional run)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert app.worker.wait_idle(timeout)
        if not any(f"data-state='{s}'" in app.status.object for s in ("computing", "compiling", "provisional")):
            return app.status.object
        time.sleep(0.05)
    raise AssertionError(app.status.object)


@pytest.fixture
def app():
    a = ExplorerApp("manipulator", delay=0.01)
    final(a)
    yield a
    a.worker.stop()


def test_a_runtime_gain_runs_the_compiled_loop_and_compiles_nothing(app):
    from ftcontrol.simulation.cache import COMPILE_COUNTS

    assert "data-engine='compiled'" in final(app)
    kernels = COMPILE_COUNTS["segment"]
    app.sliders["trigger.eta"].value = 0.37
    status = final(app)
    assert app.problem.trigger.eta == 0.37 and "data-engine='compiled'" in status
    assert f"data-compiles='{kernels}'" in status and COMPILE_COUNTS["segment"] == kernels


def test_a_compiled_in_gain_ends_on_its_own_compiled_loop(app):
    from ftcontrol.simulation.cache import COMPILE_COUNTS

    kernels = COMPILE_COUNTS["segment"]
    app.texts["controller.k2"].value = "3.17"  # compiled into the loop: one new kernel (built, or read from the disk cache)
    status = final(app)
    assert app.problem.controller.k2 == (3.17,) and "data-engine='compiled'" in status
    assert COMPILE_COUNTS["segment"] == kernels + 1


def test_one_initial_state_field_per_state(app):
    labels = [app.texts[f"simulation.x0[{i}]"].name for i in range(4)]
    assert labels == ["q1(0) [rad]", "q1d(0) [rad/s]", "q2(0) [rad]", "q2d(0) [rad/s]"]
    app.texts["simulation.x0[2]"].value = "abc"
    assert app.worker.wait_idle(60)
    assert app.errors["simulation.x0[2]"].object == "simulation.x0[2]: expected a number, got a string &#x27;abc&#x27;"
    app.texts["simulation.x0[2]"].value = "1.5"
    final(app)
    assert app.problem.simulation.x0 == (-1.5, 0.0, 1.5, 0.0) and app.errors["simulation.x0[2]"].object == ""
    app.load("examples/pendulum.toml")  # another plant: its own states
    final(app)
    assert sorted(k for k in app.texts if "x0" in k) == [f"simulation.x0[{i}]" for i in range(len(app.base.plant.states))]


def test_slider_text_and_result_follow_each_other(app):
    app.sliders["controller.k1"].value = 6.3
    assert app.texts["controller.k1"].value == "6.3"
    assert "data-state='ready'" in final(app)
    assert app.problem.controller.k1 == (6.3,)
    app.texts["controller.k2"].value = "2.5"
    assert app.sliders["controller.k2"].value == 2.5
    app.texts["controller.k2"].value = "[2, 2.5]"  # a list: the slider stays, the value is used
    assert app.worker.wait_idle(60) and app.problem.controller.k2 == (2.0, 2.5)


def test_a_bad_field_is_shown_and_the_last_good_problem_kept(app):
    good = app.problem
    app.texts["trigger.eta"].value = "-"
    assert app.worker.wait_idle(60)
    assert "trigger.eta: expected a number, got a string" in app.errors["trigger.eta"].object
    assert "data-state='invalid'" in app.status.object and app.problem is good
    app.texts["trigger.eta"].value = "0.3"
    assert app.worker.wait_idle(60) and app.errors["trigger.eta"].object == ""


def test_save_refuses_to_overwrite_and_the_command_follows(app, tmp_path):
    target = tmp_path / "x.toml"
    target.write_text("keep me")
    app.save_path.value = str(target)
    assert app.save() is None and target.read_text() == "keep me"
    assert "exists; tick" in app.save_message.object
    app.overwrite.value = True
    assert app.save() == str(target) and app.overwrite.value is False  # one overwrite per tick
    assert app.cli.value.startswith("ftcontrol check ")


def test_loading_a_bad_file_keeps_the_page(app):
    app.load("does/not/exist.toml")
    assert "cannot be read" in app.load_error.object and app.problem is not None
    app.load("examples/pendulum.toml")
    assert app.worker.wait_idle(120) and app.load_error.object == ""
    assert app.plots.channels == [ch.name for ch in app.base.plant.channels]


def test_monte_carlo_button_plots_settling_time_against_the_bound(app):
    import time

    app.mc_runs.value, app.mc_radius.value = 8, 0.3
    app.start_monte_carlo()
    assert app.mc_button.disabled
    end = time.monotonic() + 120
    while app.mc_button.disabled and time.monotonic() < end:
        time.sleep(0.2)
    assert "data-state='done'" in app.mc_message.object, app.mc_message.object
    assert app.mc_progress.value == 100
    d, s = app.mc_plot.source.data["d"], app.mc_plot.source.data["s"]
    assert 0 < len(d) <= 8 and all(0 <= x <= 0.3 + 1e-12 for x in d) and all(v > 0 for v in s)
    star = app.mc_plot.bounds["T_star"]
    assert star.visible and star.location == app.bounds["T_star"]


def test_falsify_button_finds_a_worst_case_that_replays(app):
    import dataclasses
    import time

    import numpy as np

    import ftcontrol

    app.mc_runs.value, app.mc_radius.value = 16, 0.3
    app.start_batch("falsify")
    end = time.monotonic() + 180
    while app.falsify_button.disabled and time.monotonic() < end:
        time.sleep(0.2)
    assert "data-kind='falsify'" in app.mc_message.object, app.mc_message.object
    n, worst = app.falsify_plot.source.data["n"], app.falsify_plot.source.data["s"]
    assert n[-1] == 16 and np.all(np.diff(worst) >= 0)  # the best-so-far never gets better
    kind, points = app.last_batch
    x0 = points["x0"]
    assert kind == "falsify" and points["settling_time"] == worst[-1]
    assert np.linalg.norm(np.subtract(x0, app.problem.simulation.x0)) <= 0.3 * (1 + 1e-6)
    replay = app.problem.replace(simulation=dataclasses.replace(app.problem.simulation, x0=tuple(x0)))
    settle = ftcontrol.simulate(replay, verify=False).metrics()["settling_time"]
    assert settle == pytest.approx(worst[-1], abs=1.5e-3)  # the replay settles at the same tick (VM here, C in falsify)


def test_a_provisional_vm_run_is_not_taken_as_the_compiled_loops_evidence(app, monkeypatch):
    # S2.run says "the compiled nominal loop ..."; a run on the VM (shown while the C loop
    # compiles) must not be that evidence: the verdict waits for the compiled run
    from ftcontrol.explore import evaluate

    real_run, real_check, seen = evaluate.run_view, evaluate.check_view, []

    def on_the_vm(problem, **kw):
        view = real_run(problem, **kw)
        view.engine = "vm"
        return view

    def spy(problem, result=None):
        view = real_check(problem, result)
        seen.append((result, view))
        return view

    monkeypatch.setattr(evaluate, "run_view", on_the_vm)
    monkeypatch.setattr(evaluate, "check_view", spy)
    app.sliders["trigger.eta"].value = 0.41
    final(app)
    result, view = seen[-1]
    assert result is None
    assert any(r["id"] == "S2.run" and r["status"] == "conditional" for r in view.rows)
