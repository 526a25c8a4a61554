"""A task's object in the compiled core (``_core.Task``): what a solver runs, and the core's f, J, ⊖ and ⊕ of it.

A built-in kind is computed by the core itself; any other task is called back (:mod:`clik_pin.bound`).
:mod:`clik_pin.backend` builds solvers on these objects; :mod:`clik_pin.paths` takes a task's ⊖ and ⊕
from them, so that a path is made with the numbers its run computes.
"""

from __future__ import annotations

from typing import Any

from clik_pin.compiled import core
from clik_pin.tasks import MaskedTask, Task, TaskStack, core_kind_of


def is_external_task(task: Task) -> bool:
    """Whether the core runs ``task`` by calling it back: any task it does not compute itself.

    A :class:`~clik_pin.tasks.UserTask`, a :class:`~clik_pin.tasks.Task` subclass (also of a
    built-in task, when it overrides what that task computes), or a mask on one: the core calls
    its ``kinematics`` for f and J and, when it is not a vector task (:func:`is_vector_task`),
    its ``error`` and ``integrate``.
    """
    inner = task.task if type(task) is MaskedTask else task
    return core_kind_of(type(inner)) is None


def gives_derivatives(task: Task) -> bool:
    """Whether ``task`` (under its mask) gives :meth:`~clik_pin.tasks.Task.jacobian_derivatives` (Newton, Theorem 1)."""
    inner = task.task if isinstance(task, MaskedTask) else task
    return bool(inner.has_derivatives)


def is_vector_task(task: Task) -> bool:
    """Whether ``task`` has the base class's vector error x_d − x and x + v, with ``value_size == dim``."""
    kind = type(task)
    return kind.error is Task.error and kind.integrate is Task.integrate and task.value_size == task.dim


def core_task(task: Task) -> Any:
    """The core's ``_core.Task`` of a task: what a solver runs, and the core's f, J, ⊖ and ⊕ of it.

    A built-in kind is its bound object (:meth:`~clik_pin.tasks.Task.core_function`), masked to
    the rows a :class:`~clik_pin.tasks.MaskedTask` keeps; a :class:`~clik_pin.tasks.TaskStack`
    the stack of its members'; any other task the :class:`~clik_pin.tasks.Task` object itself,
    which the core calls back (:mod:`clik_pin.bound`), with its widths and what it gives.
    """
    nv = int(task.model.nv)
    if type(task) is TaskStack:
        return core.Task.stack([core_task(member.task) for member in task.members], nv)
    if is_external_task(task):
        return core.Task.user(task, int(task.value_size), int(task.dim), not is_vector_task(task),
                              gives_derivatives(task), nv)
    if type(task) is MaskedTask:
        return core.Task(task.task.core_function(), [int(i) for i in task.indices], nv)
    return core.Task(task.core_function(), [], nv)
