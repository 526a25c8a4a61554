"""The replay page: meshcat's 3-D view with a legend, a time readout and an error plot.

:func:`page_data` turns a :class:`~clik_pin.viewer.replay.Replay` into the JSON the page's
script (``assets/replay.js``) reads: per run its legend line (robot, method, solver, α,
status), the task error norm over time, the end-effector trace, the warnings and limited
steps (a task stack's run: per task its legend line, trace and error curves, :func:`task_data`);
for the scene the camera's aim. :func:`page_html` writes the page around a
:class:`~clik_pin.viewer.recorder.RecordingWindow`'s commands and meshes, compressed
(gzip, unpacked in the browser with ``DecompressionStream``), with meshcat's script, the
page's own script and style embedded: one file, no network.

Statuses and warnings follow the result contract (``Result.status``, ``Result.warnings``,
``Result.saturated``, ``Result.task_scale``); results without them (older files) show
``"diverged"`` or ``"ok"`` from ``Result.diverged`` and no warnings.
"""

from __future__ import annotations

import base64
import gzip
import html
import json
import math
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from clik_pin.exceptions import InvalidArgument
from clik_pin.viewer.animation import MAX_FRAMES, key_indices
from clik_pin.viewer.blobs import referenced_blobs, viewer_js_path
from clik_pin.viewer.colors import to_hex


class RecordedScene(Protocol):
    """What the page packs of a recorded scene (:class:`~clik_pin.viewer.recorder.RecordingWindow` is one).

    The page reads only these two, so it needs no import of the recorder (which imports the page
    to write its own bare page).
    """

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, in replay order."""
        ...

    def blobs(self) -> list[tuple[str, bytes]]:
        """The unique mesh file contents, ``(kind, bytes)``, indexed as the commands reference them."""
        ...

#: Most points per run in the error plot (each the largest error of its span of steps).
PLOT_POINTS = 1500
#: Most points per run of the growing end-effector trace.
TRACE_POINTS = 800
#: Radius of the end-effector trace tube, as a fraction of the framed radius.
TRACE_RADIUS = 0.014

ASSETS = Path(__file__).parent / "assets"
#: gzip level of the page's payload: 6 packs a robot's meshes within 1 % of level 9 in less than half
#: the time (anymal, 17 MB of Collada text: 5.63 MB in 2.7 s against 5.59 MB in 5.9 s).
GZIP_LEVEL = 6


def run_status(result) -> str:
    """The run's status: ``result.status`` if it has one, else ``"diverged"`` or ``"ok"``."""
    status = getattr(result, "status", None)
    if status:
        return str(status)
    return "diverged" if getattr(result, "diverged", False) else "ok"


def run_warnings(result) -> list[dict[str, Any]]:
    """The run's warnings as ``{"t", "k", "kind", "message"}``, with the stop as kind ``"stopped"``.

    ``t`` [s] is measured from the run's first time stamp; a warning without a step sits at 0.
    """
    t = np.asarray(result.t, dtype=float)
    last = len(t) - 1
    out = []
    for warning in getattr(result, "warnings", ()) or ():
        step = warning.get("step")
        k = 0 if step is None else min(max(int(step), 0), last)
        out.append({"t": _num(t[k] - t[0]), "k": None if step is None else int(step),
                    "kind": str(warning.get("kind", "warning")), "message": str(warning.get("message", ""))})
    if getattr(result, "diverged", False) and getattr(result, "stop_step", None) is not None:
        k = min(int(result.stop_step), last)
        out.append({"t": _num(t[k] - t[0]), "k": int(result.stop_step), "kind": "stopped",
                    "message": str(getattr(result, "stop_reason", "") or "the run stopped")})
    return out


def limited_spans(result) -> list[list[float | None]]:
    """Time spans ``[t_start, t_end]`` [s] of the steps a limit acted on (saturation or task scaling)."""
    t = np.asarray(result.t, dtype=float)
    n_steps = len(t) - 1
    mask = np.zeros(n_steps, dtype=bool)
    saturated = getattr(result, "saturated", None)
    if saturated is not None and np.size(saturated):
        sat = np.asarray(saturated, dtype=bool)
        rows = np.asarray(sat.reshape(sat.shape[0], -1).any(axis=1))[:n_steps]
        mask[: len(rows)] |= rows
    scale = getattr(result, "task_scale", None)
    if scale is not None and np.size(scale):
        s = np.asarray(scale, dtype=float)[:n_steps]
        mask[: len(s)] |= s < 1.0 - 1e-12
    spans = []
    k = 0
    while k < n_steps:
        if mask[k]:
            start = k
            while k < n_steps and mask[k]:
                k += 1
            spans.append([_num(t[start] - t[0]), _num(t[k] - t[0])])
        else:
            k += 1
    return spans


