"""Centre-of-mass task: x = the world position of the robot's centre of mass (3D)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.tasks.base import Task, require_degrees_of_freedom


class CenterOfMassTask(Task):
    """World position of the centre of mass c(θ) ∈ ℝ³ [m], with its Jacobian J_c (nv columns).

    Pinocchio's ``centerOfMass`` and ``jacobianCenterOfMass`` (one pass gives both). The task has
    no frame of its own: :attr:`frame` is ``"com"`` and :attr:`frame_id` the universe frame, 0.
    It gives no Jacobian derivatives, so Newton refuses it (use quasi-Newton or Algorithm 1).
    """

    kind = "com"
    dim = 3
    value_size = 3
    axis_units = ("m", "m", "m")
    core_kind = "com"
    has_derivatives = False
    vector_error = True
    pose_parts = ("position",)

    def __init__(self, model: pin.Model, frame: str | int | None = None) -> None:
        require_degrees_of_freedom(model)
        self.model = model
        self.frame_id = 0
        self.frame = "com"

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Start + offset, shape (3,) [m]; a rotation does not move the centre of mass's target."""
        return start + offset

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pose's position, shape (3,) [m]."""
        return np.array(position, dtype=float)

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Centre of mass, shape (3,) [m], and its Jacobian, shape (3, nv) [m/rad]."""
        jacobian = pin.jacobianCenterOfMass(self.model, data, q, False)
        return data.com[0].copy(), np.array(jacobian)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"task": self.kind, "frame": self.frame, "dim": self.dim}
