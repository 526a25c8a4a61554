"""Centre-of-mass task: x = the world position of the robot's centre of mass (3D)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import _core
from clik_pin.exceptions import InvalidArgument
from clik_pin.tasks.base import Task, core_jacobian_derivatives, core_kinematics, require_degrees_of_freedom


class CenterOfMassTask(Task):
    """World position of the centre of mass c(θ) ∈ ℝ³ [m], with its Jacobian J_c (nv columns).

    Pinocchio's ``centerOfMass`` and ``jacobianCenterOfMass`` (one pass gives both). The task has
    no frame of its own: :attr:`frame` is ``"com"`` and :attr:`frame_id` the universe frame, 0.
    Its Jacobian derivatives (Newton, Theorem 1) are the mass-weighted ones of each body's centre
    c_j, a point of joint j's frame at lever r_j (world axes): J_{c_j} = Jv_j − [r_j]×Jω_j, so
    ∂_k J_{c_j} = ∂_k Jv_j − [ω_{j,k} × r_j]×Jω_j − [r_j]×∂_k Jω_j, with ω_{j,k} = Jω_j[:, k] and the
    joint Jacobians and their derivatives in ``pin.LOCAL_WORLD_ALIGNED``.
    """

    kind = "com"
    dim = 3
    value_size = 3
    axis_units = ("m", "m", "m")
    core_kind = "com"
    has_derivatives = True
    vector_error = True
    pose_parts = ("position",)
    quaternions_at = ()

    def core_function(self) -> Any:
        """The core's ``_core.CenterOfMassTask``."""
        return _core.CenterOfMassTask()

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics
    jacobian_derivatives = core_jacobian_derivatives

    def __init__(self, model: pin.Model, frame: str | int | None = None) -> None:
        require_degrees_of_freedom(model)
        total = sum(model.inertias[j].mass for j in range(1, model.njoints))
        if not total > 0.0:
            name = getattr(model, "name", "") or "the model"
            raise InvalidArgument(
                f"{name} has no mass (every body's mass is {total:g}): a centre-of-mass task needs the bodies' "
                "inertials; give a URDF with <inertial> masses, or track a frame instead"
            )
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

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"task": self.kind, "frame": self.frame, "dim": self.dim}
