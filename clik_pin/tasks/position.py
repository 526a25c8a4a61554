"""Position task of a frame: x = world position of the frame origin (3D)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from clik_pin.bound import _core
from clik_pin.tasks.base import Task, core_jacobian_derivatives, core_kinematics


class PositionTask(Task):
    """World position of a frame, x ∈ ℝ³ [m], with the world-aligned linear Jacobian.

    The Jacobian is the linear part of the frame Jacobian in ``pin.LOCAL_WORLD_ALIGNED``:
    the velocity of the frame origin, expressed in world axes, J ∈ ℝ^{3×nv} [m/rad].
    One call of ``pin.computeFrameJacobian`` gives both the placement and the Jacobian.
    """

    kind = "position"
    dim = 3
    value_size = 3
    axis_units = ("m", "m", "m")
    core_kind = "position"
    has_derivatives = True
    vector_error = True
    world_position = True
    pose_parts = ("position",)
    quaternions_at = ()

    def core_function(self) -> Any:
        """The core's ``_core.PositionTask`` on this task's frame."""
        return _core.PositionTask(self.frame_id)

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics
    jacobian_derivatives = core_jacobian_derivatives

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Start + offset, shape (3,) [m]; the rotation does not move the origin."""
        return start + offset

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pose's position, shape (3,) [m]."""
        return np.array(position, dtype=float)

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """False: a position target is a plain (3,) array (a ``pin.SE3`` is refused, naming its translation)."""
        return False
