r"""A stack of tasks: several frames (and the centre of mass) tracked at once.

A stack is one task function, f(θ) = (f₁(θ), …, f_m(θ)) with J = (J₁; …; J_m) and
e = (e₁, …, e_m), so the paper's law (8)-(9), its integrators (10)-(11), Algorithm 1, Newton
and Theorem 1 apply to it as to one task. Each member carries a weight w and a priority
level (1 is the highest); how they combine is the generalized inverse's
(:class:`clik_pin.inverse.StackInverse`):

- one level with weights: the weighted least-squares step, argmin Σᵢ wᵢ‖Jᵢ Δθ − tᵢ‖² (the
  minimum-norm one among them), i.e. J# = (SJ)^+ S with S = diag(√wᵢ) row by row;
- several levels: strict priorities, each level solved in the null space of the levels above
  (Siciliano–Slotine), the lower levels with singularity-robust damping.

The members are kept in row order, sorted by level (stable), so that a level's rows are
contiguous; :attr:`TaskStack.members` gives each one's name, rows and value entries.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import GeneralizedInverse, StackInverse, TaskPriority
from clik_pin.tasks.base import Task


@dataclass(frozen=True)
class StackedTask:
    """One task of a stack.

    Attributes:
        task: The task (a built-in frame task, masked or not, a centre-of-mass or a relative task).
        name: Its name in results, statuses and plots (unique in the stack).
        weight: Its weight w > 0 within its level (rows scaled by √w).
        level: Its priority level, an integer ≥ 1 (1 is the highest).
    """

    task: Task
    name: str
    weight: float = 1.0
    level: int = 1


@dataclass(frozen=True)
class Member:
    """A stacked task where the stack holds it: its value entries and its rows."""

    task: Task
    name: str
    weight: float
    level: int
    values: slice
    rows: slice


def _checked(entry: StackedTask | Task, index: int) -> StackedTask:
    if isinstance(entry, Task):
        entry = StackedTask(entry, f"{entry.kind}:{entry.frame}")
    if not isinstance(entry, StackedTask) or not isinstance(entry.task, Task):
        raise InvalidArgument(f"task {index + 1} of the stack must be a Task or a StackedTask, got {entry!r}")
    if isinstance(entry.task, TaskStack):
        raise InvalidArgument(f"task {index + 1} of the stack is a stack itself; give its tasks instead")
    weight = entry.weight
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (np.isfinite(weight) and weight > 0):
        raise InvalidArgument(f"the weight of {entry.name!r} must be a finite number > 0, got {weight!r}")
    level = entry.level
    if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or level < 1:
        raise InvalidArgument(f"the level of {entry.name!r} must be an integer >= 1 (1 is the highest), got {level!r}")
    return entry


class TaskStack(Task):
    """Several tasks as one: values, errors and Jacobians stacked in row order (see the module docstring).

    Args:
        tasks: The tasks, each a :class:`StackedTask` (name, weight, level) or a plain
            :class:`~clik_pin.tasks.Task` (named ``kind:frame``, weight 1, level 1). All on one model.

    Raises:
        InvalidArgument: For no task, a nested stack, tasks on different models, a repeated
            name, a weight that is not > 0 or a level that is not an integer ≥ 1.
    """

    kind = "stack"
    core_kind = "stack"

    def __init__(self, tasks: Sequence[StackedTask | Task]) -> None:
        entries = [_checked(entry, i) for i, entry in enumerate(tasks)]
        if not entries:
            raise InvalidArgument("a stack needs at least one task")
        model = entries[0].task.model
        for entry in entries:
            if entry.task.model is not model and (entry.task.model.nq, entry.task.model.nv) != (model.nq, model.nv):
                raise InvalidArgument(f"the task {entry.name!r} is on another model than the stack's first task")
        names = [entry.name for entry in entries]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise InvalidArgument(f"the stack's task names must be unique; repeated: {', '.join(repeated)}")
        entries.sort(key=lambda entry: entry.level)  # stable: a level's rows are contiguous
        members, row, value = [], 0, 0
        for entry in entries:
            task = entry.task
            members.append(Member(task, entry.name, float(entry.weight), int(entry.level),
                                  slice(value, value + task.value_size), slice(row, row + task.dim)))
            row += task.dim
            value += task.value_size
        self.members: tuple[Member, ...] = tuple(members)
        self.model = model
        self.frame_id = members[0].task.frame_id
        self.frame = members[0].task.frame
        self.dim = row
        self.value_size = value
        units = [member.task.axis_units for member in members]
        self.axis_units = None if any(u is None for u in units) else tuple(a for u in units for a in u)  # type: ignore[union-attr]
        self.has_derivatives = all(member.task.has_derivatives for member in members)
        self.vector_error = all(member.task.vector_error for member in members)
        self.pose_parts = ()
        self.quaternions_at = tuple(member.values.start + at for member in members for at in member.task.quaternions_at)

    # ------------------------------------------------------------------ how the rows combine

    @property
    def levels(self) -> tuple[int, ...]:
        """The distinct levels, highest priority first."""
        return tuple(sorted({member.level for member in self.members}))

    def level_sizes(self) -> tuple[int, ...]:
        """Rows per level, highest first (the rows are in level order)."""
        return tuple(sum(m.task.dim for m in self.members if m.level == level) for level in self.levels)

    def row_scale(self) -> NDArray[np.float64] | None:
        """√w per row, shape (dim,), or ``None`` when every weight is 1."""
        if all(member.weight == 1.0 for member in self.members):
            return None
        return np.concatenate([np.full(member.task.dim, np.sqrt(member.weight)) for member in self.members])

    def combine(self, inverse: GeneralizedInverse) -> GeneralizedInverse:
        """The law's inverse of this stack: ``inverse`` itself, or wrapped to weigh and prioritise the rows.

        With all weights 1 in one level, J# of the stacked rows is already the stack's step, so
        ``inverse`` is returned as it is (a stack of one task runs as that task). With a
        :class:`~clik_pin.inverse.TaskPriority`, the combination is its primary inverse, so the
        null-space objective stays below every level.
        """
        sizes, scale = self.level_sizes(), self.row_scale()
        inner = inverse.primary if isinstance(inverse, TaskPriority) else inverse
        if (len(sizes) == 1 and scale is None) or isinstance(inner, StackInverse):
            return inverse  # nothing to combine, or combined already
        if isinstance(inverse, TaskPriority):
            return TaskPriority(inverse.objective, StackInverse(inverse.primary, sizes, scale))
        return StackInverse(inverse, sizes, scale)

    def member(self, name: str) -> Member:
        """The member called ``name``.

        Raises:
            InvalidArgument: If there is none (the message lists the names).
        """
        for member in self.members:
            if member.name == name:
                return member
        raise InvalidArgument(f"the stack has no task {name!r}; it has {', '.join(m.name for m in self.members)}")

    # ------------------------------------------------------------------ the task function

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(f₁; …; f_m), shape (value_size,), and (J₁; …; J_m), shape (dim, nv)."""
        x = np.empty(self.value_size)
        jacobian = np.empty((self.dim, self.model.nv))
        for member in self.members:
            x[member.values], jacobian[member.rows] = member.task.kinematics(data, q)
        return x, jacobian

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """(e₁; …; e_m), each member's x_d ⊖ x, shape (dim,)."""
        return np.concatenate([m.task.error(x_d[m.values], x[m.values]) for m in self.members])

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each member's x ⊕ v, shape (value_size,)."""
        return np.concatenate([m.task.integrate(x[m.values], v[m.rows]) for m in self.members])

    def error_jacobian(
        self, x_d: NDArray[np.float64], x: NDArray[np.float64], jacobian: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """(E₁; …; E_m), each member's ∂e/∂θ, shape (dim, nv)."""
        return np.vstack([m.task.error_jacobian(x_d[m.values], x[m.values], jacobian[m.rows]) for m in self.members])

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂J/∂θ_i stacked row-wise from each member's, shape (nv, dim, nv).

        Raises:
            NotImplementedError: If a member gives none (named).
        """
        missing = [m.name for m in self.members if not m.task.has_derivatives]
        if missing:
            raise NotImplementedError(f"the stack's task {missing[0]!r} does not provide Jacobian derivatives")
        return np.concatenate([m.task.jacobian_derivatives(data, q) for m in self.members], axis=1)

    def describe(self) -> dict[str, object]:
        """JSON-ready description: each task's name, kind, frame, weight, level, rows and value entries."""
        return {
            "task": self.kind,
            "frame": self.frame,
            "dim": self.dim,
            "tasks": [
                {
                    **member.task.describe(),
                    "name": member.name,
                    "weight": member.weight,
                    "level": member.level,
                    "rows": [member.rows.start, member.rows.stop],
                    "axis_units": list(member.task.axis_units or ("",) * member.task.dim),
                    "values": [member.values.start, member.values.stop],
                }
                for member in self.members
            ],
        }
