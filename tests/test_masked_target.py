"""A masked task keeps the requested target and is judged on its tracked axes only (issue 21, item 2).

The path of a masked task is the inner task's geodesic to the requested target, so x_d[N] is
the start pose moved by the offset (an independent truth: :func:`clik_pin.paths.offset_target`
of the start value, and Pinocchio's own SE(3) algebra); its Δx_d is the selected axes of the
inner geodesic's velocity. The run's recorded error is the selected axes of the inner error, and
the status reads only those: a masked-out axis far from its target does not make a run ``missed``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.paths import geodesic, offset_target
from clik_pin.robot import load_robot
from clik_pin.study.points import Problem, build_problem
from clik_pin.tasks import make_task
from clik_pin.tasks.pose import pose_to_se3

UR_Q0 = (0.0, -1.2, 1.5, -1.9, -0.3, 0.0)
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0)

#: (robot, frame, task kind, q0, mask): several arms, kinds and masks (one drawn at random).
_RNG = np.random.default_rng(21)
_RANDOM_MASK = tuple(int(v) for v in np.r_[1, _RNG.integers(0, 2, 5)][_RNG.permutation(6)])
CASES = [
    ("ur10", "tool0", "pose", UR_Q0, (1, 1, 1, 1, 1, 0)),
    ("ur10", "tool0", "pose", UR_Q0, _RANDOM_MASK),
    ("ur5", "tool0", "pose", UR_Q0, (1, 1, 1, 0, 0, 1)),
    ("panda", "panda_hand", "pose", PANDA_Q0, (1, 1, 1, 1, 1, 0)),
    ("panda", "panda_hand", "pose", PANDA_Q0, _RANDOM_MASK),
    ("panda", "panda_hand", "orientation", PANDA_Q0, (1, 0, 1)),
    ("panda", "panda_hand", "position", PANDA_Q0, (1, 0, 1)),
    ("elbow3r", "ee", "planar-pose", (0.3, 0.9, 1.2), (1, 1, 0)),
]
OFFSET, ROTATE = (0.05, -0.03, 0.04), (10.0, -5.0, 30.0)


def _expected_target(robot_name: str, frame: str, kind: str, q0) -> np.ndarray:
    """Start value + offset, from the unmasked task (the frame's placement by forward kinematics)."""
    robot = load_robot(robot_name)
    inner = make_task(kind, robot.model, frame)
    start = inner.value(robot.model.createData(), np.array(q0))
    return offset_target(kind, start, OFFSET, ROTATE)


@pytest.mark.parametrize(("robot_name", "frame", "kind", "q0", "mask"), CASES)
def test_masked_path_ends_at_the_requested_target(robot_name, frame, kind, q0, mask) -> None:
    problem = Problem(robot=robot_name, frame=frame, task=kind, mask=mask, offset=OFFSET, rotate_deg=ROTATE,
                      steps=40, q0=q0)
    built = build_problem(problem)
    target = _expected_target(robot_name, frame, kind, q0)
    np.testing.assert_allclose(built.path.x_d[-1], target, atol=1e-12)
    if kind == "pose":  # the same by Pinocchio's SE(3): R_target = R_off·R_start, p_target = p_start + offset
        start = pose_to_se3(built.path.x_d[0])
        rotation = pin.rpy.rpyToMatrix(*np.deg2rad(ROTATE)) @ start.rotation
        reached = pose_to_se3(built.path.x_d[-1])
        np.testing.assert_allclose(reached.translation, start.translation + np.array(OFFSET), atol=1e-12)
        np.testing.assert_allclose(reached.rotation, rotation, atol=1e-12)
    whole = geodesic(built.path.x_d[0], target, 40, problem.dt, ops=built.task.task, scaling=problem.scaling)
    np.testing.assert_allclose(built.path.x_d, whole.x_d, atol=1e-12)
    np.testing.assert_allclose(built.path.dx_d, whole.dx_d[:, np.flatnonzero(mask)], atol=1e-12)


@pytest.mark.parametrize(("robot_name", "frame", "kind", "q0", "mask"), CASES[:1] + CASES[3:4] + CASES[-1:])
def test_run_records_the_requested_target_and_tracked_errors(capsys, tmp_path, robot_name, frame, kind, q0,
                                                             mask) -> None:
    out = tmp_path / "m.npz"
    argv = ["run", "--robot", robot_name, "--frame", frame, "--task", kind, "--q0", *map(str, q0),
            "--offset", *map(str, OFFSET), "--mask", *map(str, mask), "--steps", "60", "--out", str(out), "-q"]
    if kind != "planar-pose" and kind != "position":
        argv[argv.index("--mask"):argv.index("--mask")] = ["--rotate-deg", *map(str, ROTATE)]
    main(argv)
    capsys.readouterr()
    result = clik_pin.load(out)
    rotate = ROTATE if "--rotate-deg" in argv else (0.0, 0.0, 0.0)
    robot = load_robot(robot_name)
    start = make_task(kind, robot.model, frame).value(robot.model.createData(), np.array(q0))
    np.testing.assert_allclose(result.params["target"], offset_target(kind, start, OFFSET, rotate), atol=1e-12)
    inner = make_task(kind, robot.model, frame)
    tracked = np.flatnonzero(mask)
    errors = np.array([inner.error(x_d, x)[tracked] for x_d, x in zip(result.x_desired, result.x, strict=True)])
    np.testing.assert_allclose(result.error, errors, atol=1e-9)


@pytest.mark.parametrize(("robot_name", "frame", "q0"), [("panda", "panda_hand", PANDA_Q0), ("ur10", "tool0", UR_Q0)])
def test_a_masked_out_axis_off_its_target_does_not_fail_the_run(robot_name, frame, q0) -> None:
    """Position axes of a pose task tracked, rotation free: the 30° turn is never made, and the run is ok.

    α = 20: the law's feed-forward Δx_d is the desired frame's twist, which differs from the
    current frame's by the untracked rotation (30° here), so at α = 5 the tracked axes lag by
    ~2 mm mid-path; that lag is the law's, not the verdict's.
    """
    robot = load_robot(robot_name)
    task = make_task("pose", robot.model, frame, mask=(1, 1, 1, 0, 0, 0))
    start = task.value(robot.model.createData(), np.array(q0))
    target = offset_target("pose", start, (0.05, 0.0, 0.03), (0.0, 0.0, 30.0))
    result = clik_pin.run(robot, frame, target, np.array(q0), task=task, alpha=20.0, warn=False)
    assert result.status == "ok", result.warnings
    final = make_task("pose", robot.model, frame).error(result.x_desired[-1], result.x[-1])
    assert np.linalg.norm(final[3:]) > 0.3  # the masked-out rotation stayed ~30° (0.52 rad) away
    placement = pose_to_se3(result.x[-1])
    np.testing.assert_allclose(placement.translation, pose_to_se3(target).translation, atol=1e-3)
