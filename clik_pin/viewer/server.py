"""A meshcat server on 127.0.0.1 for the live viewer: :class:`ViewerServer`."""

from __future__ import annotations

import contextlib
import functools
import io
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from clik_pin.processes import die_with_parent
from clik_pin.viewer._meshcat import require_meshcat
from clik_pin.viewer.exceptions import PortInUse, ViewerError

HOST = "127.0.0.1"
#: Seconds to wait for the server process to report its URLs.
START_TIMEOUT = 30.0


def port_is_free(port: int, host: str = HOST) -> bool:
    """Return whether TCP ``port`` can be bound on ``host`` right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
        except OSError:
            return False
    return True


class ViewerServer:
    """A meshcat server process bound to 127.0.0.1, and a visualizer connected to it.

    The server process dies with the process that started it (Linux: the parent-death
    signal, :func:`clik_pin.processes.die_with_parent`), so killing ``clik-pin replay`` in any
    way frees its ports.

    Without ports it takes the first free ones from meshcat's defaults (web 7000,
    ZeroMQ 6000, counting up). A port given explicitly must be free, else
    :class:`PortInUse` says which one is busy. Use it as a context manager, or call
    :meth:`close`.

    Args:
        port: Web (HTTP and websocket) port, or ``None`` for a free one.
        zmq_port: ZeroMQ command port, or ``None`` for a free one.

    Attributes:
        web_url: The page to open, e.g. ``http://127.0.0.1:7000/static/``.
        zmq_url: The command socket, e.g. ``tcp://127.0.0.1:6000``.

    Raises:
        PortInUse: A port that was asked for is taken.
        ViewerError: The server did not start.
    """

    def __init__(self, port: int | None = None, zmq_port: int | None = None) -> None:
        require_meshcat()
        for kind, value, option in (("web", port, "--port"), ("zmq", zmq_port, "--zmq-port")):
            if value is not None and not port_is_free(value):
                raise PortInUse(kind, value, option)
        cmd = [sys.executable, "-u", "-m", "clik_pin.viewer._serve"]
        if port is not None:
            cmd += ["--port", str(port)]
        if zmq_port is not None:
            cmd += ["--zmq-port", str(zmq_port)]
        env = dict(os.environ)
        package_root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
        # The server dies with this process, however it ends (SIGTERM, SIGKILL): no orphan keeps the ports.
        self._proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      stdin=subprocess.DEVNULL, env=env, text=True,
                                      preexec_fn=functools.partial(die_with_parent, os.getpid()))
        self._stderr: list[str] = []
        threading.Thread(target=self._drain_stderr, daemon=True).start()
        urls = self._read_urls()
        self.zmq_url: str = urls["zmq_url"]
        self.web_url: str = urls["web_url"]
        self._vis = None

    def _drain_stderr(self) -> None:
        assert self._proc.stderr is not None
        for line in self._proc.stderr:
            self._stderr.append(line.rstrip())

    def _read_urls(self) -> dict[str, str]:
        urls: dict[str, str] = {}
        lines: list[str] = []

        def read() -> None:
            assert self._proc.stdout is not None
            for line in self._proc.stdout:
                key, _, value = line.strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
                    if len(urls) == 2:
                        return
                lines.append(line)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        reader.join(START_TIMEOUT)
        if len(urls) < 2:
            self.close()
            time.sleep(0.1)
            detail = "; ".join(self._stderr[-3:]) or "no output"
            if "in use" in detail.lower():
                raise ViewerError(f"meshcat server could not bind its ports ({detail})")
            raise ViewerError(f"meshcat server did not start ({detail})")
        return urls

    @property
    def visualizer(self):
        """A ``meshcat.Visualizer`` connected to this server (made on first use)."""
        if self._vis is None:
            meshcat = require_meshcat()
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                self._vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        return self._vis

    def scene_html(self) -> str:
        """Return the server's current scene as a static HTML page (meshcat's own)."""
        return self.visualizer.static_html()

    def running(self) -> bool:
        """Return whether the server process is alive."""
        return self._proc.poll() is None

    def close(self) -> None:
        """Stop the server process (idempotent)."""
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        if self._vis is not None:
            with contextlib.suppress(Exception):
                self._vis.window.zmq_socket.close(linger=0)
            self._vis = None

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
