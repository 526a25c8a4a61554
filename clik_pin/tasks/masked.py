"""A selection mask on any task: track some task axes only (e.g. a pose without its yaw)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.tasks.base import Task


class MaskedTask(Task):
    """The rows ``S`` of another task's error and Jacobian: e' = S·e, J' = S·J.

    The value x is the inner task's whole value (``value_size`` unchanged), so a path for a
    masked task has the inner task's x_d and only the selected columns of Δx_d.

    Args:
        task: The inner task.
        mask: Which axes to keep: a sequence of ``task.dim`` booleans (or 0/1), e.g.
            ``[1, 1, 1, 0, 0, 1]`` for the position and the local z rotation of a pose task.

    Raises:
        InvalidArgument: If the mask has the wrong length or selects no axis.
    """

    def __init__(self, task: Task, mask: Sequence[bool | int]) -> None:
        selection = np.asarray(mask)
        if selection.shape != (task.dim,) or not np.all(np.isin(selection, (0, 1))):
            raise InvalidArgument(
                f"a mask on the {task.kind} task needs {task.dim} entries of 0/1 (one per axis), "
                f"got {list(np.ravel(mask))}"
            )
        self.indices = np.flatnonzero(selection)
        if self.indices.size == 0:
            raise InvalidArgument("the mask selects no axis; set at least one entry to 1")
        self.task = task
        self.model = task.model
        self.frame_id = task.frame_id
        self.frame = task.frame
        self.mask = selection.astype(bool)
        self.dim = int(self.indices.size)
        self.value_size = task.value_size
        self.kind = task.kind
        inner_units = task.axis_units
        self.axis_units = None if inner_units is None else tuple(inner_units[i] for i in self.indices)
        # the inner task's facts, on the kept rows; world_position stays False (the status's reach
        # check is for unmasked tasks), and a masked Lie-group task has no error Jacobian
        self.has_derivatives = task.has_derivatives
        self.vector_error = task.vector_error
        self.pose_parts = task.pose_parts
        self.quaternions_at = task.quaternions_at  # a mask keeps the inner value whole

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """f(θ) and J(θ) of eqs. (8)-(9).

        The inner value, shape (value_size,), and the selected Jacobian rows S·J, shape (dim, nv).
        """
        x, jacobian = self.task.kinematics(data, q)
        return x, jacobian[self.indices]

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The selected axes S·e of the inner error of eq. (8), shape (dim,)."""
        return self.task.error(x_d, x)[self.indices]

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inner x ⊕ v with zeros on the masked-out axes."""
        full = np.zeros(self.task.dim)
        full[self.indices] = v
        return self.task.integrate(x, full)

    def error_jacobian(
        self, x_d: NDArray[np.float64], x: NDArray[np.float64], jacobian: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """−J' for a masked vector task, shape (dim, nv).

        Raises:
            NotImplementedError: For a masked Lie-group task (pose, orientation), whose error
                Jacobian mixes all rows of the inner Jacobian.
        """
        if not self.task.vector_error or type(self.task).error_jacobian is not Task.error_jacobian:
            raise NotImplementedError(
                f"the error Jacobian of a masked {self.task.kind} task needs the full inner Jacobian"
            )
        return -jacobian

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Selected rows of the inner ∂J/∂θ_i, shape (nv, dim, nv)."""
        return np.ascontiguousarray(self.task.jacobian_derivatives(data, q)[:, self.indices, :])

    def describe(self) -> dict[str, object]:
        """JSON-ready description, with the mask."""
        return {**self.task.describe(), "dim": self.dim, "mask": self.mask.astype(int).tolist()}
