"""Task errors and Jacobians against finite differences on the task group (SO(3), SE(3), ℝᵐ)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.tasks import TASKS, MaskedTask, OrientationTask, PlanarPoseTask, PoseTask, UserTask, make_task
from clik_pin.tasks.orientation import quaternion_to_rotation
from clik_pin.tasks.pose import pose_to_se3

#: Central-difference step along the configuration tangent space [rad].
FD_STEP = 1e-6
#: Central differences are O(h²) accurate; 1e-6 leaves round-off of ~1e-10/h = 1e-4·scale.
FD_TOL = 1e-6
SEED = 5


@pytest.fixture(scope="module")
def arm() -> pin.Model:
    """Pinocchio's 6-joint sample manipulator (fast, no files)."""
    return pin.buildSampleModelManipulator()


def random_q(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    return pin.integrate(model, pin.neutral(model), rng.uniform(-1.5, 1.5, model.nv))


def group_difference(task, x_plus, x_minus, x0):
    """(x₊ ⊖ x₀ − x₋ ⊖ x₀) / 2h: the tangent derivative, measured with the task's own ⊖ on the group."""
    return (task.error(x_plus, x0) - task.error(x_minus, x0)) / (2 * FD_STEP)


@pytest.mark.parametrize("kind", sorted(TASKS))
def test_jacobian_matches_finite_differences_on_the_group(arm, kind):
    task = make_task(kind, arm, "effector_body")
    data = arm.createData()
    rng = np.random.default_rng(SEED)
    for _ in range(3):
        q = random_q(arm, rng)
        x0, jacobian = task.kinematics(data, q)
        columns = []
        for i in range(arm.nv):
            step = np.zeros(arm.nv)
            step[i] = FD_STEP
            x_plus = task.value(data, pin.integrate(arm, q, step))
            x_minus = task.value(data, pin.integrate(arm, q, -step))
            columns.append(group_difference(task, x_plus, x_minus, x0))
        np.testing.assert_allclose(jacobian, np.column_stack(columns), atol=FD_TOL, rtol=0)


def test_pose_error_is_log6_of_the_relative_placement_in_the_current_frame(arm):
    rng = np.random.default_rng(SEED)
    task = PoseTask(arm, "effector_body")
    x = task.value(arm.createData(), random_q(arm, rng))
    x_d = task.value(arm.createData(), random_q(arm, rng))
    e = task.error(x_d, x)
    # Independent truth: M·Exp(e) = M_d with Pinocchio's SE3 product and matrix exponential.
    reached = pose_to_se3(x) * pin.exp6(e)
    np.testing.assert_allclose(reached.homogeneous, pose_to_se3(x_d).homogeneous, atol=1e-12)
    np.testing.assert_allclose(task.error(task.integrate(x, e), x), e, atol=1e-12)
    np.testing.assert_allclose(task.error(x, x), np.zeros(6), atol=1e-15)


def test_orientation_error_turns_r_into_r_d(arm):
    rng = np.random.default_rng(SEED + 1)
    task = OrientationTask(arm, "effector_body")
    x = task.value(arm.createData(), random_q(arm, rng))
    x_d = task.value(arm.createData(), random_q(arm, rng))
    e = task.error(x_d, x)
    np.testing.assert_allclose(quaternion_to_rotation(x) @ pin.exp3(e), quaternion_to_rotation(x_d), atol=1e-12)
    assert np.linalg.norm(e) <= np.pi + 1e-12
    # The quaternion double cover does not change the error.
    np.testing.assert_allclose(task.error(-x_d, x), e, atol=1e-12)


@pytest.mark.parametrize("kind", ["pose", "orientation", "position", "planar-pose"])
def test_error_jacobian_matches_finite_differences(arm, kind):
    task = make_task(kind, arm, "effector_body")
    data = arm.createData()
    rng = np.random.default_rng(SEED + 2)
    q = random_q(arm, rng)
    x_d = task.integrate(task.value(data, q), rng.uniform(-0.4, 0.4, task.dim))
    x, jacobian = task.kinematics(data, q)
    numeric = []
    for i in range(arm.nv):
        step = np.zeros(arm.nv)
        step[i] = FD_STEP
        e_plus = task.error(x_d, task.value(data, pin.integrate(arm, q, step)))
        e_minus = task.error(x_d, task.value(data, pin.integrate(arm, q, -step)))
        numeric.append((e_plus - e_minus) / (2 * FD_STEP))
    np.testing.assert_allclose(task.error_jacobian(x_d, x, jacobian), np.column_stack(numeric), atol=FD_TOL, rtol=0)


def test_planar_pose_wraps_the_yaw_error(arm):
    task = PlanarPoseTask(arm, "effector_body")
    e = task.error(np.array([0.0, 0.0, np.pi - 0.1]), np.array([0.0, 0.0, -np.pi + 0.1]))
    np.testing.assert_allclose(e, [0.0, 0.0, -0.2], atol=1e-12)


def test_masked_task_selects_rows(arm):
    full = PoseTask(arm, "effector_body")
    masked = make_task("pose", arm, "effector_body", mask=[1, 1, 1, 0, 0, 1])
    assert isinstance(masked, MaskedTask) and masked.dim == 4 and masked.value_size == 7
    data = arm.createData()
    q = random_q(arm, np.random.default_rng(SEED))
    x, jacobian = full.kinematics(data, q)
    x_m, jacobian_m = masked.kinematics(data, q)
    np.testing.assert_array_equal(x_m, x)
    np.testing.assert_array_equal(jacobian_m, jacobian[[0, 1, 2, 5]])
    x_d = full.integrate(x, np.arange(6) * 0.01)
    np.testing.assert_allclose(masked.error(x_d, x), full.error(x_d, x)[[0, 1, 2, 5]])


def test_bad_masks_are_rejected(arm):
    with pytest.raises(InvalidArgument, match="needs 6 entries"):
        make_task("pose", arm, "effector_body", mask=[1, 1, 1])
    with pytest.raises(InvalidArgument, match="selects no axis"):
        make_task("position", arm, "effector_body", mask=[0, 0, 0])
    with pytest.raises(UnknownName, match="valid tasks: orientation, planar-pose"):
        make_task("posture", arm, "effector_body")


def test_user_task_wraps_callables_and_checks_shapes(arm):
    frame = arm.getFrameId("effector_body")
    data = arm.createData()

    def height(q):
        pin.framesForwardKinematics(arm, data, q)
        return data.oMf[frame].translation[2:3]

    def height_jacobian(q):
        return pin.computeFrameJacobian(arm, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[2:3]

    task = UserTask(arm, height, height_jacobian, name="height")
    assert task.dim == task.value_size == 1
    q = random_q(arm, np.random.default_rng(SEED))
    x, jacobian = task.kinematics(arm.createData(), q)
    np.testing.assert_allclose(x, make_task("position", arm, frame).value(arm.createData(), q)[2:3])
    assert jacobian.shape == (1, arm.nv)
    bad = UserTask(arm, height, lambda q: np.zeros((2, arm.nv)), dim=1)
    with pytest.raises(InvalidArgument, match=r"jacobian\(q\) must return shape \(1, 6\)"):
        bad.kinematics(arm.createData(), q)
