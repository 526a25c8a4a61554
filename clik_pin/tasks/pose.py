r"""Pose task of a frame: x = the frame placement M ∈ SE(3), stored as position + quaternion.

Frame convention (shared with :class:`~clik_pin.tasks.orientation.OrientationTask`):
tangent vectors ("twists") are expressed in the *current frame* (body, ``pin.LOCAL``),
ordered (linear v [m], angular ω [rad]) as in Pinocchio's ``Motion``. Thus M ⊕ ξ = M·Exp(ξ)
and the error is

.. math::
    e = M_d ⊖ M = \mathrm{log6}(M^{-1} M_d) \in ℝ^6,

the twist that moves the current frame onto the desired one in unit time, in current-frame
coordinates. The task Jacobian is the LOCAL frame Jacobian ``J``, so that
f(θ ⊕ δ) = f(θ) ⊕ J·δ + O(‖δ‖²); the derivative of the error (for Newton solvers) is
∂e/∂θ = −Jlog6(E)·Ad(E⁻¹)·J with E = M⁻¹M_d. A path's Δx_d is the desired body twist
(M_d⁻¹·Ṁ_d, in the desired frame), which equals the twist in the current frame when the
error is zero; so eq. (8) reads t = Δx_d + α·log6(M⁻¹M_d).

The value x is stored as (x, y, z, qx, qy, qz, qw), ``value_size`` 7 (``pin.SE3ToXYZQUAT``).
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
from clik_pin.tasks.orientation import quaternion_to_rotation, rotation_to_quaternion


def pose_to_se3(x: NDArray[np.float64]) -> pin.SE3:
    """``pin.SE3`` of a pose stored as (x, y, z, qx, qy, qz, qw); the quaternion is normalised."""
    x = np.array(x, dtype=float)
    x[3:] /= np.linalg.norm(x[3:])
    return pin.XYZQUATToSE3(x)


def se3_to_pose(placement: pin.SE3) -> NDArray[np.float64]:
    """(x, y, z, qx, qy, qz, qw), shape (7,), of a ``pin.SE3``, with qw ≥ 0."""
    x = np.array(pin.SE3ToXYZQUAT(placement))
    if x[6] < 0:
        x[3:] = -x[3:]
    return x


class PoseTask(Task):
    """Placement of a frame, x ∈ SE(3) stored as (position [m], quaternion), dim 6.

    Error ``log6(M⁻¹·M_d)`` (linear [m], angular [rad]) and the ``pin.LOCAL`` frame
    Jacobian (see the module docstring for the convention).
    """

    kind = "pose"
    dim = 6
    value_size = 7
    axis_units = ("m", "m", "m", "rad", "rad", "rad")
    core_kind = "pose"
    has_derivatives = True
    vector_error = False
    world_position = True
    pose_parts = ("position", "rotation")
    quaternions_at = (3,)

    def core_function(self) -> Any:
        """The core's ``_core.PoseTask`` on this task's frame."""
        return _core.PoseTask(self.frame_id)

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
        """(p_start + offset, R_off·R_start as a quaternion), shape (7,)."""
        rotation = pin.rpy.rpyToMatrix(*rpy) @ quaternion_to_rotation(start[3:])
        return np.concatenate([start[:3] + offset, rotation_to_quaternion(rotation)])

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """(position, quaternion of the rotation), shape (7,)."""
        return np.concatenate([np.asarray(position, dtype=float), rotation_to_quaternion(pin.rpy.rpyToMatrix(*rpy))])

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """A ``pin.SE3``, a 4×4 homogeneous matrix or a (position, rotation) pair (as ``poses.pose_array`` reads)."""
        pair = isinstance(target, tuple) and len(target) == 2
        return pair or isinstance(target, pin.SE3) or shape_of(target) == (4, 4)
