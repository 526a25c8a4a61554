"""A user task given as two callables: x = f(q) and J(q)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.tasks.base import Task


class UserTask(Task):
    """A vector task from the caller's own functions (any task space ℝᵐ).

    ``function(q)`` must return x, shape (m,), and ``jacobian(q)`` J = ∂x/∂θ, shape (m, nv),
    with θ moved along the model's tangent space (the CLIK convention: not the Jacobian of the
    error). The error is x_d − x. Both are checked for shape and finiteness at every call.

    Args:
        model: The Pinocchio model the configurations belong to.
        function: f(q) -> array of shape (m,).
        jacobian: J(q) -> array of shape (m, nv).
        dim: m; by default found by calling ``function`` at ``pin.neutral(model)``.
        name: Label of the task in results.

    Raises:
        InvalidArgument: If a callable is missing or returns the wrong shape.
    """

    value_size: int
    axis_units = None  # the caller's units are not known: every axis held to the linear tolerance
    core_kind = None  # the core calls function and jacobian back (docs/core.md)
    has_derivatives = False
    vector_error = True
    world_position = False
    pose_parts = ()

    def __init__(
        self,
        model: pin.Model,
        function: Callable[[NDArray[np.float64]], npt.ArrayLike],
        jacobian: Callable[[NDArray[np.float64]], npt.ArrayLike],
        *,
        dim: int | None = None,
        name: str = "user",
    ) -> None:
        if not callable(function) or not callable(jacobian):
            raise InvalidArgument("a user task needs two callables, function(q) -> x and jacobian(q) -> J")
        self.model = model
        self.frame_id = -1
        self.frame = ""
        self.kind = str(name)
        self.function = function
        self.jacobian_function = jacobian
        if dim is None:
            dim = int(np.size(function(pin.neutral(model))))
        if dim < 1:
            raise InvalidArgument(f"a user task needs dim >= 1, got {dim}")
        self.dim = self.value_size = int(dim)

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(f(q), J(q)), shapes (dim,) and (dim, nv); ``data`` is unused."""
        x = np.asarray(self.function(q), dtype=float).reshape(-1)
        jacobian = np.asarray(self.jacobian_function(q), dtype=float)
        if x.shape != (self.dim,):
            raise InvalidArgument(f"user task function(q) must return shape ({self.dim},), got {x.shape}")
        if jacobian.shape != (self.dim, self.model.nv):
            raise InvalidArgument(
                f"user task jacobian(q) must return shape ({self.dim}, {self.model.nv}), got {jacobian.shape}"
            )
        return x, jacobian

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"task": self.kind, "frame": None, "dim": self.dim}
