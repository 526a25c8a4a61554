"""Errors of the replay viewer; all derive from :class:`clik_pin.exceptions.ClikError`."""

from __future__ import annotations

from clik_pin.exceptions import ClikError


class ViewerError(ClikError):
    """The meshcat viewer could not be started or driven."""


class PortInUse(ViewerError):
    """A port the user asked for is already taken on 127.0.0.1.

    Attributes:
        kind: Which port, ``"web"`` (HTTP/websocket) or ``"zmq"``.
        port: The port number that is busy.
    """

    exit_code = 2  # a usage error: the user chose the port

    def __init__(self, kind: str, port: int, option: str) -> None:
        self.kind = kind
        self.port = port
        super().__init__(
            f"{kind} port {port} on 127.0.0.1 is already in use; "
            f"pass another {option} or omit it to pick a free port"
        )
