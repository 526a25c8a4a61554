"""Per-task geometry of a task-stack result: each task's desired path, trace and error curves.

A stack's result (``params["stack"]``, see :mod:`clik_pin.tasks.stack`) holds every task's value
side by side in ``x`` / ``x_desired`` and every task's error rows side by side in ``error``. The
replay draws each task on its own, in its own colour (:data:`~clik_pin.viewer.colors.TASK_COLORS`):

- ``position``, ``pose``, ``com``: the value's first three entries are a world position [m]:
  the desired path is ``x_desired``'s, the trace is the frame's origin (the centre of mass)
  from forward kinematics of ``q``; an axis a mask leaves free (e.g. the height of a centre
  of mass held over the feet in x and y) is drawn at the trace's value, as it is not tracked;
- ``planar-position``, ``planar-pose``: the value's (x, y) are world [m]; the desired path is
  drawn at the frame's height (z from forward kinematics at the same step);
- ``orientation``: the frame's trace only, no desired path (an orientation has no place);
- ``relative-position``, ``relative-pose``: the value is frame A's position in frame B's axes;
  the desired path is mapped to the world with B's placement at each step,
  p = p_B + R_B·x_d[:3] (``pin.framesForwardKinematics`` of ``q``), the trace is A's origin.

Traces always come from forward kinematics of ``q``, never from ``x`` (a relative task's x is
not a world position). Each task's error plot is the norm of its rows per unit: one curve for
a task whose rows share a unit (m or rad), two for a pose (the m rows and the rad rows).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from clik_pin.exceptions import InvalidArgument
from clik_pin.viewer.colors import RGBA, task_color

#: Kinds whose value starts with a world position [m].
WORLD_POSITION_KINDS = ("position", "pose", "com")
#: Kinds whose value starts with a world (x, y) [m].
PLANAR_KINDS = ("planar-position", "planar-pose")
#: Kinds whose value is frame A in frame B (``relative_to``).
RELATIVE_KINDS = ("relative-position", "relative-pose")
#: Kinds with no world position to follow: trace only.
TRACE_ONLY_KINDS = ("orientation",)


@dataclass(frozen=True)
class ErrorCurve:
    """One curve of a task's error plot.

    Attributes:
        unit: The unit of its rows: ``"m"``, ``"rad"`` or ``""`` (unknown).
        values: ‖e‖ over that task's rows of this unit at each time stamp, shape (N+1,).
    """

    unit: str
    values: np.ndarray


@dataclass(frozen=True)
class TaskTrack:
    """What the replay draws of one task of a stack.

    Attributes:
        name: The task's name in the stack (its legend line and scene-tree name).
        kind: Its kind, e.g. ``"relative-position"``.
        frame: Its frame (frame A of a relative task; ``"com"`` for the centre of mass).
        relative_to: Frame B of a relative task, else ``None``.
        level: Its priority level (1 is the highest).
        weight: Its weight in its level.
        color: Its colour, RGBA in [0, 1].
        trace: The task point in the world at each time stamp, shape (N+1, 3), [m]
            (forward kinematics of ``q``), or ``None`` when the frame is not in the model.
        desired: The desired task point in the world, shape (N+1, 3), [m], or ``None``
            (orientation-only tasks).
        curves: Its error curves, one per unit of its rows.
    """

    name: str
    kind: str
    frame: str
    relative_to: str | None
    level: int
    weight: float
    color: RGBA
    trace: np.ndarray | None
    desired: np.ndarray | None
    curves: tuple[ErrorCurve, ...]

    def final_errors(self) -> dict[str, float]:
        """The last time stamp's ‖e‖ per unit, e.g. ``{"m": 1e-7, "rad": 2e-3}``."""
        return {curve.unit: float(curve.values[-1]) for curve in self.curves}

    def where(self) -> str:
        """Its frame as the legend says it: ``"A"``, ``"A in B"`` for a relative task, ``""`` for the centre of mass."""
        if self.kind == "com":
            return ""
        return f"{self.frame} in {self.relative_to}" if self.relative_to else self.frame


def is_stack(result) -> bool:
    """Whether ``result`` is a task-stack run (``params["stack"]`` lists its tasks)."""
    params = getattr(result, "params", None)
    return isinstance(params, Mapping) and bool(params.get("stack"))


def _span(entry: Mapping, key: str, size: int, where: str) -> tuple[int, int]:
    span = entry.get(key)
    if (not isinstance(span, Sequence) or len(span) != 2
            or not all(isinstance(v, (int, np.integer)) for v in span)
            or not 0 <= span[0] < span[1] <= size):
        raise InvalidArgument(
            f"{where}: `{key}` must be [start, stop) with 0 <= start < stop <= {size}, got {span!r}; "
            "the result's params['stack'] does not fit its arrays (give the file clik_pin.run wrote)"
        )
    return int(span[0]), int(span[1])


