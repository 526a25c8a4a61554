"""A task stack from a task file's entries: the tasks, their targets and the stack's path.

:func:`build_stack` turns the entries of a :class:`clik_pin.taskfile.TaskFile` (or any objects
with the same fields) into a :class:`~clik_pin.tasks.TaskStack` on a model; :func:`stack_target`
gives the stack's target value from where θ[0] puts each task: held where it starts, moved by
an offset (world axes; a relative task's in the axes of its frame B), or sent to a world pose.
The run then follows the geodesic from the start to that target (:func:`clik_pin.paths.geodesic`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.tasks import (
    STACK_ONLY_KINDS,
    MaskedTask,
    RelativePoseTask,
    RelativePositionTask,
    StackedTask,
    Task,
    TaskStack,
    make_task,
)


def make_stack_task(entry: Any, model: pin.Model) -> Task:
    """The task of one entry (kind, frame, relative_to, mask) on ``model``.

    Raises:
        InvalidArgument: For an unknown kind or frame, or a bad mask (as the tasks raise them).
    """
    mask = None if entry.mask is None else [bool(axis) for axis in entry.mask]
    if entry.kind not in STACK_ONLY_KINDS:
        return make_task(entry.kind, model, entry.frame, mask=mask)
    cls = STACK_ONLY_KINDS[entry.kind]  # the centre of mass takes no frame, a relative task two
    task = cls(model) if entry.relative_to is None else cls(model, entry.frame, entry.relative_to)  # type: ignore[call-arg]
    return task if mask is None else MaskedTask(task, mask)


def build_stack(entries: Sequence[Any], model: pin.Model) -> TaskStack:
    """The stack of ``entries`` (name, kind, frame, relative_to, weight, level, mask each) on ``model``."""
    return TaskStack([StackedTask(make_stack_task(entry, model), entry.name, float(entry.weight), int(entry.level))
                      for entry in entries])


def stack_target(stack: TaskStack, entries: Sequence[Any], start: NDArray[np.float64]) -> NDArray[np.float64]:
    """The stack's target value, shape (value_size,): each task's from its entry's target and its start.

    Args:
        stack: The stack built from ``entries`` (:func:`build_stack`).
        entries: The entries; ``entry.target`` is a ``Hold`` (no fields), an ``Offset``
            (``translation`` [m], ``rotation`` [rad]) or a ``WorldPose`` (``position`` [m], ``rpy``
            [rad], either may be ``None``), as :mod:`clik_pin.taskfile` reads them.
        start: The stack's value at θ[0], shape (value_size,).

    Raises:
        InvalidArgument: For a target the task's kind cannot take.
    """
    by_name = {entry.name: entry for entry in entries}
    target = np.array(start, dtype=float)
    for member in stack.members:
        goal = by_name[member.name].target
        inner = member.task.task if isinstance(member.task, MaskedTask) else member.task
        here = target[member.values]
        kind = type(goal).__name__
        if kind == "Hold":
            continue
        if kind == "Offset":
            target[member.values] = type(inner).offset_value(
                here, np.asarray(goal.translation, dtype=float), np.asarray(goal.rotation, dtype=float))
        elif kind == "WorldPose":
            if isinstance(inner, (RelativePoseTask, RelativePositionTask)):
                raise InvalidArgument(
                    f"the task {member.name!r} is relative: give it an offset or hold it, not a world pose")
            current = _world_pose(inner, here)
            position = current[0] if goal.position is None else np.asarray(goal.position, dtype=float)
            rpy = current[1] if goal.rpy is None else np.asarray(goal.rpy, dtype=float)
            target[member.values] = type(inner).pose_value(position, rpy)
        else:
            raise InvalidArgument(f"the task {member.name!r} has a target of unknown form {goal!r}")
    return target


def _world_pose(task: Task, value: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position, rpy) of a task value, keeping what a world pose leaves out where it is."""
    parts = type(task).pose_parts
    position = np.asarray(value[:3], dtype=float) if "position" in parts and value.size >= 3 else np.zeros(3)
    if "rotation" in parts:
        quaternion = value[3:7] if value.size == 7 else value[:4]
        rotation = pin.Quaternion(quaternion[3], *quaternion[:3]).normalized().matrix()
        return position, np.asarray(pin.rpy.matrixToRpy(rotation))
    return position, np.zeros(3)
