"""Desired paths: every path's Δx_d matches the finite difference of its x_d (on the task group)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.paths import (
    circle,
    from_samples,
    geodesic,
    offset_target,
    pose_path,
    pose_target,
    straight_line,
    time_scaling,
)
from clik_pin.tasks import OrientationTask, PlanarPoseTask, PoseTask
from clik_pin.tasks.pose import pose_to_se3, se3_to_pose

N = 400
DT = 0.01  # [s]
#: The trapezoid (ẋ[k] + ẋ[k+1])/2 matches (x[k+1] ⊖ x[k])/T_s to O(T_s²·max|x⃛|); with the
#: paths below and T_s = 0.01 s this is below 2e-4 relative to the largest speed. A wrong
#: velocity convention (e.g. world instead of body twist) is off by O(1).
FD_TOL = 2e-4


def pose_difference(x_d, x):
    """x_d ⊖ x = log6(M⁻¹·M_d), shape (6,), of poses stored as (position, quaternion)."""
    return np.array(pin.log6(pose_to_se3(x).actInv(pose_to_se3(x_d))).vector)


def assert_consistent(path, difference=lambda a, b: a - b):
    finite = np.array([difference(path.x_d[k + 1], path.x_d[k]) for k in range(path.n_steps)]) / path.dt
    trapezoid = 0.5 * (path.dx_d[1:] + path.dx_d[:-1])
    scale = max(1.0, float(np.max(np.abs(path.dx_d))))
    np.testing.assert_allclose(finite, trapezoid, atol=FD_TOL * scale, rtol=0)


@pytest.mark.parametrize("scaling", ["constant", "quintic"])
def test_time_scaling_is_consistent_and_rest_to_rest(scaling):
    s, s_dot = time_scaling(scaling, N, DT)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(np.diff(s) / DT, 0.5 * (s_dot[1:] + s_dot[:-1]), atol=1e-4)
    if scaling == "quintic":
        assert s_dot[0] == 0.0 and s_dot[-1] == 0.0


def test_unknown_scaling_lists_the_valid_ones():
    with pytest.raises(UnknownName, match="valid time scalings: constant, quintic"):
        time_scaling("cubic", N, DT)


def test_straight_line_is_unchanged():
    path = straight_line([0, -1, 1], [0, 0.5, -1], 30, 0.1)
    np.testing.assert_allclose(path.dx_d, np.tile([0, 0.5 / 3, -1 / 3], (31, 1)))
    assert_consistent(path)


@pytest.mark.parametrize("scaling", ["constant", "quintic"])
def test_pose_geodesic_is_consistent_on_se3(scaling):
    pin.seed(3)  # pin.SE3.Random draws from C++ rand(), not NumPy: seed it, or the draw depends on test order
    start, target = pin.SE3.Random(), pin.SE3.Random()
    path = pose_path(start, target, N, DT, scaling=scaling)
    assert path.x_d.shape == (N + 1, 7) and path.dx_d.shape == (N + 1, 6)
    assert pose_to_se3(path.x_d[0]).isApprox(start, 1e-12)
    assert pose_to_se3(path.x_d[-1]).isApprox(target, 1e-12)
    assert_consistent(path, pose_difference)
    # Independent check of the geodesic: the midpoint of a quintic/constant path is M₀·exp(½ log(M₀⁻¹M₁)).
    middle = start * pin.exp6(0.5 * pin.log6(start.actInv(target)).vector)
    assert pose_to_se3(path.x_d[N // 2]).isApprox(middle, 1e-12)


def test_orientation_and_planar_geodesics_are_consistent():
    model = pin.buildSampleModelManipulator()
    orientation = OrientationTask(model, "effector_body")
    start = np.array([0.0, 0.0, 0.0, 1.0])
    target = offset_target("orientation", start, rotate_deg=[10, -20, 170])
    assert_consistent(geodesic(start, target, N, DT, ops=orientation), orientation.error)
    planar = PlanarPoseTask(model, "effector_body")
    path = geodesic([0, 0, 3.0], [0.2, 0.1, -3.0], N, DT, ops=planar)
    assert_consistent(path, planar.error)
    assert abs(path.dx_d[N // 2, 2]) < 1.0  # crosses ±π the short way, not by ~6 rad


@pytest.mark.parametrize("center", [[0.3, 0.0, 0.5], [0.3, 0.1]])
def test_circle_has_radius_and_consistent_velocity(center):
    path = circle(center, 0.1, N, DT, normal=[1, 1, 0], scaling="quintic")
    np.testing.assert_allclose(np.linalg.norm(path.x_d - center, axis=1), 0.1, atol=1e-12)
    np.testing.assert_allclose(path.x_d[0], path.x_d[-1], atol=1e-12)
    assert_consistent(path)


def test_samples_with_finite_difference_velocities_on_se3():
    times = np.arange(N + 1) * DT
    poses = [se3_to_pose(pin.SE3(pin.exp3(np.array([0.0, 0.0, t])), np.array([t, np.sin(t), 0]))) for t in times]
    path = from_samples(poses, DT, ops=PoseTask(pin.buildSampleModelManipulator(), "effector_body"))
    assert_consistent(path, pose_difference)


def test_samples_with_inconsistent_lengths_are_rejected():
    with pytest.raises(InvalidArgument, match="x_d has 3 samples but dx_d has 2"):
        from_samples(np.zeros((3, 2)), DT, np.zeros((2, 2)))
    with pytest.raises(InvalidArgument, match="at least 2 samples"):
        from_samples(np.zeros((1, 3)), DT)


def test_targets_from_offsets_and_poses():
    start = se3_to_pose(pin.SE3.Identity())
    target = offset_target("pose", start, [0.1, 0, 0], [0, 0, 30])
    e = pose_difference(target, start)
    np.testing.assert_allclose(np.linalg.norm(e[3:]), np.deg2rad(30), atol=1e-12)
    np.testing.assert_allclose(pose_to_se3(target).translation, [0.1, 0, 0])
    np.testing.assert_allclose(pose_target("pose", [0.1, 0, 0, 0, 0, 30]), target, atol=1e-12)
    with pytest.raises(InvalidArgument, match="needs a frame task"):
        offset_target("user", np.zeros(2))
