"""Qualitative facts of the reproduction (quick settings), and the honesty of report.md."""
from __future__ import annotations

import json
import re

import pytest

from ftcontrol.reproduction.artefacts import fmt
from ftcontrol.reproduction.manipulator import RUNS, manipulator, ours_values
from ftcontrol.reproduction.montecarlo import monte_carlo
from ftcontrol.reproduction.paper_values import values_for


@pytest.fixture(scope="module")
def figure_checks():
    """Every figure an experiment saves, checked by `figures.figure_problems` before it is written."""
    from ftcontrol.reproduction import artefacts, figures

    found = {}
    original = artefacts.Artefacts.figure

    def checked(self, fig, stem):
        found[f"{self.root.name}/{stem}"] = figures.figure_problems(fig)
        return original(self, fig, stem)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(artefacts.Artefacts, "figure", checked)
        yield found


@pytest.fixture(scope="module")
def manip(tmp_path_factory, figure_checks):
    out = tmp_path_factory.mktemp("manipulator")
    return out, manipulator(out, quick=True, progress_bar=False)


@pytest.fixture(scope="module")
def mc(tmp_path_factory, figure_checks):
    out = tmp_path_factory.mktemp("montecarlo")
    return out, monte_carlo(out, quick=True, progress_bar=False, radii=(1.0, 10.0, 1000.0), samples=2)


def test_event_ordering_girard_static_periodic(manip):
    m = manip[1]["metrics"]
    assert m["proposed"]["events"] < m["set-ft"]["events"] < m["ft-cont"]["events"] == m["ft-cont"]["samples"]


def test_fixed_time_settles_no_later_than_finite_time(manip):
    m = manip[1]["metrics"]
    assert m["proposed"]["settling_time"] is not None and m["finite-time"]["settling_time"] is not None
    assert m["ft-cont"]["settling_time"] <= m["finite-time"]["settling_time"]


def test_paper_sign_theta_goes_negative(manip):
    out, _ = manip
    rows = (out / "trigger_sign.csv").read_text().splitlines()
    paper = next(r for r in rows if r.startswith("proposed-paper-sign")).split(",")
    girard = next(r for r in rows if r.startswith("proposed,")).split(",")
    assert float(paper[4]) < 0 <= float(girard[4])   # min theta
    assert int(paper[5]) > 0 and int(girard[5]) == 0  # samples with theta < 0


def test_artefacts_written(manip):
    out, _ = manip
    for stem in ("tracking", "errors", "torques", "observer", "triggering", "cumulative_events", "inter_event_histogram"):
        assert (out / f"{stem}.png").stat().st_size > 0 and (out / f"{stem}.pdf").stat().st_size > 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == set(RUNS)
    assert {"events", "settling_time", "rms_error_after", "energy", "ise", "iae", "itae", "overshoot", "control_tv"} <= set(metrics["proposed"])
    # The index table is the runs' own metrics, at full precision in the CSV.
    rows = [r.split(",") for r in (out / "indices.csv").read_text().splitlines()[1:]]
    q1 = next(r for r in rows if r[0] == "proposed" and r[1].startswith("q1"))
    assert float(q1[2]) == metrics["proposed"]["ise"][0] and float(q1[6]) == metrics["proposed"]["control_tv"][0]
    assert not list(out.glob(".*.tmp"))


def _comparison_rows(report: str):
    lines = report.split("## Every number the paper reports, beside ours", 1)[1].split("\n## ", 1)[0].strip().splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[3:5] == ["paper", "ours"]
    return [[c.strip() for c in re.split(r"(?<!\\)\|", ln.strip().strip("|"))] for ln in lines[2:]]


def test_report_has_every_paper_value_and_ours_comes_from_metrics(manip):
    out, res = manip
    report = (out / "report.md").read_text()
    rows = _comparison_rows(report)
    paper = values_for("manipulator")
    assert len(rows) == len(paper)
    # ours.json is exactly what the metrics give (recomputed here from metrics.json and the definitions)
    ours = json.loads((out / "ours.json").read_text())
    metrics = json.loads((out / "metrics.json").read_text())
    for name, m in metrics.items():
        assert ours[f"{name}|events"] == m["events"]
        assert ours[f"{name}|rms_error_q1"] == m["rms_error_after"][0]
        assert ours[f"{name}|energy_per_time"] == pytest.approx(m["energy"] / 4.0)
    for row, pv in zip(rows, paper):
        assert row[1] == pv.controller and row[2] == pv.metric and row[3] == fmt(pv.value)
        mine = ours.get(f"{pv.controller}|{pv.metric}")
        assert row[4] == fmt(mine)
        if mine is not None:
            # our column is never the paper's number (unless we computed the same value, e.g. periodic events)
            assert float(row[4]) == pytest.approx(float(mine), rel=1e-3, abs=1e-12)
        if row[4] == row[3]:  # equal to the paper's only where both are forced: periodic transmission
            assert pv.controller in ("ft-cont", "finite-time") and pv.metric in ("events", "update_reduction")


