"""Outputs are never overwritten, corrupted or left half-written, and every OS fault is one line.

Covers: existing targets refused without ``--overwrite``; every output location checked
before any work (a refused run leaves nothing); one batch per directory (a lock file with
the holder's PID; a dead holder's lock taken over); ``--resume`` checks each chunk's
recorded SHA-256; the aggregated tables are written all or none; ENOSPC, EROFS, EACCES and a
broken C compiler become one line with a non-zero exit (the traceback only with
``--debug``); Ctrl-C exits 130 and releases the lock.
"""
from __future__ import annotations

import errno
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import ftcontrol
from ftcontrol.batch.lock import LOCK_NAME, DirectoryLock
from ftcontrol.cli import EXIT_ENVIRONMENT, EXIT_INTERRUPTED, main
from ftcontrol.cli.paths import OutputPlan
from symbolic.errors import InputError

DI = """
[plant]
model = "double-integrator"
[reference]
y = "sin(t)"
[simulation]
duration = 0.3
x0 = [-1.0, 0.0]
"""


@pytest.fixture
def problem_file(tmp_path):
    path = tmp_path / "di.toml"
    path.write_text(DI)
    return path


def _mc(out, *extra):
    return ["montecarlo", "examples/example.toml", "--runs", "4", "--radius", "0.2", "--chunk-size", "2",
            "--out", str(out), "--no-progress", *extra]


