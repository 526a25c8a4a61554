"""Tasks: maps from configurations to task values, with their Jacobians."""

from collections.abc import Sequence

from clik_pin.exceptions import UnknownName
from clik_pin.tasks.base import Task
from clik_pin.tasks.masked import MaskedTask
from clik_pin.tasks.orientation import OrientationTask
from clik_pin.tasks.planar import PlanarPoseTask, PlanarPositionTask
from clik_pin.tasks.pose import PoseTask
from clik_pin.tasks.position import PositionTask
from clik_pin.tasks.user import UserTask

#: Frame-task classes by CLI name; each is built as ``cls(model, frame)``. A mask on any of
#: them is ``make_task(kind, model, frame, mask=...)`` (:class:`MaskedTask`); a user task
#: from two callables is :class:`UserTask` (it has no frame, so it has no CLI name).
TASKS: dict[str, type[Task]] = {
    "position": PositionTask,
    "orientation": OrientationTask,
    "pose": PoseTask,
    "planar-position": PlanarPositionTask,
    "planar-pose": PlanarPoseTask,
}


def make_task(kind: str, model, frame: str | int, mask: Sequence[bool | int] | None = None) -> Task:  # noqa: ANN001 - pin.Model
    """Build the task named ``kind`` on ``frame`` of ``model``, optionally masked.

    Args:
        kind: A key of :data:`TASKS`.
        model: The Pinocchio model.
        frame: Frame name or index.
        mask: Axes to track, one 0/1 per task axis (see :class:`MaskedTask`); all by default.

    Raises:
        UnknownName: If ``kind`` is not in :data:`TASKS`.
        InvalidArgument: For a bad mask.
    """
    if kind not in TASKS:
        raise UnknownName("task", kind, TASKS)
    task = TASKS[kind](model, frame)
    return task if mask is None else MaskedTask(task, mask)


__all__ = [
    "TASKS",
    "MaskedTask",
    "OrientationTask",
    "PlanarPoseTask",
    "PlanarPositionTask",
    "PoseTask",
    "PositionTask",
    "Task",
    "UserTask",
    "make_task",
]
