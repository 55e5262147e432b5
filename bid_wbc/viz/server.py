"""A Meshcat server bound to the loopback address only, and a client connected to it.

meshcat 0.3.2's own server (``meshcat.Visualizer()`` / ``meshcat-server``) binds its web port on
all interfaces; :func:`start_server` runs :mod:`bid_wbc.viz._meshcat_server` instead, whose web
server and ZMQ socket both listen on 127.0.0.1.  Reach it from another machine through an SSH
tunnel (``ssh -L 7000:127.0.0.1:7000 host``).
"""
from __future__ import annotations

import atexit
import contextlib
import io
import os
import selectors
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import meshcat

from ..errors import BidError, ConfigError


class ViewerServerError(BidError, RuntimeError):
    """The Meshcat server could not be started (port in use, import error, timeout)."""


def _read_line(proc: subprocess.Popen, deadline: float) -> str:
    selector = selectors.DefaultSelector()
    selector.register(proc.stdout, selectors.EVENT_READ)
    try:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not selector.select(timeout=remaining):
                return ""
            line = proc.stdout.readline().decode("utf-8", "replace")
            if line or proc.poll() is not None:
                return line.strip()
    finally:
        selector.close()


def start_server(port: int | None = None, *, timeout: float = 30.0) -> tuple[meshcat.Visualizer, str]:
    """Start a loopback-only Meshcat server in a subprocess and connect to it.

    port:
        Web port; None takes the first free port from 7000 (the ZMQ port is the first free
        from 6000).  Both listen on 127.0.0.1 only.
    Returns ``(vis, url)``; open ``url`` (``http://127.0.0.1:PORT/static/``) in a browser.
    The server stops with :func:`stop_server`, at interpreter exit, or when this process dies.
    """
    if port is not None and not (isinstance(port, int) and 0 < port < 65536):
        raise ConfigError("port", port, "an integer in 1..65535, or None for the first free port from 7000")
    package_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
    args = [sys.executable, "-u", "-m", "bid_wbc.viz._meshcat_server", "--parent-pid", str(os.getpid())]
    if port is not None:
        args += ["--port", str(port)]
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=stderr, stdin=subprocess.DEVNULL,
                            env=env, start_new_session=True)
    deadline = time.monotonic() + timeout
    zmq_line = _read_line(proc, deadline)
    web_line = _read_line(proc, deadline) if zmq_line.startswith("zmq_url=") else ""
    if not (zmq_line.startswith("zmq_url=") and web_line.startswith("web_url=")):
        _terminate(proc)
        stderr.seek(0)
        tail = stderr.read().decode("utf-8", "replace").strip().splitlines()[-5:]
        stderr.close()
        where = f"port {port}" if port is not None else "the first free port from 7000"
        raise ViewerServerError(f"the Meshcat server did not start on {where} within {timeout} s"
                                + (": " + " | ".join(tail) if tail else ""))
    stderr.close()   # the child keeps its own descriptor
    zmq_url = zmq_line.split("=", 1)[1]
    web_url = web_line.split("=", 1)[1]
    with contextlib.redirect_stdout(io.StringIO()):   # meshcat prints the URL; the CLI does
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis.window.server_proc = proc
    vis.window.web_url = web_url
    atexit.register(_terminate, proc)
    return vis, web_url


def stop_server(vis: meshcat.Visualizer) -> None:
    """Stop the server started by :func:`start_server` for ``vis`` (no-op for other visualizers)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None:
        _terminate(proc)
        vis.window.server_proc = None
    socket = getattr(vis.window, "zmq_socket", None)
    if socket is not None:
        socket.close(linger=0)


def server_pid(vis: meshcat.Visualizer) -> int | None:
    """Process id of the server behind ``vis`` (None if it was not started here)."""
    proc = getattr(vis.window, "server_proc", None)
    return None if proc is None else proc.pid


def _terminate(proc: subprocess.Popen) -> None:
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
