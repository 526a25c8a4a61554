"""Tasks: maps from configurations to task values, with their Jacobians.

Each task kind is one class that holds every fact the package asks about the kind
(:data:`FACTS`, see :class:`Task`); :data:`TASKS` is the registry of the kinds with a CLI
name, in registration order, and :func:`register` adds one (docs/core.md, "Adding a task").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.tasks.base import Task
from clik_pin.tasks.com import CenterOfMassTask
from clik_pin.tasks.masked import MaskedTask
from clik_pin.tasks.orientation import OrientationTask
from clik_pin.tasks.planar import PlanarPoseTask, PlanarPositionTask
from clik_pin.tasks.pose import PoseTask
from clik_pin.tasks.position import PositionTask
from clik_pin.tasks.relative import RelativePoseTask, RelativePositionTask
from clik_pin.tasks.stack import StackedTask, TaskStack
from clik_pin.tasks.user import UserTask

#: The facts a task kind declares in its own class body (class attributes, then classmethods);
#: :func:`register` checks the ones without a default and their consistency.
FACTS = (
    "kind", "dim", "value_size", "axis_units", "core_kind", "has_derivatives", "vector_error",
    "world_position", "pose_parts", "quaternions_at", "offset_value", "pose_value", "reads_target",
)
#: The facts :func:`register` requires a kind to declare itself (the others have defaults in :class:`Task`).
REQUIRED_FACTS = ("kind", "dim", "value_size", "axis_units")
#: What a task computes: a subclass of a kind that overrides none of them is that kind (:func:`core_kind_of`).
NUMERICS = ("kinematics", "value", "error", "integrate", "error_jacobian", "jacobian_derivatives")
#: The units an error axis may have (see :attr:`Task.axis_units`).
UNITS = ("m", "rad", "")
#: The parts of a world pose a value may hold (see :attr:`Task.pose_parts`).
POSE_PARTS = ("position", "rotation")

#: Frame-task classes by CLI name, in registration order; each is built as ``cls(model, frame)``.
#: A mask on any of them is ``make_task(kind, model, frame, mask=...)`` (:class:`MaskedTask`); a
#: user task from two callables is :class:`UserTask` (it has no frame, so it has no CLI name).
TASKS: dict[str, type[Task]] = {}


def register(cls: type[Task]) -> type[Task]:
    """Add the frame-task class ``cls`` to :data:`TASKS` under ``cls.kind`` (usable as a decorator).

    The first kind registered with a value width is the default task of a path of that width
    (:func:`kind_of`): the built-in kinds are registered as position, orientation, pose,
    planar-position, planar-pose, so a 3-wide path is a position path, not a planar-pose one.

    Args:
        cls: A :class:`Task` subclass built as ``cls(model, frame)``, declaring at least
            :data:`REQUIRED_FACTS` in its own class body.

    Returns:
        ``cls`` itself.

    Raises:
        InvalidArgument: If ``cls`` is not a Task subclass, misses a required fact, declares one
            of the wrong form (units that are not one per axis of :data:`UNITS`, a value smaller
            than the task space, ...) or takes a name another class holds.
    """
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise InvalidArgument(f"register takes a Task subclass, got {cls!r}")
    name = cls.__name__
    missing = [fact for fact in REQUIRED_FACTS if fact not in vars(cls)]
    if missing:
        raise InvalidArgument(
            f"the task class {name} must declare {', '.join(missing)} in its class body to be registered"
        )
    kind, dim, value_size, units = cls.kind, cls.dim, cls.value_size, cls.axis_units
    if not (isinstance(kind, str) and kind):
        raise InvalidArgument(f"{name}.kind must be a non-empty name, got {kind!r}")
    if not (isinstance(dim, int) and isinstance(value_size, int) and 1 <= dim <= value_size):
        raise InvalidArgument(
            f"{name} needs 1 <= dim <= value_size (integers), got dim={dim!r}, value_size={value_size!r}"
        )
    if not (isinstance(units, tuple) and len(units) == dim and all(unit in UNITS for unit in units)):
        raise InvalidArgument(
            f"{name}.axis_units must be a tuple of {dim} units of {UNITS}, one per error axis, got {units!r}"
        )
    if not all(part in POSE_PARTS for part in cls.pose_parts):
        raise InvalidArgument(f"{name}.pose_parts must hold parts of {POSE_PARTS}, got {cls.pose_parts!r}")
    if cls.has_derivatives and cls.jacobian_derivatives is Task.jacobian_derivatives:
        raise InvalidArgument(f"{name}.has_derivatives is True but {name} does not implement jacobian_derivatives")
    if cls.vector_error and cls.error_jacobian is not Task.error_jacobian:
        raise InvalidArgument(
            f"{name} has an error Jacobian of its own, so its error is not the plain x_d − x: set vector_error = False"
        )
    held = TASKS.get(kind)
    if held is not None and held is not cls:
        raise InvalidArgument(f"the task name {kind!r} is {held.__name__}'s; give {name} another kind")
    TASKS[kind] = cls
    return cls


for _cls in (PositionTask, OrientationTask, PoseTask, PlanarPositionTask, PlanarPoseTask):
    register(_cls)


#: The kinds a stack takes beyond :data:`TASKS` (they need more than a frame: none, or two), by
#: name (:mod:`clik_pin.stacking`, :mod:`clik_pin.taskfile`).
STACK_ONLY_KINDS: dict[str, type[Task]] = {
    "com": CenterOfMassTask,
    "relative-position": RelativePositionTask,
    "relative-pose": RelativePoseTask,
}


def task_class(kind: str) -> type[Task]:
    """The registered class of the task named ``kind``.

    Raises:
        UnknownName: If ``kind`` is not in :data:`TASKS`.
    """
    if kind not in TASKS:
        raise UnknownName("task", kind, TASKS)
    return TASKS[kind]


def core_kind_of(cls: type[Task]) -> str | None:
    """The compiled core's name for the tasks of class ``cls`` when the core computes them itself, else ``None``.

    That of the nearest class in ``cls``'s MRO declaring a :attr:`Task.core_kind` in its body,
    when ``cls`` overrides none of its :data:`NUMERICS` (a subclass of :class:`PoseTask` that
    only adds a method is the core's pose; one with kinematics of its own is called back).
    """
    for base in cls.__mro__:
        declared = vars(base).get("core_kind")
        if declared is not None:
            same = all(getattr(cls, name) is getattr(base, name) for name in NUMERICS)
            return str(declared) if same else None
    return None


def kind_of(width: int) -> str | None:
    """The first registered kind whose value has ``width`` entries, or ``None`` (the default task of a path)."""
    return next((kind for kind, cls in TASKS.items() if cls.value_size == width), None)


def value_width(target: Any) -> int:
    """The stored value width of a target: the first registered kind's that reads its form, else its size.

    The form is a Pinocchio type or a matrix (:meth:`Task.reads_target`): 7 for a ``pin.SE3``, a
    4×4 matrix or a (position, rotation) pair, 4 for a ``pin.Quaternion`` or a 3×3 matrix, else
    the number of entries of an array.
    """
    reader = next((cls for cls in TASKS.values() if cls.reads_target(target)), None)
    return reader.value_size if reader is not None else int(np.size(target))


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
    task = task_class(kind)(model, frame)
    return task if mask is None else MaskedTask(task, mask)


__all__ = [
    "FACTS",
    "CenterOfMassTask",
    "NUMERICS",
    "STACK_ONLY_KINDS",
    "TASKS",
    "MaskedTask",
    "OrientationTask",
    "PlanarPoseTask",
    "PlanarPositionTask",
    "PoseTask",
    "PositionTask",
    "RelativePoseTask",
    "RelativePositionTask",
    "StackedTask",
    "Task",
    "TaskStack",
    "UserTask",
    "core_kind_of",
    "kind_of",
    "make_task",
    "register",
    "task_class",
    "value_width",
]
