"""Tasks: maps from configurations to task values, with their Jacobians."""

from clik_pin.exceptions import UnknownName
from clik_pin.tasks.base import Task
from clik_pin.tasks.position import PositionTask

#: Task classes by CLI name.
TASKS: dict[str, type[Task]] = {"position": PositionTask}


def make_task(kind: str, model, frame: str | int) -> Task:  # noqa: ANN001 - pin.Model
    """Build the task named ``kind`` on ``frame`` of ``model``.

    Raises:
        UnknownName: If ``kind`` is not in :data:`TASKS`.
    """
    if kind not in TASKS:
        raise UnknownName("task", kind, TASKS)
    return TASKS[kind](model, frame)


__all__ = ["TASKS", "PositionTask", "Task", "make_task"]
