"""An ablation variant the set-up check refuses is reported as refused, not a crash."""
import warnings

import pytest

import ftcontrol
from ftcontrol.reproduction import ablations
from symbolic.errors import InputError


def test_raw_sig_on_the_quadrotor_is_a_refused_row_and_the_baseline_still_runs():
    problem = ftcontrol.load_problem("quadrotor")
    raw = next(v for v in ablations.QUADROTOR if v.overrides.get("controller.singularity") == "raw")
    # independent of ablate: simulate itself refuses that variant at set-up, naming u_star
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError) as info:
            ftcontrol.simulate(problem, duration=0.05, verify=False, **raw.overrides)
    assert info.value.field == "u_star"
    variants = (ablations.QUADROTOR[0], raw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = ablations.ablate(problem, variants, duration=0.05, compiled=False)
    assert data[raw.key]["status"].startswith("refused at set-up")
    assert all(data[raw.key][k] is None for k in ("settling_time", "rms_after", "events", "control_tv"))
    assert data[variants[0].key]["status"] == "ok" and data[variants[0].key]["events"] > 0
    row = ablations.rows(variants, data)[1]
    assert "refused at set-up" in row[1] and row[7] is None


def test_other_input_errors_are_not_swallowed():
    problem = ftcontrol.load_problem("quadrotor")
    bad = ablations.Variant("x", "a bad override", {"controller.singularity": "bogus"})
    with pytest.raises(InputError):
        ablations.ablate(problem, (bad,), duration=0.05, compiled=False)


def test_a_newly_registered_scheme_is_not_a_row_of_the_papers_tables(monkeypatch):
    # the reproduction's tables compare the paper's schemes; registering another one
    # (as CONTRIBUTING's "adding a controller" does) must not add a row to them
    import importlib

    from ftcontrol import controllers
    from ftcontrol.reproduction import manipulator, runs

    assert set(runs.PAPER_CONTROLLERS) <= set(controllers.SCHEMES)
    monkeypatch.setitem(controllers.SCHEMES, "pd-fl", controllers.SCHEMES["proposed"])
    monkeypatch.setattr(controllers, "CONTROLLERS", tuple(controllers.SCHEMES))
    importlib.reload(runs)
    importlib.reload(manipulator)
    try:
        assert "pd-fl" not in manipulator.RUNS
    finally:
        monkeypatch.undo()
        importlib.reload(runs)
        importlib.reload(manipulator)
