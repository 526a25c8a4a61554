r"""Orientation task of a frame: x = the frame's rotation R ∈ SO(3), stored as a unit quaternion.

Frame convention (shared with :class:`~clik_pin.tasks.pose.PoseTask`): tangent vectors are
expressed in the *current frame* (body, ``pin.LOCAL``), i.e. R ⊕ ω = R·Exp(ω) and

.. math::
    e = R_d ⊖ R = \mathrm{Log}(R^\top R_d) \in ℝ^3,

the rotation vector [rad] that turns the current frame into the desired one, in the current
frame's axes. The task Jacobian is the angular part of the LOCAL frame Jacobian, so that
f(θ ⊕ δ) = f(θ) ⊕ J·δ + O(‖δ‖²), and the desired velocity Δx_d of a path is the desired
body angular velocity ω_d [rad/s] (in the desired frame's axes; at zero error they coincide).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import _core
from clik_pin.tasks.base import (
    Task,
    core_error,
    core_error_jacobian,
    core_integrate,
    core_jacobian_derivatives,
    core_kinematics,
    shape_of,
)


def quaternion_to_rotation(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix, shape (3, 3), of a quaternion stored as (qx, qy, qz, qw) (normalised here)."""
    quaternion = pin.Quaternion(np.asarray(x, dtype=float))
    quaternion.normalize()
    return quaternion.toRotationMatrix()


def rotation_to_quaternion(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (qx, qy, qz, qw), shape (4,), of a rotation matrix, with qw ≥ 0."""
    coeffs = np.array(pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs())
    return -coeffs if coeffs[3] < 0 else coeffs


class OrientationTask(Task):
    """Orientation of a frame, x ∈ SO(3) stored as a quaternion (qx, qy, qz, qw), dim 3 [rad].

    The error is ``log3(Rᵀ·R_d)`` and the Jacobian the angular rows of the ``pin.LOCAL``
    frame Jacobian (see the module docstring for the convention).
    """

    kind = "orientation"
    dim = 3
    value_size = 4
    axis_units = ("rad", "rad", "rad")
    core_kind = "orientation"
    has_derivatives = True
    vector_error = False
    world_position = False
    pose_parts = ("rotation",)
    quaternions_at = (0,)

    def core_function(self) -> Any:
        """The core's ``_core.OrientationTask`` on this task's frame."""
        return _core.OrientationTask(self.frame_id)

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics
    error = core_error
    integrate = core_integrate
    error_jacobian = core_error_jacobian
    jacobian_derivatives = core_jacobian_derivatives

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """R_off·R_start as a quaternion, shape (4,); the offset does not turn the frame."""
        return rotation_to_quaternion(pin.rpy.rpyToMatrix(*rpy) @ quaternion_to_rotation(start))

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pose's rotation as a quaternion, shape (4,)."""
        return rotation_to_quaternion(pin.rpy.rpyToMatrix(*rpy))

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """A ``pin.Quaternion`` or a 3×3 rotation matrix (:func:`clik_pin.poses.task_value`)."""
        return isinstance(target, pin.Quaternion) or shape_of(target) == (3, 3)
