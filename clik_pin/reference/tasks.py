r"""The tasks, plainly: f(θ), J(θ), the error x_d ⊖ f(θ) of eq. (8), x ⊕ v, ∂e/∂θ and ∂J/∂θ_i per kind.

The reference of ``src/clik_core/tasks.hpp``. The task classes (:mod:`clik_pin.tasks`) hold what
each kind is and compute on the core; this module computes the same with Pinocchio's Python
functions, one kind per function, for the tests to hold the core against. A task the core does not
compute (a user's task) is called as it is; a mask and a stack combine their members' numbers
here as the core does.

Frame conventions (as in the kinds' docstrings): a position is the world position of the frame
origin with the ``LOCAL_WORLD_ALIGNED`` linear Jacobian; an orientation and a pose are on SO(3)
and SE(3) with tangent vectors in the current frame (``pin.LOCAL``): R ⊕ ω = R·Exp(ω),
e = Log(Rᵀ·R_d); M ⊕ ξ = M·Exp(ξ), e = log6(M⁻¹·M_d). Values: a quaternion is (qx, qy, qz, qw)
with qw ≥ 0, a pose (x, y, z, qx, qy, qz, qw).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.reference.hessian import frame_jacobian_derivatives, joint_jacobian_derivatives
from clik_pin.tasks import MaskedTask, Task, TaskStack, core_kind_of
from clik_pin.tasks.base import require_degrees_of_freedom
from clik_pin.tasks.orientation import quaternion_to_rotation, rotation_to_quaternion
from clik_pin.tasks.planar import wrap_angle
from clik_pin.tasks.pose import pose_to_se3, se3_to_pose

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


# ----------------------------------------------------------------------------- any task


def kinematics(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """f(θ), shape (value_size,), and J(θ), shape (dim, nv), of eqs. (8)-(9), in one pass.

    Args:
        task: Any task.
        data: Workspace for ``task.model`` (modified).
        q: θ, shape (nq,).
    """
    if isinstance(task, TaskStack):
        x, jacobian = np.empty(task.value_size), np.empty((task.dim, task.model.nv))
        for member in task.members:
            x[member.values], jacobian[member.rows] = kinematics(member.task, data, q)
        return x, jacobian
    if isinstance(task, MaskedTask):
        x, jacobian = kinematics(task.task, data, q)
        return x, jacobian[task.indices]
    kind = core_kind_of(type(task))
    if kind is None:
        return task.kinematics(data, q)
    require_degrees_of_freedom(task.model)
    return _KINEMATICS[kind](task, data, q)


def error(task: Task, x_d: Vector, x: Vector) -> Vector:
    """The error x_d ⊖ f(θ) of eq. (8), shape (dim,): the plain difference on a vector task."""
    if isinstance(task, TaskStack):
        return np.concatenate([error(m.task, x_d[m.values], x[m.values]) for m in task.members])
    if isinstance(task, MaskedTask):
        return error(task.task, x_d, x)[task.indices]
    kind = core_kind_of(type(task))
    if kind is None:
        return np.asarray(task.error(x_d, x), dtype=float)
    x_d, x = np.asarray(x_d, dtype=float), np.asarray(x, dtype=float)
    if kind == "orientation":
        return np.array(pin.log3(quaternion_to_rotation(x).T @ quaternion_to_rotation(x_d)))  # Log(Rᵀ·R_d)
    if kind in ("pose", "relative-pose"):
        return np.array(pin.log6(pose_to_se3(x).actInv(pose_to_se3(x_d))).vector)  # log6(M⁻¹·M_d)
    difference = x_d - x
    if kind == "planar-pose":
        difference[2] = wrap_angle(difference[2])
    return difference


def integrate(task: Task, x: Vector, v: Vector) -> Vector:
    """The displaced value x ⊕ v, shape (value_size,): the inverse of :func:`error`.

    ``error(task, integrate(task, x, v), x) == v``.
    """
    if isinstance(task, TaskStack):
        return np.concatenate([integrate(m.task, x[m.values], v[m.rows]) for m in task.members])
    if isinstance(task, MaskedTask):
        full = np.zeros(task.task.dim)
        full[task.indices] = v
        return integrate(task.task, x, full)
    kind = core_kind_of(type(task))
    if kind is None:
        return np.asarray(task.integrate(x, v), dtype=float)
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    if kind == "orientation":
        return rotation_to_quaternion(quaternion_to_rotation(x) @ pin.exp3(v))  # R·Exp(ω)
    if kind in ("pose", "relative-pose"):
        return se3_to_pose(pose_to_se3(x) * pin.exp6(v))  # M·Exp(ξ)
    moved = x + v
    if kind == "planar-pose":
        moved[2] = wrap_angle(moved[2])
    return moved


def error_jacobian(task: Task, x_d: Vector, x: Vector, jacobian: Matrix) -> Matrix:
    """∂e/∂θ of e(θ) = x_d ⊖ f(θ) at fixed x_d, shape (dim, nv): −J on a vector task (Newton's ∂t/∂θ = α·∂e/∂θ).

    On SO(3) −Jlog3(E)·Eᵀ·J with E = Rᵀ·R_d; on SE(3) −Jlog6(E)·Ad(E⁻¹)·J with E = M⁻¹·M_d.

    Raises:
        NotImplementedError: For a masked Lie-group task, whose error Jacobian mixes every row of
            the inner Jacobian.
    """
    if isinstance(task, TaskStack):
        return np.vstack([error_jacobian(m.task, x_d[m.values], x[m.values], jacobian[m.rows])
                          for m in task.members])
    if isinstance(task, MaskedTask):
        if not task.task.vector_error or type(task.task).error_jacobian is not Task.error_jacobian:
            raise NotImplementedError(
                f"the error Jacobian of a masked {task.task.kind} task needs the full inner Jacobian"
            )
        return -jacobian
    kind = core_kind_of(type(task))
    if kind is None:
        return np.asarray(task.error_jacobian(x_d, x, jacobian), dtype=float)
    if kind == "orientation":
        relative = quaternion_to_rotation(x).T @ quaternion_to_rotation(x_d)
        return -pin.Jlog3(relative) @ relative.T @ jacobian
    if kind in ("pose", "relative-pose"):
        placement = pose_to_se3(x).actInv(pose_to_se3(x_d))
        return -pin.Jlog6(placement) @ placement.inverse().action @ jacobian
    return -jacobian


def jacobian_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J/∂θ_i for every tangent direction i (Theorem 1's ν, eq. 16; Newton's eq. 26), shape (nv, dim, nv).

    Raises:
        NotImplementedError: For a task without them (the planar kinds, a user task that gives none).
    """
    if isinstance(task, TaskStack):
        missing = [m.name for m in task.members if not m.task.has_derivatives]
        if missing:
            raise NotImplementedError(f"the stack's task {missing[0]!r} does not provide Jacobian derivatives")
        return np.concatenate([jacobian_derivatives(m.task, data, q) for m in task.members], axis=1)
    if isinstance(task, MaskedTask):
        return np.ascontiguousarray(jacobian_derivatives(task.task, data, q)[:, task.indices, :])
    kind = core_kind_of(type(task))
    if kind is None:
        return np.asarray(task.jacobian_derivatives(data, q), dtype=float)
    if kind not in _DERIVATIVES:
        raise NotImplementedError(f"the {task.kind} task does not provide Jacobian derivatives")
    require_degrees_of_freedom(task.model)
    return _DERIVATIVES[kind](task, data, q)


# ----------------------------------------------------------------------------- the kinds


def _local_frame(task: Task, data: pin.Data, q: Vector, frame_id: int) -> tuple[pin.SE3, Matrix]:
    """World placement of a frame and its 6×nv ``pin.LOCAL`` Jacobian, from one joint pass.

    pin 4.1's ``computeFrameJacobian(..., LOCAL)`` leaves ``data.oMi``/``data.oMf`` stale, so this
    runs the joint pass (forward kinematics and joint Jacobians) and reads the frame from it.
    """
    pin.computeJointJacobians(task.model, data, q)
    placement = pin.updateFramePlacement(task.model, data, frame_id)
    return placement, pin.getFrameJacobian(task.model, data, frame_id, pin.LOCAL)


def _position(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """World position of the frame origin, (3,) [m], and the ``LOCAL_WORLD_ALIGNED`` linear Jacobian, (3, nv)."""
    jacobian = pin.computeFrameJacobian(task.model, data, q, task.frame_id, pin.LOCAL_WORLD_ALIGNED)
    return data.oMf[task.frame_id].translation.copy(), jacobian[:3]


def _orientation(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """The frame's quaternion, (4,), and its ``LOCAL`` angular Jacobian, (3, nv) [rad/rad]."""
    placement, jacobian = _local_frame(task, data, q, task.frame_id)
    return rotation_to_quaternion(placement.rotation), jacobian[3:]


def _pose(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """The frame's pose, (7,), and its ``LOCAL`` Jacobian, (6, nv)."""
    placement, jacobian = _local_frame(task, data, q, task.frame_id)
    return se3_to_pose(placement), jacobian


def _planar_position(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """World (x, y) of the frame origin, (2,) [m], and its rows of the world-aligned Jacobian, (2, nv)."""
    jacobian = pin.computeFrameJacobian(task.model, data, q, task.frame_id, pin.LOCAL_WORLD_ALIGNED)
    return data.oMf[task.frame_id].translation[:2].copy(), jacobian[:2]


def _planar_pose(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """(x, y, yaw), (3,), with yaw = atan2(R₁₀, R₀₀), and its exact Jacobian, (3, nv).

    With r = R[:, 0] and the world angular velocity ω: d(yaw)/dt = ω_z − r_z·(r_x ω_x + r_y ω_y)/(r_x² + r_y²).
    """
    jacobian = pin.computeFrameJacobian(task.model, data, q, task.frame_id, pin.LOCAL_WORLD_ALIGNED)
    placement = data.oMf[task.frame_id]
    rx, ry, rz = placement.rotation[:, 0]
    yaw_row = jacobian[5] - rz * (rx * jacobian[3] + ry * jacobian[4]) / (rx * rx + ry * ry)
    x = np.array([placement.translation[0], placement.translation[1], math.atan2(ry, rx)])
    return x, np.vstack([jacobian[:2], yaw_row])


def _center_of_mass(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """The centre of mass, (3,) [m], and its Jacobian, (3, nv) [m/rad] (``pin.jacobianCenterOfMass``)."""
    jacobian = pin.jacobianCenterOfMass(task.model, data, q, False)
    return data.com[0].copy(), np.array(jacobian)


def _relative(task: Task, data: pin.Data, q: Vector) -> tuple[pin.SE3, Matrix]:
    """M = ᴼM_B⁻¹·ᴼM_A and its LOCAL Jacobian J_A − Ad(M⁻¹)·J_B, (6, nv), from one joint pass."""
    model, frame_a, frame_b = task.model, task.frame_id, task.reference_id
    pin.computeJointJacobians(model, data, q)
    placement = pin.updateFramePlacement(model, data, frame_a)
    reference = pin.updateFramePlacement(model, data, frame_b)
    relative = reference.actInv(placement)
    jacobian_a = pin.getFrameJacobian(model, data, frame_a, pin.LOCAL)
    jacobian_b = pin.getFrameJacobian(model, data, frame_b, pin.LOCAL)
    return relative, jacobian_a - relative.inverse().action @ jacobian_b


def _relative_pose(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """M as (position, quaternion), (7,), and J_A − Ad(M⁻¹)·J_B, (6, nv)."""
    relative, jacobian = _relative(task, data, q)
    return se3_to_pose(relative), jacobian


def _relative_position(task: Task, data: pin.Data, q: Vector) -> tuple[Vector, Matrix]:
    """R_Bᵀ(p_A − p_B), (3,) [m], and R_M·(J_A − Ad(M⁻¹)·J_B)[:3], (3, nv)."""
    relative, jacobian = _relative(task, data, q)
    return np.array(relative.translation), relative.rotation @ jacobian[:3]


_KINEMATICS = {
    "position": _position,
    "orientation": _orientation,
    "pose": _pose,
    "planar-position": _planar_position,
    "planar-pose": _planar_pose,
    "com": _center_of_mass,
    "relative-position": _relative_position,
    "relative-pose": _relative_pose,
}


def _position_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J/∂θ_i of the linear world-aligned Jacobian, (nv, 3, nv) [m/rad²]."""
    hessian = frame_jacobian_derivatives(task.model, data, q, task.frame_id, pin.LOCAL_WORLD_ALIGNED)
    return np.ascontiguousarray(np.moveaxis(hessian[:3], 2, 0))  # [i] = hessian[:3, :, i]


def _orientation_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J/∂θ_i of the local angular Jacobian, (nv, 3, nv)."""
    hessian = frame_jacobian_derivatives(task.model, data, q, task.frame_id, pin.LOCAL)
    return np.ascontiguousarray(np.moveaxis(hessian[3:], 2, 0))


def _pose_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J/∂θ_i of the local frame Jacobian, (nv, 6, nv)."""
    hessian = frame_jacobian_derivatives(task.model, data, q, task.frame_id, pin.LOCAL)
    return np.ascontiguousarray(np.moveaxis(hessian, 2, 0))


def _center_of_mass_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J_c/∂θ_k, (nv, 3, nv): the mass-weighted ones of each body's centre c_j.

    c_j is a point of joint j's frame at lever r_j (world axes): J_{c_j} = Jv_j − [r_j]×Jω_j, so
    ∂_k J_{c_j} = ∂_k Jv_j − [ω_{j,k} × r_j]×Jω_j − [r_j]×∂_k Jω_j, with ω_{j,k} = Jω_j[:, k], in
    ``pin.LOCAL_WORLD_ALIGNED``.
    """
    model, world = task.model, pin.LOCAL_WORLD_ALIGNED
    pin.computeJointJacobians(model, data, q)
    pin.computeJointKinematicHessians(model, data, q)
    masses = [model.inertias[j].mass for j in range(1, model.njoints)]
    total = float(sum(masses))
    out = np.zeros((model.nv, 3, model.nv))
    for j, mass in enumerate(masses, start=1):
        if mass == 0.0:
            continue
        hessian = joint_jacobian_derivatives(model, data, j, world)
        jacobian = pin.getJointJacobian(model, data, j, world)
        lever = data.oMi[j].rotation @ model.inertias[j].lever
        for k in range(model.nv):
            moved = np.cross(jacobian[3:, k], lever)
            out[k] += (mass / total) * (hessian[:3, :, k] - pin.skew(moved) @ jacobian[3:]
                                        - pin.skew(lever) @ hessian[3:, :, k])
    return out


def _relative_derivatives(task: Task, data: pin.Data, q: Vector) -> tuple[pin.SE3, Matrix, NDArray[np.float64]]:
    """M, its LOCAL Jacobian J, (6, nv), and ∂J/∂θ_k, (nv, 6, nv).

    With N = M⁻¹, dN = N·(V_B − Ad(M)·V_A)^, so ∂_k Ad(N) = Ad(N)·ad(u_k),
    u_k = J_B[:, k] − Ad(M)·J_A[:, k], and ∂_k J = ∂_k J_A − Ad(N)·(ad(u_k)·J_B + ∂_k J_B).
    """
    model, frame_a, frame_b = task.model, task.frame_id, task.reference_id
    relative, jacobian = _relative(task, data, q)
    hessian_a = frame_jacobian_derivatives(model, data, q, frame_a, pin.LOCAL)
    hessian_b = frame_jacobian_derivatives(model, data, q, frame_b, pin.LOCAL)
    jacobian_a = pin.getFrameJacobian(model, data, frame_a, pin.LOCAL)
    jacobian_b = pin.getFrameJacobian(model, data, frame_b, pin.LOCAL)
    inverse_action, action = relative.inverse().action, relative.action
    out = np.empty((model.nv, 6, model.nv))
    for k in range(model.nv):
        u = pin.Motion(jacobian_b[:, k] - action @ jacobian_a[:, k]).action
        out[k] = hessian_a[:, :, k] - inverse_action @ (u @ jacobian_b + hessian_b[:, :, k])
    return relative, jacobian, out


def _relative_pose_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂J/∂θ_k of J_A − Ad(M⁻¹)·J_B, (nv, 6, nv)."""
    return _relative_derivatives(task, data, q)[2]


def _relative_position_derivatives(task: Task, data: pin.Data, q: Vector) -> NDArray[np.float64]:
    """∂_k(R_M·J[:3]) = R_M·([ω_k]×·J[:3] + ∂_k J[:3]) with ω_k = J[3:, k], (nv, 3, nv)."""
    relative, jacobian, derivatives = _relative_derivatives(task, data, q)
    rotation = relative.rotation
    return np.stack([rotation @ (pin.skew(jacobian[3:, k]) @ jacobian[:3] + derivatives[k, :3])
                     for k in range(task.model.nv)])


_DERIVATIVES = {
    "position": _position_derivatives,
    "orientation": _orientation_derivatives,
    "pose": _pose_derivatives,
    "com": _center_of_mass_derivatives,
    "relative-position": _relative_position_derivatives,
    "relative-pose": _relative_pose_derivatives,
}
