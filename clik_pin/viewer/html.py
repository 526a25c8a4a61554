"""Static export: one self-contained HTML file that replays results offline."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from clik_pin.files import write_text
from clik_pin.viewer.animation import MAX_FRAMES
from clik_pin.viewer.recorder import RecordingWindow

#: Markup that would make a browser fetch something from the network.
_EXTERNAL = re.compile(
    r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//|url\(\s*["']?\s*(?:https?:)?//|@import""",
    re.IGNORECASE,
)


def external_references(page: str) -> list[str]:
    """Return the snippets of ``page`` that would load a resource from the network.

    Only markup that loads something is looked for (``src=``/``href=`` with an
    ``http(s)://`` or ``//`` address, CSS ``url(...)`` and ``@import``); addresses
    that merely appear inside the embedded script (licence texts, XML namespaces)
    are not loads.
    """
    return [page[max(0, m.start() - 30): m.end() + 60] for m in _EXTERNAL.finditer(page)]


def replay_html(results: Sequence, robot=None, *, labels: Sequence[str] | None = None,
                play: bool = True, max_frames: int | None = MAX_FRAMES,
                title: str = "clik_pin replay", layout: str = "overlay") -> str:
    """Return a self-contained HTML page that replays ``results`` in a browser.

    The page embeds meshcat's viewer script, the scene (each mesh once, compressed) and
    its own script; it needs no server and loads nothing from the network, so it plays
    from disk. It shows the arms with the camera framed on the run, a legend (robot,
    method, solver, α, status per run), the time t and step k, the growing end-effector
    traces, and under the view the task error norm of every run over time with a cursor
    at the current time (click or drag to seek) and the run's warnings on its time axis.
    A URL fragment ``#t=1.5`` opens it paused at 1.5 s; ``#t=1.5&hide=arms`` without arms.

    Args:
        results: Results of one robot (see :class:`~clik_pin.viewer.replay.Replay`).
        robot: Optional robot or spec; by default ``results[0].params["robot"]``.
        labels: Optional legend names, one per result.
        play: Start playing when the page opens.
        max_frames: Most key frames per result (``None``: every step).
        title: Page title.
        layout: ``"overlay"`` (compared arms after the first see-through) or ``"side-by-side"``.

    Returns:
        The HTML page.

    Raises:
        InvalidArgument: Bad results or layout (see :class:`Replay`).
        RobotLoadError: The robot cannot be loaded.
    """
    from clik_pin.viewer._meshcat import require_meshcat
    from clik_pin.viewer.page import page_data, page_html
    from clik_pin.viewer.replay import Replay

    meshcat = require_meshcat()
    replay = Replay(results, robot, labels=labels, layout=layout)
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    # The page's script frames the camera and draws the growing traces itself.
    replay.show(vis, play=True, max_frames=max_frames, camera=False, trace=False)
    return page_html(window, page_data(replay, max_frames, play=play), title=title)


def write_replay_html(results: Sequence, path: str | Path, robot=None, *,
                      labels: Sequence[str] | None = None, play: bool = True,
                      max_frames: int | None = MAX_FRAMES, layout: str = "overlay") -> Path:
    """Write :func:`replay_html` of ``results`` to ``path``.

    Args:
        results: Results of one robot.
        path: The ``.html`` file to write; its folder is created.
        robot: Optional robot or spec; by default ``results[0].params["robot"]``.
        labels: Optional legend names, one per result.
        play: Start playing when the page opens.
        max_frames: Most key frames per result (``None``: every step).
        layout: ``"overlay"`` or ``"side-by-side"`` (see :func:`replay_html`).

    Returns:
        The path written.

    Raises:
        InvalidArgument: Bad results or layout.
        RobotLoadError: The robot cannot be loaded.
        OutputError: The file cannot be written.
    """
    page = replay_html(results, robot, labels=labels, play=play, max_frames=max_frames,
                       title=f"clik_pin replay: {Path(path).stem}", layout=layout)
    return write_text(path, page)
