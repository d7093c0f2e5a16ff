"""``ftcontrol explore`` as a process: bad input is exit 2, it listens on 127.0.0.1 only, stops cleanly."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from ftcontrol.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_help_without_importing_panel(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["explore", "--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "--no-browser" in out and "127.0.0.1" in out


@pytest.mark.parametrize("argv, words", [
    (["explore", "no-such-problem", "--no-browser"], "no built-in problem of that name"),
    (["explore", "manipulator", "--port", "70000", "--no-browser"], "--port: must be 0-65535"),
])
def test_bad_input_is_exit_2_before_serving(argv, words, capsys):
    pytest.importorskip("panel")
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def start_server(problem: str = "manipulator", port: int = 0):
    """Start ``ftcontrol explore`` in a subprocess; return (process, url) once it serves."""
    from ftcontrol.explore.server import free_port

    port = port or free_port()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "ftcontrol", "explore", problem, "--port", str(port), "--no-browser"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ftcontrol explore exited with {proc.returncode}: {proc.stdout.read()}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
            return proc, url
        except OSError:
            time.sleep(0.3)
    proc.kill()
    raise RuntimeError("ftcontrol explore did not start within 60 s")


def stop_server(proc, sig=signal.SIGTERM) -> tuple[int, str]:
    """Send ``sig``; return the exit code and the output (kill after 20 s as a hang guard)."""
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        return -999, out
    return proc.returncode, out


def test_serves_on_loopback_only_and_stops_cleanly_on_ctrl_c():
    """SIGINT here; test_explore_browser's server fixture stops its server with SIGTERM and checks the same."""
    pytest.importorskip("panel")
    psutil = pytest.importorskip("psutil")
    proc, url = start_server()
    try:
        with urllib.request.urlopen(url, timeout=20) as page:
            assert page.status == 200 and b"bokeh" in page.read().lower()
        listening = [c.laddr.ip for c in psutil.Process(proc.pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and set(listening) == {"127.0.0.1"}, listening
    finally:
        code, out = stop_server(proc, signal.SIGINT)
    assert code == 0, out
    assert "serving manipulator at " + url in out and out.rstrip().endswith("ftcontrol explore: stopped"), out
    assert "Traceback" not in out, out
