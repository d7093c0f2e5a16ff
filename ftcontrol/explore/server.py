"""Serve the explorer on 127.0.0.1 only, and stop cleanly on Ctrl-C or SIGTERM."""
from __future__ import annotations

import errno
import signal
import socket
import sys
import webbrowser
from typing import Optional

from symbolic.errors import InputError

#: The only address the explorer listens on: it runs code on the machine, so it is
#: never reachable from another host.
ADDRESS = "127.0.0.1"


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for ``--port 0``).

    Returns
    -------
    int
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((ADDRESS, 0))
        return int(s.getsockname()[1])


def serve(origin: str, port: int = 5006, open_browser: bool = True, out=None) -> int:
    """Run the explorer until Ctrl-C or SIGTERM.

    Parameters
    ----------
    origin : str
        Built-in problem name or problem file opened first (checked before serving).
    port : int
        TCP port on 127.0.0.1; 0 picks a free one.
    open_browser : bool
        Open the page in the default browser once the server listens.
    out : file, optional
        Where the address and the stop message are printed (default stdout).

    Returns
    -------
    int
        0 after a clean stop.

    Raises
    ------
    InputError
        A bad problem (the loader's message), a port out of range or in use.
    """
    from symbolic.problem.file import load_problem

    out = out or sys.stdout
    load_problem(origin)  # a bad PROBLEM is exit 2 before any server starts
    if not 0 <= port <= 65535:
        raise InputError("--port", f"must be 0-65535, got {port}")
    port = port or free_port()
    import panel as pn

    from .app import page

    def factory():
        return page(origin)

    origins = [f"{ADDRESS}:{port}", f"localhost:{port}"]
    try:
        server = pn.serve({"/": factory}, port=port, address=ADDRESS, websocket_origin=origins, show=False,
                          start=False, title="ftcontrol explore", verbose=False)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise InputError("--port", f"{port} is in use on {ADDRESS}; give another with --port P (0 picks a free one)") from None
        raise
    url = f"http://{ADDRESS}:{port}/"
    loop = server.io_loop

    def stop(signum, frame) -> None:
        loop.add_callback_from_signal(loop.stop)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server.start()
        print(f"ftcontrol explore: serving {origin} at {url} (Ctrl-C stops)", file=out, flush=True)
        if open_browser:
            loop.add_callback(webbrowser.open, url)
        loop.start()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        server.stop()
        print("ftcontrol explore: stopped", file=out, flush=True)
    return 0


__all__ = ["ADDRESS", "free_port", "serve"]
