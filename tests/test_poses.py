"""Pinocchio's own types as task values (clik_pin.poses)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from clik_pin.exceptions import InvalidArgument
from clik_pin.poses import (
    placements_of,
    pose_array,
    rotation_to_quaternion_array,
    task_value,
    task_values,
    task_velocity,
)

#: Conversions are a few flops: round-off only.
ROUND_OFF = 1e-14


@pytest.fixture
def placement():
    return pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.7, 2.9), np.array([0.4, -0.1, 0.6]))


def test_every_pose_form_gives_the_same_array(placement):
    expected = pin.SE3ToXYZQUAT(placement)
    if expected[6] < 0:
        expected[3:] *= -1
    for form in (placement, placement.homogeneous, (placement.translation, placement.rotation),
                 (placement.translation, pin.Quaternion(placement.rotation))):
        np.testing.assert_allclose(pose_array(form), expected, rtol=0, atol=ROUND_OFF)
    back = placements_of(pose_array(placement)[None, :])[0]
    np.testing.assert_allclose(back.homogeneous, placement.homogeneous, rtol=0, atol=ROUND_OFF)


def test_rotations_become_unit_quaternions_with_positive_w(placement):
    quaternion = rotation_to_quaternion_array(placement.rotation)
    assert quaternion[3] >= 0 and abs(np.linalg.norm(quaternion) - 1) < ROUND_OFF
    np.testing.assert_allclose(rotation_to_quaternion_array(-2.0 * quaternion), quaternion, rtol=0, atol=ROUND_OFF)
    rotation = pin.Quaternion(quaternion).toRotationMatrix()
    np.testing.assert_allclose(rotation, placement.rotation, rtol=0, atol=ROUND_OFF)


def test_wrong_kinds_are_refused_with_what_the_task_takes(placement):
    with pytest.raises(InvalidArgument, match="pass placement.translation for a position task"):
        task_value(placement, 3)
    with pytest.raises(InvalidArgument, match="not a rotation"):
        rotation_to_quaternion_array(np.diag([1.0, 1.0, 2.0]))
    with pytest.raises(InvalidArgument, match="must be a pose"):
        task_value(np.eye(3), 7)
    with pytest.raises(InvalidArgument, match="not homogeneous"):
        pose_array(np.ones((4, 4)))
    with pytest.raises(InvalidArgument, match="6 values"):
        task_velocity(pin.Motion.Zero(), 3)


def test_sequences_of_placements_and_motions(placement):
    rows = task_values([placement, placement * placement], 7)
    assert rows.shape == (2, 7)
    np.testing.assert_allclose(rows[1], pose_array(placement * placement), rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(task_values(np.array([placement.rotation] * 3), 4)[2],
                               rotation_to_quaternion_array(placement.rotation), rtol=0, atol=ROUND_OFF)
    motion = pin.Motion(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    assert task_velocity(motion, 6).tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


# ------------------------------------------------------------------ quaternions given as numbers


@pytest.fixture(scope="module")
def panda():
    import clik_pin

    robot = clik_pin.load_robot("panda")
    q = np.r_[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0]
    return robot, q


@pytest.mark.parametrize(("quaternion", "problem"), [
    ([0.0, 0.0, 0.0, 0.0], "of norm 0"),
    ([0.0, 0.0, 0.0, 2.0], "of norm 2"),
    ([0.0, 0.0, 0.0, 1.001], "of norm 1.001"),
    ([np.nan, 0.0, 0.0, 1.0], "must be finite"),
])
def test_a_quaternion_that_is_no_rotations_is_refused_by_run_and_by_a_controller(panda, quaternion, problem):
    """A zero quaternion once gave a NaN path (and a controller NaN errors); a norm-2 one was stored as it was.

    Refused where it enters: a run's target and path, and a controller's x_d and x_d_next on the
    core's route (the core refuses it, and the controller names the problem).
    """
    import clik_pin
    from clik_pin.paths import DesiredPath

    robot, q = panda
    controller = clik_pin.ClikController(robot, "panda_hand", task="pose", method="et")
    good = controller.value(q)
    bad = np.r_[good[:3], quaternion]
    with pytest.raises(InvalidArgument, match=f"the target.*{problem}"):
        clik_pin.run(robot, "panda_hand", bad, q, task="pose", warn=False)
    rows = np.tile(good, (5, 1))
    rows[3] = bad
    with pytest.raises(InvalidArgument, match=f"x_d.*{problem}") as refused:
        clik_pin.run(robot, "panda_hand", DesiredPath(x_d=rows, dx_d=np.zeros((5, 6)), dt=0.01), q, task="pose",
                     warn=False)
    assert "row 3" in str(refused.value)
    with pytest.raises(InvalidArgument, match=f"x_d.*{problem}"):
        controller.step(q, bad, np.zeros(6), good, np.zeros(6))
    with pytest.raises(InvalidArgument, match=f"x_d_next.*{problem}"):
        controller.step(q, good, np.zeros(6), bad, np.zeros(6))
    orientation = clik_pin.ClikController(robot, "panda_hand", task="orientation", method="ee")
    with pytest.raises(InvalidArgument, match=problem):
        orientation.step(q, np.array(quaternion), np.zeros(3))


def test_a_unit_quaternion_within_the_tolerance_and_its_negative_are_rotations(panda):
    import clik_pin

    robot, q = panda
    controller = clik_pin.ClikController(robot, "panda_hand", task="pose", method="ee")
    good = controller.value(q)
    for quaternion in (good[3:] * (1.0 + 1e-8), -good[3:]):
        x_d = np.r_[good[:3], quaternion]
        np.testing.assert_allclose(controller.step(q, x_d, np.zeros(6)), controller.step(q, good, np.zeros(6)),
                                   rtol=0, atol=1e-6)
        assert clik_pin.run(robot, "panda_hand", x_d, q, task="pose", warn=False).status == "ok"


def test_a_stack_and_a_mask_know_where_their_quaternions_are(panda):
    """quaternions_at combines as the values do: a stack's members in turn, a mask's inner value whole."""
    import clik_pin
    from clik_pin.paths import DesiredPath
    from clik_pin.tasks import OrientationTask, PoseTask, PositionTask, StackedTask, TaskStack, make_task

    robot, q = panda
    model = robot.model
    stack = TaskStack([StackedTask(PositionTask(model, "panda_link4"), "elbow", 1.0),
                       StackedTask(OrientationTask(model, "panda_hand"), "grip", 1.0),
                       StackedTask(PoseTask(model, "panda_link6"), "wrist", 1.0)])
    assert stack.quaternions_at == (3, 10)
    assert make_task("pose", model, "panda_hand", mask=[1, 1, 1, 0, 0, 1]).quaternions_at == (3,)
    assert PositionTask(model, "panda_hand").quaternions_at == ()
    x = stack.value(model.createData(), q)
    rows = np.tile(x, (4, 1))
    rows[2, 10:14] *= 3.0  # the wrist's quaternion
    path = DesiredPath(x_d=rows, dx_d=np.zeros((4, stack.dim)), dt=0.01)
    with pytest.raises(InvalidArgument, match=r"\(row 2\).*of norm 3"):
        clik_pin.run(robot, None, path, q, task=stack, warn=False)
