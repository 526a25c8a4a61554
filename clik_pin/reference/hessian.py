"""Derivatives of frame Jacobians from Pinocchio's kinematic Hessian (used by Theorem 1 and Newton).

Pinocchio 4.1's Python binding returns ``getFrameKinematicHessian`` as a (6, nv, nv) array
whose memory is laid out column-major while NumPy reads it row-major; :func:`frame_jacobian_derivatives`
reorders it so that ``out[:, :, i]`` is ∂J/∂q_i, checked against finite differences in the tests.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


def frame_jacobian_derivatives(
    model: pin.Model,
    data: pin.Data,
    q: NDArray[np.float64],
    frame_id: int,
    reference_frame: pin.ReferenceFrame = pin.LOCAL_WORLD_ALIGNED,
) -> NDArray[np.float64]:
    """∂J/∂q_i of the 6×nv frame Jacobian in ``reference_frame``, for every tangent direction i.

    The derivative is along the tangent space: ∂J/∂q_i = d/dε J(q ⊕ ε e_i) at ε = 0.

    Args:
        model: The model.
        data: Its workspace (modified: joint Jacobians, placements and Hessians are computed).
        q: Configuration, shape (nq,).
        frame_id: Frame index.
        reference_frame: Frame the Jacobian is expressed in.

    Returns:
        Array of shape (6, nv, nv) whose ``[:, :, i]`` is ∂J/∂q_i.
    """
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointKinematicHessians(model, data, q)
    raw = pin.getFrameKinematicHessian(model, data, frame_id, reference_frame)
    return np.reshape(np.asarray(raw).ravel(order="C"), raw.shape, order="F")


def joint_jacobian_derivatives(
    model: pin.Model, data: pin.Data, joint_id: int, reference_frame: pin.ReferenceFrame
) -> NDArray[np.float64]:
    """∂J/∂q_i of joint ``joint_id``'s 6×nv Jacobian, shape (6, nv, nv), ``[:, :, i]`` = ∂J/∂q_i.

    Reads what :func:`pin.computeJointKinematicHessians` left in ``data`` (call it first), reordered
    as :func:`frame_jacobian_derivatives` does.
    """
    raw = pin.getJointKinematicHessian(model, data, joint_id, reference_frame)
    return np.reshape(np.asarray(raw).ravel(order="C"), raw.shape, order="F")
