"""Planar tasks for arms moving in the world xy-plane: position (x, y) and pose (x, y, yaw)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clik_pin.bound import _core
from clik_pin.tasks.base import Task, core_error, core_integrate, core_kinematics


def wrap_angle(angle: NDArray[np.float64] | float) -> NDArray[np.float64] | float:
    """Angle(s) wrapped to [−π, π) [rad]."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


class PlanarPositionTask(Task):
    """World (x, y) of a frame origin [m], with the x and y rows of the world-aligned linear Jacobian."""

    kind = "planar-position"
    dim = 2
    value_size = 2
    axis_units = ("m", "m")
    core_kind = "planar-position"
    has_derivatives = False
    vector_error = True
    world_position = False
    pose_parts = ("position",)
    quaternions_at = ()

    def core_function(self) -> Any:
        """The core's ``_core.PlanarPositionTask`` on this task's frame."""
        return _core.PlanarPositionTask(self.frame_id)

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """(x + dx, y + dy), shape (2,) [m]."""
        return start + offset[:2]

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The pose's (x, y), shape (2,) [m]."""
        return np.array(position[:2], dtype=float)

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """False: a plain (2,) array."""
        return False

class PlanarPoseTask(Task):
    """World (x, y) of a frame origin [m] and the yaw of its x axis [rad].

    yaw = atan2(R₁₀, R₀₀), the heading of the frame's x axis projected on the world xy-plane.
    Its Jacobian row is exact for any motion (not only planar ones): with r = R[:, 0] and the
    world angular velocity ω, d(yaw)/dt = ω_z − r_z·(r_x ω_x + r_y ω_y)/(r_x² + r_y²). The yaw
    error is wrapped to [−π, π), and yaw is undefined when the x axis is vertical.
    """

    kind = "planar-pose"
    dim = 3
    value_size = 3
    axis_units = ("m", "m", "rad")
    core_kind = "planar-pose"
    has_derivatives = False
    vector_error = True
    world_position = False
    pose_parts = ("position", "rotation")
    quaternions_at = ()  # yaw, an angle

    def core_function(self) -> Any:
        """The core's ``_core.PlanarPoseTask`` on this task's frame."""
        return _core.PlanarPoseTask(self.frame_id)

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics
    error = core_error
    integrate = core_integrate

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """(x + dx, y + dy, wrap(yaw + rz)), shape (3,): only the rotation about world z turns the heading."""
        return np.array([start[0] + offset[0], start[1] + offset[1], wrap_angle(start[2] + rpy[2])])

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """(x, y, rz), shape (3,): the pose's yaw is its rotation about world z [rad]."""
        return np.array([position[0], position[1], rpy[2]], dtype=float)

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """False: a plain (3,) array."""
        return False
