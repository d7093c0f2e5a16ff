"""Sweeps: grid rows against independent runs, bad grids, and (with distributed) a
2-worker LocalCluster sweep, byte-identical to the local one, and kill-and-resume."""
from __future__ import annotations

import hashlib
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import ftcontrol
from ftcontrol.cli import main
from symbolic.errors import InputError

SHORT = {"simulation.duration": 1.0, "simulation.metrics_from": 0.5}
GRID = {"trigger.eta": [0.1, 0.3], "trigger.sigma": [0.5, 0.9]}


@pytest.fixture(scope="module")
def problem():
    from ftcontrol.batch.plan import point_problem

    return point_problem(ftcontrol.load_problem("manipulator"), SHORT.items())


def sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_grid_rows_match_independent_runs(problem, tmp_path):
    res = ftcontrol.sweep(problem, GRID, out=tmp_path / "sw")
    assert len(res) == 4 and res["point"].tolist() == [0, 1, 2, 3]
    assert res["trigger.eta"].tolist() == [0.1, 0.1, 0.3, 0.3] and res["trigger.sigma"].tolist() == [0.5, 0.9, 0.5, 0.9]
    for i in range(4):
        one = ftcontrol.simulate(problem, verify=False, **{"trigger.eta": res["trigger.eta"][i], "trigger.sigma": res["trigger.sigma"][i]})
        assert res["events"][i] == one.metrics()["events"]
    # a larger eta widens the trigger threshold: fewer transmissions (qualitative fact of Eq. (27))
    assert res["events"][2] < res["events"][0] and res["events"][3] < res["events"][1]
    assert [r["trigger.eta"] for r in res.summary()] == [0.1, 0.1, 0.3, 0.3]
    assert "| point | trigger.eta | trigger.sigma |" in (tmp_path / "sw" / "summary.md").read_text()


@pytest.mark.parametrize("grid, match", [
    ({}, "at least one dotted key"), ({"trigger.eta": []}, "non-empty list"), ({"trigger.eta": [0.1, "x"]}, "finite numbers"),
    ({"trigger.bogus": [1.0]}, "unknown field of \\[trigger\\]"), ({"duration": [1.0]}, "dotted settings field"),
    ({"simulation.sample_time": [0.0]}, "simulation.sample_time"),
])
def test_bad_grids_name_the_key(problem, grid, match):
    with pytest.raises(InputError, match=match):
        ftcontrol.sweep(problem, grid)


def test_cli_set_parsing(tmp_path, capsys):
    assert main(["sweep", "manipulator", "--set", "trigger.eta", "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    assert "KEY=V1,V2" in capsys.readouterr().err
    assert main(["sweep", "manipulator", "--set", "trigger.eta=0.1,abc", "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    assert "'abc' is not a number" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()


# ---------------------------------------------------------------------------- Dask
@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    import dask
    from distributed import Client, LocalCluster

    # allowed-failures = 0: a task whose worker dies fails at once (KilledWorker)
    # instead of being retried elsewhere, so the kill test sees a failed chunk.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=40) as lc, Client(lc) as client:
            yield client


def test_two_worker_local_cluster_sweep_is_byte_identical_to_local(problem, cluster, tmp_path):
    kw = dict(runs=3, radius=0.4, seed=9, chunk_size=2)
    ftcontrol.sweep(problem, {"trigger.eta": [0.1, 0.3]}, out=tmp_path / "local", **kw)
    res = ftcontrol.sweep(problem, {"trigger.eta": [0.1, 0.3]}, out=tmp_path / "dask", scheduler=cluster, **kw)
    assert res.complete and len(res) == 6
    assert sha(tmp_path / "local" / "results.npz") == sha(tmp_path / "dask" / "results.npz")
    assert len(cluster.scheduler_info()["workers"]) == 2


def test_killed_worker_chunk_is_named_and_resume_completes_it(problem, cluster, tmp_path):
    kw = dict(runs=6, radius=0.4, seed=4, chunk_size=1)
    # Controller gains are compiled into the law (trigger and observer gains are runtime
    # inputs and would reuse the workers' engines), so these fresh points make every worker
    # build for seconds before its first chunk: the kill lands inside a chunk, not between.
    grid = {"controller.k1": [4.15, 4.35]}
    out = tmp_path / "sw"
    box = {}
    th = threading.Thread(target=lambda: box.setdefault("res", ftcontrol.sweep(problem, grid, out=out, scheduler=cluster, **kw)))
    th.start()
    pids = cluster.run(os.getpid)
    victim = None
    deadline = time.monotonic() + 30
    while victim is None and time.monotonic() < deadline:
        busy = [w for w, keys in cluster.processing().items() if keys]
        victim = busy[0] if busy else None
        time.sleep(0.05)
    assert victim is not None, "no worker picked up a chunk"
    os.kill(pids[victim], signal.SIGKILL)
    th.join(120)
    res = box["res"]
    manifest = json.loads((out / "manifest.json").read_text())
    failed = [k for k, v in manifest["chunks"].items() if v["state"] == "failed"]
    assert failed and manifest["counts"]["done"] >= 1 and manifest["counts"]["done"] + len(failed) == 12
    assert not res.complete and sorted(map(str, res.meta["failed_chunks"])) == sorted(failed)
    assert not (out / "results.npz").exists()
    assert "KilledWorker" in manifest["chunks"][failed[0]]["error"]
    # resume completes exactly the failed chunks; the result equals an undisturbed local sweep
    done_before = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    again = ftcontrol.sweep(problem, grid, out=out, scheduler=cluster, resume=True, **kw)
    assert again.complete
    after = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    assert all(after[n] == t for n, t in done_before.items())
    ftcontrol.sweep(problem, grid, out=tmp_path / "ref", **kw)
    assert sha(out / "results.npz") == sha(tmp_path / "ref" / "results.npz")


def test_a_python_built_problem_sweeps_on_dask_through_the_json_form(cluster, tmp_path):
    """No TOML and no pickle of ours on the wire: the worker rebuilds the problem from symbolic.problem.wire JSON."""
    from test_batch_wire import python_built

    p = python_built()
    kw = dict(runs=2, radius=0.2, seed=3, chunk_size=1)
    ftcontrol.sweep(p, {"trigger.eta": [0.2, 0.4]}, out=tmp_path / "local", **kw)
    res = ftcontrol.sweep(p, {"trigger.eta": [0.2, 0.4]}, out=tmp_path / "dask", scheduler=cluster, **kw)
    assert res.complete and len(res) == 4
    assert sha(tmp_path / "local" / "results.npz") == sha(tmp_path / "dask" / "results.npz")
