"""Every figure the package writes keeps the figure rules (`ftcontrol.simulation.plots.figure_problems`):
labelled axes with units, no y range zoomed into less than 5 % of the data's magnitude.

The reproduction reports' figures are checked in test_reproduce; here `SimulationResult.plot`,
the Monte Carlo and sweep plots (`BatchResult.plot`) and the falsify comparison plot.
"""
from __future__ import annotations

import dataclasses
import pathlib

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

import ftcontrol  # noqa: E402
from ftcontrol.simulation.plots import figure_problems, keep_span, rate_unit, setting_unit  # noqa: E402

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}
ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def short():
    from ftcontrol.batch.plan import point_problem

    return point_problem(ftcontrol.load_problem("manipulator"), SHORT.items())


def _ylabels(fig) -> list:
    return [a.get_ylabel() for a in fig.axes]


def test_result_plot_has_a_panel_per_quantity_and_unit(short, tmp_path):
    r = ftcontrol.simulate(short, verify=False)
    fig = r.plot(tmp_path / "run.png")
    assert figure_problems(fig) == []
    labels = _ylabels(fig)
    # the manipulator declares rad, rad/s and N m; D enters the joint accelerations
    for unit in ("[rad]", "[rad/s]", "[N m]", "[rad/s^2]", "[-]", "[ms]"):
        assert any(unit in lab for lab in labels), (unit, labels)
    assert not any(lab.strip() in ("state", "events") for lab in labels)
    assert (tmp_path / "run.png").stat().st_size > 1000
    plt.close(fig)


def test_result_plot_names_undeclared_units():
    problem = ftcontrol.load_problem(ROOT / "examples" / "example.toml")
    r = ftcontrol.simulate(problem, verify=False, duration=0.5)
    assert r.state_units == ["", "", ""]
    fig = r.plot()
    assert figure_problems(fig) == []
    assert any("[units of x_i]" in lab for lab in _ylabels(fig)) and any("[units of u_k]" in lab for lab in _ylabels(fig))
    plt.close(fig)


def test_events_are_counted_and_marked_only_when_sparse(short):
    r = ftcontrol.simulate(short, verify=False)
    dense = r.plot()
    count_ax = dense.axes[-2]
    assert count_ax.get_ylabel() == "events, cumulative [-]"
    # the cumulative count ends at each channel's number of events; no raster for thousands
    per_channel = [int(e.sum()) for e in r.events]
    assert [int(line.get_ydata()[-1]) for line in count_ax.get_lines()] == per_channel and min(per_channel) > 60
    assert all(line.get_marker() in (None, "None", "") for line in count_ax.get_lines())
    few = dataclasses.replace(r, events=np.zeros_like(r.events))
    few.events[:, ::100] = True  # 10 events per channel
    sparse = few.plot()
    assert all(line.get_marker() == "|" for line in sparse.axes[-2].get_lines())
    assert sparse.axes[-1].get_yscale() == "log" and figure_problems(sparse) == []
    plt.close(dense)
    plt.close(sparse)


def test_monte_carlo_and_sweep_plots_keep_the_rules(short, tmp_path):
    mc = ftcontrol.monte_carlo(short, runs=6, radius=0.5, seed=1)
    fig = mc.plot(tmp_path / "summary.png")  # what `ftcontrol montecarlo` writes
    assert figure_problems(fig) == []
    assert (tmp_path / "summary.png").stat().st_size > 1000 and (tmp_path / "summary.pdf").stat().st_size > 1000
    plt.close(fig)
    sw = ftcontrol.sweep(short, {"trigger.eta": [0.1, 0.2, 0.4]})
    ts = sw["settling_time"]
    assert np.ptp(ts) < 0.05 * np.max(ts)  # settling times within 5 %: autoscaling would zoom into them
    fig = sw.plot()
    assert figure_problems(fig) == []
    assert fig.axes[0].get_ylim()[0] <= 0.0 and fig.axes[0].get_xlabel() == "trigger.eta [-]"
    plt.close(fig)


def test_falsify_comparison_plot_keeps_the_rules(tmp_path):
    from ftcontrol.cli.commands.falsify import plot_comparison

    captured = []
    original = plt.Figure.savefig

    def spy(self, *args, **kwargs):
        captured.append(figure_problems(self))
        return original(self, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plt.Figure, "savefig", spy)
        # worst settling times within 2 % of each other and of the bound
        plot_comparison(tmp_path / "fz.png", [1.06, 1.07, 1.075, 1.08], [1.05, 1.06, 1.07, 1.07], 1e-3, 1.087, "falsify")
    assert captured == [[]] and (tmp_path / "fz.png").stat().st_size > 1000


def test_keep_span_and_the_checker_agree():
    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [4120, 4150, 4170])
    ax.set_xlabel("delay [ms]")
    ax.set_ylabel("events [-]")
    assert any("spans" in p for p in figure_problems(fig))
    keep_span(ax)
    assert figure_problems(fig) == [] and ax.get_ylim()[0] <= 0
    plt.close(fig)


def test_units():
    assert rate_unit("rad") == "rad/s" and rate_unit("rad/s") == "rad/s^2" and rate_unit("m/s^2") == "m/s^3"
    assert rate_unit("") == ""
    assert setting_unit("trigger.mu") == "1/s" and setting_unit("simulation.delay") == "s"
    assert setting_unit("trigger.eta") == "-" and setting_unit("nosuch.key") == "-"
