"""The task interface: the map θ ↦ x = f(θ) and its task Jacobian J(θ) (paper, Section 2)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.robot import resolve_frame


def require_degrees_of_freedom(model: pin.Model) -> None:
    """Refuse a model without degrees of freedom before any Pinocchio call on it.

    Pinocchio's frame Jacobians of a model with ``nv == 0`` (no joint, or only fixed joints)
    write out of bounds and crash the interpreter, so every task checks this first.

    Raises:
        InvalidArgument: If ``model`` is not a Pinocchio model or has ``nv == 0``.
    """
    nv = getattr(model, "nv", None)
    if not isinstance(nv, int):
        raise InvalidArgument(f"a task needs a pinocchio.Model, got {type(model).__name__}")
    if nv < 1:
        name = getattr(model, "name", "")
        who = f"robot {name!r}" if name else "the model"
        raise InvalidArgument(
            f"{who} has no degrees of freedom (nv = 0: no joint, or only fixed joints); "
            "CLIK needs at least one movable joint: give a robot with revolute or prismatic joints"
        )


def local_frame_kinematics(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int
) -> tuple[pin.SE3, NDArray[np.float64]]:
    """World placement of a frame and its 6×nv Jacobian in ``pin.LOCAL``, from one joint pass.

    pin 4.1's ``computeFrameJacobian(..., LOCAL)`` leaves ``data.oMi``/``data.oMf`` stale, so
    this runs the joint pass (forward kinematics and joint Jacobians) and reads the frame from it.

    Raises:
        InvalidArgument: If the model has no degrees of freedom (Pinocchio would crash).
    """
    require_degrees_of_freedom(model)
    pin.computeJointJacobians(model, data, q)
    placement = pin.updateFramePlacement(model, data, frame_id)
    return placement, pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)


class Task(ABC):
    """A task: forward kinematics into the task space and its Jacobian.

    Subclasses set :attr:`dim` (the dimension of the task space, i.e. of task errors and
    velocities) and :attr:`value_size` (the length of the stored task value x, which equals
    ``dim`` for vector-valued tasks and is larger for tasks on a Lie group, e.g. a pose stored
    as position and quaternion), and implement :meth:`kinematics`.

    The CLIK convention is used throughout: :meth:`jacobian` is ∂x/∂θ (not the Jacobian of the
    error, as in pink or mink), and :meth:`error` is e = x_d ⊖ x.

    Attributes:
        model: The Pinocchio model.
        frame: Name of the task frame.
        frame_id: Index of the task frame in ``model.frames``.
    """

    dim: int
    value_size: int
    kind: str

    def __init__(self, model: pin.Model, frame: str | int) -> None:
        require_degrees_of_freedom(model)
        self.model = model
        self.frame_id = resolve_frame(model, frame)
        self.frame = model.frames[self.frame_id].name

    @abstractmethod
    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One kinematics pass: the task value and the task Jacobian at ``q``.

        Args:
            data: Workspace for ``model`` (modified).
            q: Configuration, shape (nq,).

        Returns:
            ``(x, J)``: task value, shape (value_size,), and task Jacobian, shape (dim, nv).
        """

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂J/∂θ_i for every tangent direction i (Theorem 1's ν, eq. 16; Newton's eq. 26).

        Args:
            data: Workspace for ``model`` (modified).
            q: Configuration, shape (nq,).

        Returns:
            Array of shape (nv, dim, nv) whose ``[i]`` is ∂J/∂θ_i.

        Raises:
            NotImplementedError: If the task does not provide them.
        """
        raise NotImplementedError(f"the {self.kind} task does not provide Jacobian derivatives")

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task error e = x_d ⊖ x, shape (dim,); plain difference for vector tasks."""
        return x_d - x

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """X ⊕ v, the inverse of :meth:`error`: ``error(integrate(x, v), x) == v``.

        Args:
            x: Task value, shape (value_size,).
            v: Task-space displacement, shape (dim,).

        Returns:
            The displaced task value, shape (value_size,); x + v for vector tasks.
        """
        return x + v

    def error_jacobian(
        self, x_d: NDArray[np.float64], x: NDArray[np.float64], jacobian: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """∂e/∂θ of the error e(θ) = x_d ⊖ f(θ) at fixed x_d, shape (dim, nv).

        −J for vector tasks; tasks on a Lie group add the derivative of their log map
        (e.g. ``-Jlog6(E)·Ad(E⁻¹)·J``). Newton solvers need it for ∂t/∂θ = α·∂e/∂θ.

        Args:
            x_d: Desired task value, shape (value_size,).
            x: Task value f(θ), shape (value_size,).
            jacobian: Task Jacobian J(θ), shape (dim, nv).
        """
        return -jacobian

    def value(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task value x = f(q), shape (value_size,)."""
        return self.kinematics(data, q)[0]

    def describe(self) -> dict[str, object]:
        """JSON-ready description of the task."""
        return {"task": self.kind, "frame": self.frame, "dim": self.dim}
