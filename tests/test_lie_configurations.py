"""Configurations with nq ≠ nv: a continuous joint and a free-flyer base, with every integrator."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

N, DT, ALPHA = 300, 0.01, 5.0  # 3 s, as for the real arms
#: Tangent start for the arm joints: elbow bent, wrist tilted (away from the aligned-axes singularities).
ARM_TANGENT = np.array([0.3, 0.8, 1.2, 0.2, 0.9, 0.1])  # [rad]
ITERATIONS = "tol:1e-10,cap:60"
#: Final pose error after the rest-to-rest path (the arm tests get ~1e-4 at α = 5).
FINAL_TOL = 1e-3
UNIT = 1e-12  # unit-norm tolerance of quaternions and (cos, sin) pairs


def add_link(model: pin.Model, parent: int, joint: pin.JointModel, name: str, length: float) -> int:
    placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, length]))
    joint_id = model.addJoint(parent, joint, placement, name)
    model.appendBodyToJoint(joint_id, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
    return joint_id


def arm(base: pin.JointModel | None) -> pin.Model:
    """A 6-joint arm whose first joint is continuous (RUBZ, nq 2, nv 1), optionally on a base."""
    model = pin.Model()
    parent = 0 if base is None else add_link(model, 0, base, "base", 0.0)
    parent = add_link(model, parent, pin.JointModelRUBZ(), "j1_continuous", 0.1)
    for index, joint in enumerate([pin.JointModelRY(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelRY(), pin.JointModelRZ()]):
        parent = add_link(model, parent, joint, f"j{index + 2}", 0.3 if index < 2 else 0.1)
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])), pin.FrameType.OP_FRAME))
    return model


MODELS = {
    "continuous": (arm(None), (7, 6)),
    "free-flyer": (arm(pin.JointModelFreeFlyer()), (14, 12)),
    "planar-base": (arm(pin.JointModelPlanar()), (11, 9)),
}


@pytest.mark.parametrize("name", sorted(MODELS))
@pytest.mark.parametrize("method", METHOD_NAMES)
def test_every_integrator_runs_on_the_group(name, method):
    model, (nq, nv) = MODELS[name]
    assert (model.nq, model.nv) == (nq, nv)
    base_tangent = np.random.default_rng(7).uniform(-0.5, 0.5, model.nv - ARM_TANGENT.size)
    q0 = pin.integrate(model, pin.neutral(model), np.r_[base_tangent, ARM_TANGENT])
    task = make_task("pose", model, "tool")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0.02, 0.0], [0.0, 0.0, 20.0]), N, DT, ops=task)
    result = clik_pin.run(model, "tool", path, q0, method=method, theta=0.65 if method == "theta" else None,
                          alpha=ALPHA, task=task, iterations=ITERATIONS)
    assert result.n_steps == N and np.all(np.isfinite(result.q))
    assert np.linalg.norm(result.error[-1]) < FINAL_TOL
    # Every configuration stays on the group: unit (cos, sin) of the continuous joint, unit base quaternion.
    j1 = model.joints[model.getJointId("j1_continuous")].idx_q
    np.testing.assert_allclose(np.linalg.norm(result.q[:, j1:j1 + 2], axis=1), 1.0, atol=UNIT)
    if name == "free-flyer":
        np.testing.assert_allclose(np.linalg.norm(result.q[:, 3:7], axis=1), 1.0, atol=UNIT)
    # The continuous joint really turns past ±π without a jump in its tangent coordinate.
    steps = np.array([pin.difference(model, a, b) for a, b in zip(result.q[:-1], result.q[1:])])
    assert np.max(np.abs(steps)) < 0.05  # [rad or m per step]


def test_continuous_joint_crosses_pi():
    model, _ = MODELS["continuous"]
    q0 = pin.neutral(model)
    q0[0:2] = [np.cos(3.0), np.sin(3.0)]  # joint 1 at 3 rad, close to π
    task = make_task("position", model, "tool")
    q0 = pin.integrate(model, q0, np.r_[0.0, ARM_TANGENT[1:]])
    x0 = task.value(model.createData(), q0)
    # Rotate the tool position 40° about the world z axis: joint 1 must go from 3 rad past π.
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, np.deg2rad(40.0))
    path = geodesic(x0, rotation @ x0, N, DT)
    result = clik_pin.run(model, "tool", path, q0, method="it", alpha=ALPHA, task=task, iterations=ITERATIONS)
    angle = np.arctan2(result.q[:, 1], result.q[:, 0])
    assert angle[0] > 2.9 and angle[-1] < -2.5  # wrapped past π
    assert np.linalg.norm(result.error[-1]) < FINAL_TOL
