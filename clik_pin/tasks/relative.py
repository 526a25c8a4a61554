r"""Relative tasks: the placement of frame A in frame B, M = ᴼM_B⁻¹·ᴼM_A (two hands on one object).

The relative motion's twist in A's own axes is V_A − Ad(M⁻¹)·V_B, so the task Jacobian of the
relative pose is J = J_A − Ad(M⁻¹)·J_B with J_A, J_B the ``pin.LOCAL`` frame Jacobians; error,
⊕ and the error Jacobian are the pose task's (:mod:`clik_pin.tasks.pose`), in M's frame. The
relative position p = R_Bᵀ(p_A − p_B), [m] in B's axes, has ṗ = R_M·v, so J = R_M·J[:3].
Moving both frames together by one rigid motion leaves M, and so the error, unchanged.

Jacobian derivatives (Newton, Theorem 1): with N = M⁻¹, dN = N·(V_B − Ad(M)·V_A)^, so
∂_k Ad(N) = Ad(N)·ad(u_k), u_k = J_B[:, k] − Ad(M)·J_A[:, k], and
∂_k J = ∂_k J_A − Ad(N)·(ad(u_k)·J_B + ∂_k J_B); for the position, ∂_k(R_M·J[:3]) =
R_M·([ω_k]×·J[:3] + ∂_k J[:3]) with ω_k = J[3:, k].
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import _core
from clik_pin.exceptions import InvalidArgument
from clik_pin.hessian import frame_jacobian_derivatives
from clik_pin.robot import resolve_frame
from clik_pin.tasks.base import Task
from clik_pin.tasks.pose import PoseTask, se3_to_pose


def relative_kinematics(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int, reference_id: int
) -> tuple[pin.SE3, NDArray[np.float64]]:
    """M = ᴼM_B⁻¹·ᴼM_A and its LOCAL Jacobian J_A − Ad(M⁻¹)·J_B, shape (6, nv), from one joint pass."""
    pin.computeJointJacobians(model, data, q)
    placement = pin.updateFramePlacement(model, data, frame_id)
    reference = pin.updateFramePlacement(model, data, reference_id)
    relative = reference.actInv(placement)
    jacobian_a = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)
    jacobian_b = pin.getFrameJacobian(model, data, reference_id, pin.LOCAL)
    return relative, jacobian_a - relative.inverse().action @ jacobian_b


def relative_jacobian_derivatives(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64], frame_id: int, reference_id: int
) -> tuple[pin.SE3, NDArray[np.float64], NDArray[np.float64]]:
    """M, its LOCAL Jacobian J (6, nv) and ∂J/∂θ_k, shape (nv, 6, nv) (see the module docstring)."""
    relative, jacobian = relative_kinematics(model, data, q, frame_id, reference_id)
    hessian_a = frame_jacobian_derivatives(model, data, q, frame_id, pin.LOCAL)
    hessian_b = frame_jacobian_derivatives(model, data, q, reference_id, pin.LOCAL)
    jacobian_a = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL)
    jacobian_b = pin.getFrameJacobian(model, data, reference_id, pin.LOCAL)
    inverse_action, action = relative.inverse().action, relative.action
    out = np.empty((model.nv, 6, model.nv))
    for k in range(model.nv):
        u = pin.Motion(jacobian_b[:, k] - action @ jacobian_a[:, k]).action
        out[k] = hessian_a[:, :, k] - inverse_action @ (u @ jacobian_b + hessian_b[:, :, k])
    return relative, jacobian, out


class _Relative:
    """Frame B of a relative task (``relative_to``, not frame A): built, checked and described once."""

    def __init__(self, model: pin.Model, frame: str | int, relative_to: str | int) -> None:
        Task.__init__(cast(Task, self), model, frame)
        self.reference_id = resolve_frame(model, relative_to)
        self.relative_to = model.frames[self.reference_id].name
        if self.reference_id == self.frame_id:  # type: ignore[attr-defined]
            raise InvalidArgument(
                f"a relative task needs two frames, got {self.relative_to!r} twice: relative_to names frame B, "
                "the one frame A is placed in"
            )

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {**Task.describe(cast(Task, self)), "relative_to": self.relative_to}


class RelativePoseTask(_Relative, PoseTask):
    """Pose of ``frame`` in ``relative_to``, stored as (position [m], quaternion), dim 6.

    Args:
        model: The Pinocchio model.
        frame: Frame A (name or index).
        relative_to: Frame B (name or index), not A.
    """

    kind = "relative-pose"
    core_kind = "relative-pose"
    has_derivatives = True
    world_position = False

    def core_function(self) -> Any:
        """The core's ``_core.RelativePoseTask`` on frame A (``frame_id``) and frame B (``reference_id``)."""
        return _core.RelativePoseTask(self.frame_id, self.reference_id)

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """M as (position, quaternion), shape (7,), and J_A − Ad(M⁻¹)·J_B, shape (6, nv)."""
        relative, jacobian = relative_kinematics(self.model, data, q, self.frame_id, self.reference_id)
        return se3_to_pose(relative), jacobian

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂J/∂θ_k of J_A − Ad(M⁻¹)·J_B, shape (nv, 6, nv)."""
        return relative_jacobian_derivatives(self.model, data, q, self.frame_id, self.reference_id)[2]


class RelativePositionTask(_Relative, Task):
    """Position of ``frame``'s origin in ``relative_to``'s axes, x = R_Bᵀ(p_A − p_B) [m].

    Args:
        model: The Pinocchio model.
        frame: Frame A (name or index).
        relative_to: Frame B (name or index), not A.
    """

    kind = "relative-position"
    dim = 3
    value_size = 3
    axis_units = ("m", "m", "m")
    core_kind = "relative-position"
    has_derivatives = True
    vector_error = True
    pose_parts = ("position",)
    quaternions_at = ()

    def core_function(self) -> Any:
        """The core's ``_core.RelativePositionTask`` on frame A (``frame_id``) and frame B (``reference_id``)."""
        return _core.RelativePositionTask(self.frame_id, self.reference_id)

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Start + offset (in B's axes), shape (3,) [m]."""
        return start + offset

    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """R_Bᵀ(p_A − p_B), shape (3,) [m], and R_M·(J_A − Ad(M⁻¹)·J_B)[:3], shape (3, nv)."""
        relative, jacobian = relative_kinematics(self.model, data, q, self.frame_id, self.reference_id)
        return np.array(relative.translation), relative.rotation @ jacobian[:3]

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂_k(R_M·J[:3]) = R_M·([ω_k]×·J[:3] + ∂_k J[:3]), shape (nv, 3, nv)."""
        relative, jacobian, derivatives = relative_jacobian_derivatives(
            self.model, data, q, self.frame_id, self.reference_id)
        rotation = relative.rotation
        return np.stack([rotation @ (pin.skew(jacobian[3:, k]) @ jacobian[:3] + derivatives[k, :3])
                         for k in range(self.model.nv)])
