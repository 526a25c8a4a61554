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