def plot_series(t, values, points: int = PLOT_POINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thin a time series for the plot, keeping each span's largest value (peaks survive).

    Args:
        t: Time stamps, shape (n,), [s].
        values: The series, shape (n,).
        points: Most points to keep.

    Returns:
        ``(steps, t, values)`` of the kept points, each shape (m,), m <= ``points``.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    idx = key_indices(t, points)
    starts = np.concatenate([[0], idx[:-1] + 1])
    peaks = np.maximum.reduceat(np.where(np.isfinite(values), values, np.inf), starts)
    return idx, t[idx], peaks


def _num(value: float, digits: int = 6) -> float | None:
    value = float(value)
    if not math.isfinite(value):
        return None
    return float(f"{value:.{digits}g}")


def _robot_name(result) -> str:
    robot = result.params.get("robot", "?")
    text = str(robot)
    return Path(text).stem if text.endswith(".urdf") else text


def run_data(result, view, max_frames: int | None) -> dict[str, Any]:
    """The page's JSON for one run (see :func:`page_data`).

    Raises:
        InvalidArgument: ``result.error`` is missing or does not have one row per time stamp.
    """
    p = result.params
    t = np.asarray(result.t, dtype=float)
    error = np.asarray(getattr(result, "error", np.empty((0, 0))), dtype=float)
    if error.ndim != 2 or error.shape[0] != len(t):
        raise InvalidArgument(
            f"run {view.name!r}: `error` must have shape ({len(t)}, dim) for the error plot, got {error.shape}"
        )
    error_norm = np.linalg.norm(error, axis=1)
    steps, times, errors = plot_series(t - t[0], error_norm)
    trace_idx = key_indices(t, min(TRACE_POINTS, max_frames or TRACE_POINTS))
    trace_times = [_num(v) for v in t[trace_idx] - t[0]]
    alpha = p.get("alpha")
    extra: dict[str, Any] = {}
    if view.tasks:
        extra = {"tasks": [task_data(track, view, t, trace_idx, trace_times) for track in view.tasks]}
        trace = np.empty((0, 3))  # each task has its own
    else:
        trace = np.asarray(result.x, dtype=float)[trace_idx, :3]
    return {
        "name": view.name,
        "color": f"#{to_hex(view.color):06x}",
        "ghost": view.ghost,
        "offset": list(view.offset),
        "group": view.group,
        "arm": view.arm,
        "robot": _robot_name(result),
        "method": str(p.get("method", "?")) + (f"={p.get('theta')}" if p.get("method") == "theta" else ""),
        "solver": str(p.get("solver")) if p.get("implicit") and p.get("solver") else "explicit",
        "alpha": _num(alpha) if isinstance(alpha, (int, float)) else None,
        "status": run_status(result),
        "steps": int(len(t) - 1),
        "plannedSteps": int(p.get("n_steps", len(t) - 1)),
        "plot": {"k": [int(k) for k in steps], "t": [_num(v) for v in times], "e": [_num(v, 4) for v in errors]},
        "trace": {"t": trace_times if not view.tasks else [],
                  "p": [_num(v, 7) for v in trace.ravel()]},
        "warnings": run_warnings(result),
        "limited": limited_spans(result),
        **extra,
    }


def task_data(track, view, t: np.ndarray, trace_idx: np.ndarray, trace_times: list) -> dict[str, Any]:
    """The page's JSON for one task of a stack run: its legend line, trace and error curves.

    Args:
        track: The task's :class:`~clik_pin.viewer.tasks.TaskTrack`.
        view: Its run's :class:`~clik_pin.viewer.replay.RunView`.
        t: The run's time stamps, shape (N+1,), [s].
        trace_idx: The steps the growing trace keeps.
        trace_times: Their times from the run's start [s].

    Returns:
        ``{"name", "kind", "where", "level", "weight", "color", "node", "final", "trace", "curves"}``:
        ``final`` maps each unit to the last step's ‖e‖ over the task's rows of that unit, ``trace``
        is ``None`` when the task's frame is not in the model, each curve is
        ``{"unit", "plot": {"k", "t", "e"}}``.
    """
    curves = []
    for curve in track.curves:
        steps, times, errors = plot_series(t - t[0], curve.values)
        curves.append({"unit": curve.unit, "plot": {"k": [int(k) for k in steps], "t": [_num(v) for v in times],
                                                    "e": [_num(v, 4) for v in errors]}})
    trace = None
    if track.trace is not None:
        trace = {"t": trace_times, "p": [_num(v, 7) for v in track.trace[trace_idx].ravel()]}
    return {
        "name": track.name,
        "kind": track.kind,
        "where": track.where(),
        "level": track.level,
        "weight": _num(track.weight),
        "color": f"#{to_hex(track.color):06x}",
        "node": view.task_node(track),
        "final": {unit: _num(value, 4) for unit, value in track.final_errors().items()},
        "trace": trace,
        "curves": curves,
    }


def page_data(replay, max_frames: int | None = MAX_FRAMES, *, play: bool = True) -> dict[str, Any]:
    """Return the JSON-ready description of ``replay`` that the page's script shows.

    Args:
        replay: A :class:`~clik_pin.viewer.replay.Replay`, already drawn.
        max_frames: The animation's key frame cap (the trace never has more points).
        play: Start playing when the page opens.

    Returns:
        ``{"runs": [...], "framing": {...}, "duration", "traceRadius", "errorUnit", "play", "layout"}``.

    Raises:
        InvalidArgument: A result's ``error`` is missing or of the wrong shape.
    """
    runs = [run_data(r, v, max_frames) for r, v in zip(replay.results, replay.views, strict=True)]
    durations = [float(r.t[-1] - r.t[0]) for r in replay.results]
    tasks = {str(r.params.get("task", "")) for r in replay.results}
    unit = "m" if tasks and all("position" in task for task in tasks) else ""
    return {
        "runs": runs,
        "framing": replay.framing.to_json(),
        "duration": max(durations),
        "traceRadius": TRACE_RADIUS * replay.framing.radius,
        "errorUnit": unit,
        "play": bool(play),
        "layout": replay.layout,
    }


def payload(window: RecordedScene) -> tuple[str, dict[str, Any]]:
    """Pack the window's meshes and commands into one gzip stream, base64 encoded.

    Returns:
        ``(base64 text, manifest)``; the manifest lists each blob's ``[kind, length]``
        and each command's length, in the stream's order (blobs first).
    """
    commands = window.commands()
    used = referenced_blobs(commands)
    blobs = [(kind, raw if i in used else b"") for i, (kind, raw) in enumerate(window.blobs())]
    stream = b"".join([raw for _, raw in blobs] + commands)
    packed = gzip.compress(stream, compresslevel=GZIP_LEVEL, mtime=0)
    manifest = {"blobs": [[kind, len(raw)] for kind, raw in blobs], "commands": [len(c) for c in commands]}
    return base64.b64encode(packed).decode("ascii"), manifest


def _script_text(text: str) -> str:
    """Make ``text`` safe inside a ``<script>`` element."""
    return text.replace("</", "<\\/")


def page_html(window: RecordedScene, data: dict[str, Any] | None, title: str = "clik_pin replay") -> str:
    """Return the self-contained replay page.

    Args:
        window: The recorded scene (commands and meshes).
        data: :func:`page_data` of the replay, or ``None`` for a bare meshcat page
            (no legend, plot or trace).
        title: The page title.

    Returns:
        The HTML page.
    """
    packed, manifest = payload(window)
    js = viewer_js_path().read_text(encoding="utf-8").replace("</script", "<\\/script")
    template = (ASSETS / "replay.html").read_text(encoding="utf-8")
    parts = {
        "{{title}}": html.escape(title),
        "{{style}}": (ASSETS / "replay.css").read_text(encoding="utf-8"),
        "{{data}}": _script_text(json.dumps(data, ensure_ascii=False, separators=(",", ":"))),
        "{{manifest}}": json.dumps(manifest, separators=(",", ":")),
        "{{page_js}}": _script_text((ASSETS / "replay.js").read_text(encoding="utf-8")),
    }
    page = template
    for key, value in parts.items():
        page = page.replace(key, value)
    # The two large parts last, so that nothing inside them is taken for a placeholder.
    head, tail = page.split("{{meshcat_js}}")
    tail_head, tail_tail = tail.split("{{payload}}")
    return "".join([head, js, tail_head, packed, tail_tail])
