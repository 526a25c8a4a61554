"""Meshcat replay of clik_pin results in the browser.

Offline: :func:`write_replay_html` writes one self-contained HTML file (no server,
no network) whose animation plays the run at its real speed. Live:
:class:`ViewerServer` runs a meshcat server on 127.0.0.1, :func:`show_replay` loads
results into it, and :class:`LiveReplay` draws a run step by step while it is
computed (a per-step callback) or from a file (:meth:`LiveReplay.play`).

meshcat is imported lazily; without it these functions raise an ``ImportError``
that says how to install it.
"""

from clik_pin.viewer.colors import ARM_COLORS, PATH_COLOR, TASK_COLORS
from clik_pin.viewer.exceptions import PortInUse, ViewerError
from clik_pin.viewer.html import external_references, replay_html, write_replay_html
from clik_pin.viewer.live import LiveReplay, show_replay
from clik_pin.viewer.replay import Replay
from clik_pin.viewer.server import ViewerServer

__all__ = [
    "ARM_COLORS",
    "PATH_COLOR",
    "TASK_COLORS",
    "LiveReplay",
    "PortInUse",
    "Replay",
    "ViewerError",
    "ViewerServer",
    "external_references",
    "replay_html",
    "show_replay",
    "write_replay_html",
]
