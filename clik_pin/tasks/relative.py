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
from clik_pin.robot import resolve_frame
from clik_pin.tasks.base import Task, core_jacobian_derivatives, core_kinematics
from clik_pin.tasks.pose import PoseTask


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

    # what the kind computes, on the core (plainly: clik_pin.reference.tasks)
    kinematics = core_kinematics
    jacobian_derivatives = core_jacobian_derivatives

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Start + offset (in B's axes), shape (3,) [m]."""
        return start + offset