def _frame_id(model: pin.Model, name: object) -> int | None:
    if not isinstance(name, str) or not model.existFrame(name):
        return None
    return int(model.getFrameId(name))


def task_tracks(model: pin.Model, result, index: int = 0) -> list[TaskTrack]:
    """Each task of a stack result, with its world geometry and its error curves.

    Args:
        model: The robot's model (``q`` must fit it).
        result: A :class:`clik_pin.result.Result` of a :class:`~clik_pin.tasks.TaskStack`.
        index: The result's position in the replay, for messages.

    Returns:
        One :class:`TaskTrack` per task, in the stack's order; empty for a run of one task.

    Raises:
        InvalidArgument: ``params["stack"]`` does not fit the result's arrays.
    """
    if not is_stack(result):
        return []
    entries = result.params["stack"]
    q = np.asarray(result.q, dtype=float)
    x_desired = np.asarray(result.x_desired, dtype=float)
    error = np.asarray(getattr(result, "error", np.empty((len(q), 0))), dtype=float)
    if error.ndim != 2 or error.shape[0] != len(q):
        raise InvalidArgument(f"result {index}: `error` must have shape ({len(q)}, dim), got {error.shape}")
    # the frames to follow, each once
    frames: dict[int, None] = {}
    wants_com = False
    for entry in entries:
        if entry.get("task") == "com":
            wants_com = True
        for key in ("frame", "relative_to"):
            fid = _frame_id(model, entry.get(key))
            if fid is not None:
                frames[fid] = None
    placements = {fid: (np.empty((len(q), 3)), np.empty((len(q), 3, 3))) for fid in frames}
    com = np.empty((len(q), 3)) if wants_com else None
    data = model.createData()
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        for fid, (p, r) in placements.items():
            p[k] = data.oMf[fid].translation
            r[k] = data.oMf[fid].rotation
        if com is not None:
            com[k] = pin.centerOfMass(model, data, qk)
    tracks = []
    for j, entry in enumerate(entries):
        where = f"result {index}, task {entry.get('name', j)!r}"
        if not isinstance(entry, Mapping) or "name" not in entry or "task" not in entry:
            raise InvalidArgument(f"{where}: each params['stack'] entry needs a 'name' and a 'task' (kind)")
        kind = str(entry["task"])
        r0, r1 = _span(entry, "rows", error.shape[1], where)
        v0, v1 = _span(entry, "values", x_desired.shape[1], where)
        frame_a = _frame_id(model, entry.get("frame"))
        frame_b = _frame_id(model, entry.get("relative_to")) if kind in RELATIVE_KINDS else None
        trace: np.ndarray | None = None
        desired: np.ndarray | None = None
        if kind == "com":
            trace = com
        elif frame_a is not None:
            trace = placements[frame_a][0]
        value = x_desired[:, v0:v1]
        if kind in WORLD_POSITION_KINDS and v1 - v0 >= 3:
            desired = value[:, :3].copy()
            free = ~np.asarray(entry.get("mask", [1, 1, 1])[:3], dtype=bool)
            if free.any() and trace is not None:  # a masked-out axis is not tracked: drawn where it is
                desired[:, free] = trace[:, free]
        elif kind in PLANAR_KINDS and v1 - v0 >= 2 and trace is not None:
            desired = np.column_stack([value[:, :2], trace[:, 2]])
        elif kind in RELATIVE_KINDS and v1 - v0 >= 3 and frame_b is not None:
            p_b, r_b = placements[frame_b]
            desired = p_b + np.einsum("kij,kj->ki", r_b, value[:, :3])
        units = list(entry.get("axis_units") or [""] * (r1 - r0))
        if len(units) != r1 - r0:
            units = [""] * (r1 - r0)
        block = error[:, r0:r1]
        curves = tuple(
            ErrorCurve(unit, np.linalg.norm(block[:, [i for i, u in enumerate(units) if u == unit]], axis=1))
            for unit in dict.fromkeys(units)
        )
        relative_to = entry.get("relative_to") if kind in RELATIVE_KINDS else None
        tracks.append(TaskTrack(
            name=str(entry["name"]), kind=kind, frame=str(entry.get("frame", "")),
            relative_to=None if relative_to is None else str(relative_to),
            level=int(entry.get("level", 1)), weight=float(entry.get("weight", 1.0)), color=task_color(j),
            trace=None if trace is None else trace.copy(), desired=desired, curves=curves,
        ))
    return tracks
