"""Static export: one self-contained HTML file that replays results offline."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from clik_pin.exceptions import OutputError
from clik_pin.result import atomic_write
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
                title: str = "clik_pin replay") -> str:
    """Return a self-contained HTML page that replays ``results`` in a browser.

    The page embeds meshcat's viewer script and the whole scene, needs no server
    and loads nothing from the network, so it plays from disk. Its animation
    controls are in the panel (Animations → default: play, pause, time). A URL
    fragment ``#t=1.5`` opens it paused at 1.5 s.

    Args:
        results: Results of one robot (see :class:`~clik_pin.viewer.replay.Replay`).
        robot: Optional robot or spec; by default ``results[0].params["robot"]``.
        labels: Optional legend names, one per result.
        play: Start playing when the page opens.
        max_frames: Most key frames per result (``None``: every step).
        title: Page title.

    Returns:
        The HTML page.

    Raises:
        InvalidArgument: Bad results (see :class:`Replay`).
        RobotLoadError: The robot cannot be loaded.
    """
    from clik_pin.viewer._meshcat import require_meshcat
    from clik_pin.viewer.replay import Replay

    meshcat = require_meshcat()
    replay = Replay(results, robot, labels=labels)
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    replay.show(vis, play=play, max_frames=max_frames)
    return window.static_html(title=title)


def write_replay_html(results: Sequence, path: str | Path, robot=None, *,
                      labels: Sequence[str] | None = None, play: bool = True,
                      max_frames: int | None = MAX_FRAMES) -> Path:
    """Write :func:`replay_html` of ``results`` to ``path``.

    Args:
        results: Results of one robot.
        path: The ``.html`` file to write; its folder is created.
        robot: Optional robot or spec; by default ``results[0].params["robot"]``.
        labels: Optional legend names, one per result.
        play: Start playing when the page opens.
        max_frames: Most key frames per result (``None``: every step).

    Returns:
        The path written.

    Raises:
        InvalidArgument: Bad results.
        RobotLoadError: The robot cannot be loaded.
        OutputError: The file cannot be written.
    """
    page = replay_html(results, robot, labels=labels, play=play, max_frames=max_frames,
                       title=f"clik_pin replay: {Path(path).stem}")
    path = Path(path)
    try:
        return atomic_write(path, lambda handle: handle.write(page.encode("utf-8")), overwrite=True)
    except OSError as exc:
        raise OutputError(f"cannot write replay {str(path)!r}: {exc.strerror or exc}") from exc