# ------------------------------------------------------------------ existing targets
def test_simulate_refuses_to_overwrite_results_unless_asked(problem_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", str(problem_file), "--out", str(out)]) == 0
    before = (out / "result.npz").read_bytes()
    capsys.readouterr()
    assert main(["simulate", str(problem_file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "result.npz exists; pass --overwrite" in err and "verification" not in err  # refused before any work
    assert (out / "result.npz").read_bytes() == before
    assert main(["simulate", str(problem_file), "--out", str(out), "--overwrite"]) == 0


def test_the_default_plot_file_is_checked_before_simulating(problem_file, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "double-integrator-proposed.png").write_bytes(b"mine")
    assert main(["simulate", str(problem_file), "--plot"]) == 2
    assert "--plot" in capsys.readouterr().err
    assert (tmp_path / "double-integrator-proposed.png").read_bytes() == b"mine"


def test_strict_refusal_leaves_no_empty_out_directory(problem_file, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(DI + "[controller]\nk2 = -1.0\n")
    assert main(["simulate", str(bad), "--strict", "--out", str(tmp_path / "never")]) == 1
    assert not (tmp_path / "never").exists()


def test_emit_c_target_is_checked_before_deriving(problem_file, tmp_path, monkeypatch, capsys):
    import symbolic.design.backstepping

    def no_derivation(*a, **k):  # reaching it would mean the path was checked too late
        raise AssertionError("derived before checking --emit-c")

    monkeypatch.setattr(symbolic.design.backstepping, "derive", no_derivation)
    a_file = tmp_path / "f"
    a_file.write_text("x")
    assert main(["derive", str(problem_file), "--emit-c", str(a_file)]) == 2
    assert "--emit-c" in capsys.readouterr().err
    d = tmp_path / "c"
    d.mkdir()
    (d / "u_star.c").write_text("/* mine */")
    assert main(["derive", str(problem_file), "--emit-c", str(d)]) == 2
    assert "u_star.c exists; pass --overwrite" in capsys.readouterr().err
    assert (d / "u_star.c").read_text() == "/* mine */"


def test_an_output_is_never_the_input_a_fifo_or_a_device(tmp_path):
    src = tmp_path / "p.toml"
    src.write_text(DI)
    with pytest.raises(InputError, match="is the input file"):
        OutputPlan(overwrite=True, inputs=[src]).file(src, "--out")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="FIFO"):
        OutputPlan(overwrite=True).file(fifo, "--out")
    with pytest.raises(InputError, match="device"):
        OutputPlan(overwrite=True).file("/dev/null", "--out")


# ------------------------------------------------------------------ one batch per directory
def test_a_second_batch_on_a_locked_directory_is_refused_with_the_pid(tmp_path, capsys):
    out = tmp_path / "mc"
    code = f"import sys, time; from ftcontrol.batch.lock import DirectoryLock; l = DirectoryLock({str(out)!r}).acquire(); " \
           "print('held', flush=True); time.sleep(60)"
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": os.getcwd()})
    try:
        assert holder.stdout.readline().strip() == "held"
        assert main(_mc(out)) == 2
        err = capsys.readouterr().err
        assert f"in use by another batch (process {holder.pid}" in err
    finally:
        holder.kill()
        holder.wait()
    assert main(_mc(out)) == 0  # the dead holder's lock is stale: taken over
    assert "no longer running" in capsys.readouterr().err
    assert not (out / LOCK_NAME).exists()


def test_two_locks_in_one_process_exclude_each_other(tmp_path):
    with DirectoryLock(tmp_path):
        with pytest.raises(InputError, match=f"process {os.getpid()}"):
            DirectoryLock(tmp_path).acquire()
    with DirectoryLock(tmp_path) as again:
        assert again.held


# ------------------------------------------------------------------ resume checks hashes
@pytest.fixture
def finished(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(_mc(out)) == 0
    capsys.readouterr()
    return out


def test_resume_refuses_a_tampered_chunk_naming_it(finished, capsys):
    chunk = finished / "chunks" / "chunk-000001.npz"
    data = bytearray(chunk.read_bytes())
    data[-30] ^= 0xFF
    chunk.write_bytes(bytes(data))
    assert main(_mc(finished, "--resume")) == 2
    err = capsys.readouterr().err
    assert "chunk 1 (chunks/chunk-000001.npz) does not match the SHA-256" in err and "Traceback" not in err


def test_resume_recomputes_a_planted_chunk_instead_of_reading_it(finished, capsys):
    before = (finished / "results.npz").read_bytes()
    manifest = json.loads((finished / "manifest.json").read_text())
    manifest["chunks"]["0"] = {"state": "missing", "point": 0, "runs": [0, 2]}
    (finished / "manifest.json").write_text(json.dumps(manifest))
    np.save(finished / "chunks" / "planted.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    os.replace(finished / "chunks" / "planted.npy", finished / "chunks" / "chunk-000000.npz")  # a pickle, planted
    assert main(_mc(finished, "--resume")) == 0
    assert (finished / "results.npz").read_bytes() == before  # recomputed, identical


def test_overwrite_replaces_our_batch_but_never_foreign_files(finished, tmp_path, capsys):
    assert main(_mc(finished, "--seed", "5")) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(_mc(finished, "--seed", "5", "--overwrite")) == 0
    assert json.loads((finished / "manifest.json").read_text())["config"]["seed"] == 5
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("keep me")
    assert main(_mc(foreign, "--overwrite")) == 2
    assert (foreign / "thesis.tex").read_text() == "keep me"


# ------------------------------------------------------------------ OS faults are one line
def test_enospc_while_writing_tables_is_one_line_and_leaves_all_or_none(tmp_path, monkeypatch, capsys):
    import ftcontrol.batch.store as store

    real = store.atomic_write

    def full_disk(target, write):
        if target.name == "results.csv":
            raise OSError(errno.ENOSPC, "No space left on device", str(target))
        return real(target, write)

    monkeypatch.setattr(store, "atomic_write", full_disk)
    out = tmp_path / "mc"
    assert main(_mc(out)) == EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert "No space left on device" in err and "--resume" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (out / "results.npz").exists() and not (out / "summary.md").exists()
    monkeypatch.setattr(store, "atomic_write", real)
    assert main(_mc(out, "--resume")) == 0
    assert (out / "results.csv").exists() and (out / "summary.md").exists()


@pytest.mark.parametrize("code, text", [(errno.EROFS, "Read-only file system"), (errno.EACCES, "Permission denied")])
def test_an_unwritable_out_is_refused_before_any_work(problem_file, tmp_path, monkeypatch, capsys, code, text):
    import tempfile

    import symbolic.files

    def refuse(*a, **k):
        raise OSError(code, text)

    monkeypatch.setattr(symbolic.files.tempfile, "mkstemp", refuse)
    assert main(_mc(tmp_path / "mc")) == 2
    err = capsys.readouterr().err
    assert f"cannot write into {tmp_path}: {text}" in err and "Traceback" not in err
    assert main(["simulate", str(problem_file), "--out", str(tmp_path / "sim")]) == 2
    assert "verification" not in capsys.readouterr().err  # refused before checking or simulating
    monkeypatch.setattr(symbolic.files.tempfile, "mkstemp", tempfile.mkstemp)
    assert not (tmp_path / "mc").exists() and not (tmp_path / "sim").exists()


def test_os_error_during_work_is_one_line_and_the_traceback_needs_debug(problem_file, tmp_path, monkeypatch, capsys):
    import ftcontrol.simulation.result

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "run" / "result.npz"))

    monkeypatch.setattr(ftcontrol.simulation.result, "_atomic_write", full)
    argv = ["simulate", str(problem_file), "--out", str(tmp_path / "run")]
    assert main(argv) == EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].startswith("ftcontrol simulate: error: ") and "Traceback" not in err
    assert main([*argv, "--debug"]) == EXIT_ENVIRONMENT
    assert "Traceback" in capsys.readouterr().err


def test_ctrl_c_exits_130_and_releases_the_batch(tmp_path, monkeypatch, capsys):
    import ftcontrol.batch.executors

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ftcontrol.batch.executors, "run_chunk", interrupted)
    out = tmp_path / "mc"
    assert main(_mc(out)) == EXIT_INTERRUPTED
    assert capsys.readouterr().err.strip().endswith("interrupted")
    assert not out.exists()  # nothing done: the directory is as it was (absent), so a rerun is not blocked
    monkeypatch.undo()
    assert main(_mc(out)) == 0


@pytest.mark.skipif(sys.platform != "linux", reason="a shell script as gcc")
def test_a_broken_compiler_is_one_line_exit_3(problem_file, tmp_path):
    gcc = tmp_path / "bin" / "gcc"
    gcc.parent.mkdir()
    gcc.write_text("#!/bin/sh\necho 'gcc: internal compiler error: Segmentation fault' >&2\nexit 4\n")
    gcc.chmod(0o755)
    env = {**os.environ, "PATH": f"{gcc.parent}{os.pathsep}{os.environ['PATH']}", "FTCONTROL_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.getcwd()}
    proc = subprocess.run([sys.executable, "-m", "ftcontrol", "simulate", str(problem_file)], env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == EXIT_ENVIRONMENT, proc.stderr
    assert "the C compiler failed" in proc.stderr and "internal compiler error" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_table_is_byte_identical_for_any_chunk_size(tmp_path, capsys):
    """docs/how-to/sweeps.md: the table does not depend on --chunk-size (no ``chunk`` column)."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(_mc(a)) == 0
    argv = _mc(b)
    argv[argv.index("--chunk-size") + 1] = "3"
    assert main(argv) == 0
    for name in ("results.npz", "results.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.parametrize("argv", [["demo"], ["reproduce", "manipulator", "--quick"], ["reproduce", "all", "--quick"]])
def test_reproduction_results_are_not_replaced_without_overwrite(argv, tmp_path, capsys):
    (tmp_path / "manipulator").mkdir()
    (tmp_path / "manipulator" / "report.md").write_text("an earlier run")
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "already holds results; pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "manipulator" / "report.md").read_text() == "an earlier run"


def test_a_real_sigint_exits_130_keeps_done_chunks_and_resume_completes(tmp_path):
    import signal
    import time

    out = tmp_path / "mc"
    argv = [sys.executable, "-m", "ftcontrol", *_mc(out)]
    argv[argv.index("--runs") + 1] = "200"
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": os.getcwd()})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if json.loads((out / "manifest.json").read_text())["counts"]["done"] >= 2:
                break
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.05)
    assert proc.poll() is None, "the batch finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED and time.monotonic() - t0 < 30
    assert err.strip().splitlines()[-1] == "ftcontrol montecarlo: interrupted" and "Traceback" not in err
    assert not (out / LOCK_NAME).exists()
    done = json.loads((out / "manifest.json").read_text())["counts"]["done"]
    assert 2 <= done < 100
    resume = _mc(out, "--resume")
    resume[resume.index("--runs") + 1] = "200"
    assert main(resume) == 0  # in this process: its compiled loop is warm from the tests above
    assert json.loads((out / "manifest.json").read_text())["counts"]["done"] == 100


@pytest.fixture
def mount(tmp_path):
    """A tmpfs mounted under tmp_path (root only; skipped where mounting is not allowed)."""
    mounted = []

    def make(name: str, options: str):
        point = tmp_path / name
        point.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True, text=True)
        if proc.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip()[:80]})")
        mounted.append(point)
        return point

    yield make
    for point in mounted:
        subprocess.run(["umount", str(point)], capture_output=True)


def test_a_real_read_only_file_system_is_refused_before_any_work(problem_file, mount, monkeypatch, capsys):
    ro = mount("ro", "ro,size=64k")
    assert main(_mc(ro / "mc")) == 2
    assert f"cannot write into {ro}: Read-only file system" in capsys.readouterr().err
    monkeypatch.chdir(ro)  # --plot without --out writes into the working directory
    assert main(["simulate", str(problem_file), "--plot"]) == 2
    err = capsys.readouterr().err
    assert "--plot" in err and "Read-only file system" in err and "verification" not in err


def test_a_real_full_disk_is_one_line_exit_3(problem_file, mount, capsys):
    full = mount("full", "size=16k")
    assert main(["simulate", str(problem_file), "--out", str(full / "run")]) == EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("ftcontrol simulate: error: ")
    assert not [p for p in (full / "run").iterdir() if p.name.endswith(".tmp")]  # no temporary file left behind