def test_monte_carlo_nominal_below_bound_where_sampling_follows(mc):
    _, res = mc
    T = res["bounds"]["T_star"]
    nominal = res["summary"]["ft-cont/nominal"]
    followed = [R for R, ok in res["follows"].items() if ok]
    assert followed, "the sampled loop should follow the continuous one at small radii"
    for R in followed:
        assert nominal[R]["t_e1"]["max"] is not None and nominal[R]["t_e1"]["max"] <= T
    # at the largest radius the 1 ms loop breaks; at dt/50 the same states settle below T*
    assert not res["follows"][1000.0]
    assert res["fine"][1000.0]["faults"] == 0 and res["fine"][1000.0]["t_e1"]["max"] <= T


def test_monte_carlo_saturation_breaks_independence(mc):
    _, res = mc
    sat = res["summary"]["ft-cont/ftdo+sat"]
    nominal = res["summary"]["ft-cont/nominal"]
    assert sat[10.0]["t_e1"]["median"] is None or sat[10.0]["t_e1"]["median"] > nominal[10.0]["t_e1"]["median"]


def test_cli_help_lists_experiments():
    from ftcontrol.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--help"])
    assert exc.value.code == 0


def test_cli_rejects_unknown_experiment(capsys):
    from ftcontrol.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "pendulum"])
    assert exc.value.code == 2


def test_every_report_figure_is_labelled_and_not_zoomed(manip, mc, figure_checks, tmp_path):
    from ftcontrol.reproduction import run_experiment

    for name in ("quadrotor", "delay", "detm-sweep"):
        run_experiment(name, tmp_path / name, quick=True, progress_bar=False)
    assert len(figure_checks) >= 15
    bad = {stem: p for stem, p in figure_checks.items() if p}
    assert not bad, bad


def test_figure_check_can_fail():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ftcontrol.simulation.plots import figure_problems

    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [4120, 4150, 4170])  # a 1.2 % change drawn as a jump
    ax.set_ylabel("events")
    problems = figure_problems(fig)
    assert any("no unit" in p for p in problems) and any("x label" in p for p in problems)
    assert any("spans" in p for p in problems)
    ax.set_ylabel("events [-]")
    ax.set_xlabel("delay [ms]")
    ax.set_ylim(0, 4500)
    assert figure_problems(fig) == []
    plt.close(fig)


def test_ablation_table_isolates_each_difference(manip):
    from ftcontrol.reproduction import ablations

    out, res = manip
    data = json.loads((out / "ablations.json").read_text())
    assert set(data) == {v.key for v in ablations.MANIPULATOR}
    rows = (out / "ablations.csv").read_text().splitlines()[1:]
    assert len(rows) == len(ablations.MANIPULATOR)
    # The baseline ablation run is the shipped proposed run (the report's own numbers).
    assert data["proposed"]["events"] == pytest.approx(res["metrics"]["proposed"]["events"], abs=2)
    # Feeding the FTDO the unsaturated command delays settling (the paper's 1.82 s); the raw sig chatters more.
    assert data["proposed[observer.input=commanded]"]["settling_time"] > data["proposed"]["settling_time"] + 0.5
    assert data["proposed[controller.singularity=raw]"]["control_tv"] > 2 * data["proposed"]["control_tv"]
    report = (out / "report.md").read_text()
    assert "## Ablations" in report and "observer.input = commanded" in report


def test_observer_search_replays_the_engine_exactly_and_improves_on_table3(manip):
    import numpy as np

    from ftcontrol.reproduction import observer_search as S
    from symbolic.problem.file import load_problem

    problem = load_problem("manipulator")
    o = problem.observer
    replay, base = S.replay_signals(problem, 1.0)
    gains = np.array([[o.l1, o.l2, o.l3, o.l4], [2 * o.l1, o.l2, o.l3, o.l4]])
    dh = S.batch_estimates(replay, gains, (o.a1, o.b1, o.alpha2, o.beta2))
    np.testing.assert_allclose(dh[0], base.dhat, rtol=0, atol=1e-12)  # the batch step is the engine's step
    assert np.abs(dh[1] - base.dhat).max() > 1e-6  # and the gains are live inputs
    found = json.loads((manip[0] / "observer_search.json").read_text())
    best = min(b["closed_loop_relative_error"] for b in found["best"])
    assert best < found["table3"]["closed_loop_relative_error"]
    assert found["reachable"] == (best <= found["band"])


def test_monte_carlo_settling_uses_the_one_settling_rule():
    """The study's t_e1/t_V follow `metrics.settle_index`: an entry in the last 5 % of the
    horizon is no settling time. Before, the quick study's ft-cont/ftdo+sat R = 10 row had a
    run "settled" at 3.997 s of its 4 s horizon."""
    import numpy as np

    from ftcontrol.reproduction.montecarlo import _settle
    from ftcontrol.simulation.metrics import settle_index

    t = np.arange(400) * 0.01
    sig = np.ones((2, 400))
    sig[:, 397:] = 0.0  # inside for the last 3 ticks only
    assert _settle(t, sig, 0.5) is None
    sig[:, 300:] = 0.0
    assert _settle(t, sig, 0.5) == t[300] == t[int(settle_index(np.any(sig > 0.5, axis=0)))]
    assert _settle(t, np.zeros((2, 400)), 0.5) == 0.0
