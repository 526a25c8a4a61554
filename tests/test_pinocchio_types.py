"""Pinocchio's own types in, the same trajectory out: pin.SE3, pin.Quaternion, rotation matrices,
pin.Motion and pin.RobotWrapper give what the array forms give, to round-off (1e-14)."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data import load

import clik_pin
from clik_pin import ClikController
from clik_pin.exceptions import ClikWarning
from clik_pin.paths import from_samples, geodesic, pose_path
from clik_pin.tasks import make_task

#: The same arithmetic on converted inputs: equal to round-off.
SAME = 1e-14
Q0 = np.array([0.1, -0.6, 0.1, -2.2, 0.1, 1.7, 0.6, 0.02, 0.02])


@pytest.fixture(scope="module")
def start_and_target(panda):
    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, Q0)
    start = pin.SE3(data.oMf[panda.model.getFrameId("panda_hand")])
    target = start * pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.4), np.array([0.05, -0.03, 0.04]))
    return start, target


def quiet_run(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)
        return clik_pin.run(*args, **kwargs)


def array_of(placement):
    value = np.array(pin.SE3ToXYZQUAT(placement))
    if value[6] < 0:  # same rotation; the array form keeps qw >= 0 too
        value[3:] *= -1
    return value


def test_se3_paths_give_the_array_trajectory(panda, start_and_target):
    start, target = start_and_target
    task = make_task("pose", panda.model, "panda_hand")
    by_array = geodesic(array_of(start), array_of(target), 100, 0.01, ops=task)
    for first, last in ((start, target), (start.homogeneous, target.homogeneous),
                        ((start.translation, pin.Quaternion(start.rotation)), (target.translation, target.rotation))):
        by_type = geodesic(first, last, 100, 0.01, ops=task)
        np.testing.assert_allclose(by_type.x_d, by_array.x_d, rtol=0, atol=SAME)
        np.testing.assert_allclose(by_type.dx_d, by_array.dx_d, rtol=0, atol=SAME)
    np.testing.assert_allclose(pose_path(start, target, 100, 0.01).x_d, by_array.x_d, rtol=0, atol=SAME)
    samples = from_samples([pin.XYZQUATToSE3(row) for row in by_array.x_d], 0.01, ops=task)
    np.testing.assert_allclose(samples.x_d, by_array.x_d, rtol=0, atol=SAME)
    run_array = quiet_run(panda, "panda_hand", by_array, Q0)
    run_type = quiet_run(load("panda"), "panda_hand", geodesic(start, target, 100, 0.01, ops=task), Q0)  # RobotWrapper
    np.testing.assert_allclose(run_type.q, run_array.q, rtol=0, atol=SAME)
    placements = run_array.frame_placements()
    np.testing.assert_allclose(placements[-1].homogeneous, pin.XYZQUATToSE3(run_array.x[-1]).homogeneous,
                               rtol=0, atol=SAME)


def test_rotation_forms_give_the_quaternion_trajectory(panda, start_and_target):
    start, target = start_and_target
    task = make_task("orientation", panda.model, "panda_hand")
    quaternion = array_of(start)[3:]
    by_array = geodesic(quaternion, array_of(target)[3:], 80, 0.01, ops=task)
    quaternions = (pin.Quaternion(start.rotation), pin.Quaternion(target.rotation))
    for first, last in ((start.rotation, target.rotation), quaternions):
        np.testing.assert_allclose(geodesic(first, last, 80, 0.01, ops=task).x_d, by_array.x_d, rtol=0, atol=SAME)
    result = quiet_run(panda, "panda_hand", by_array, Q0, task="orientation")
    again = quiet_run(panda, "panda_hand", geodesic(start.rotation, target.rotation, 80, 0.01, ops=task), Q0,
                      task="orientation")
    np.testing.assert_allclose(again.q, result.q, rtol=0, atol=SAME)


def test_the_controller_takes_se3_and_motion(panda, start_and_target):
    start, target = start_and_target
    task = make_task("pose", panda.model, "panda_hand")
    path = geodesic(start, target, 60, 0.01, ops=task)
    arrays = ClikController(panda.model, "panda_hand")
    types = ClikController(load("panda"), "panda_hand", velocity_frame=pin.LOCAL)
    q_array = q_type = Q0
    for k in range(path.n_steps):
        q_array = arrays.step(q_array, path.x_d[k], path.dx_d[k], path.x_d[k + 1], path.dx_d[k + 1])
        q_type = types.step(q_type, pin.XYZQUATToSE3(path.x_d[k]), pin.Motion(path.dx_d[k]),
                            pin.XYZQUATToSE3(path.x_d[k + 1]).homogeneous, pin.Motion(path.dx_d[k + 1]))
        np.testing.assert_allclose(q_type, q_array, rtol=0, atol=SAME)


def test_the_core_reads_se3_quaternion_and_motion_as_the_objects_they_wrap(panda, start_and_target):
    """No Python conversion: the core's own step takes them (it would refuse with BadInput otherwise), as
    the arrays they hold, for a pose (SE3 + Motion) and an orientation task (Quaternion)."""
    from clik_pin.compiled import BadInput

    start, target = start_and_target
    for task, value, forms in (
        ("pose", array_of(target), (target,)),
        ("orientation", array_of(target)[3:], (pin.Quaternion(target.rotation),)),
    ):
        controller = ClikController(panda.model, "panda_hand", task=task, method="it",
                                    velocity_frame=pin.LOCAL if task == "pose" else None)
        engine = controller._engine
        dim = controller.task.dim
        velocity = np.linspace(0.01, 0.06, dim)
        by_array, by_type = np.empty(panda.model.nq), np.empty(panda.model.nq)
        engine.step(Q0, value, velocity, value, velocity, by_array, engine.cycle)
        motion = pin.Motion(velocity) if dim == 6 else velocity
        for form in forms:
            engine.step(Q0, form, motion, form, motion, by_type, engine.cycle)
            np.testing.assert_allclose(by_type, by_array, rtol=0, atol=SAME)
        with pytest.raises(BadInput):  # what it cannot read goes to the Python checks
            engine.step(Q0, object(), velocity, value, velocity, by_type, engine.cycle)
    with pytest.raises(BadInput):  # a pin.Motion is for a 6-row task only
        engine.step(Q0, value, pin.Motion.Zero(), value, velocity, by_type, engine.cycle)


def test_the_core_reads_lists_tuples_and_float32_without_the_python_checks(panda, start_and_target):
    """q, x_d and dx_d as lists, tuples, float32 arrays, a strided float32 view and a 4×4 nested list: the
    core's own step copies them (no BadInput), giving the float64 arrays' θ[k+1] (to float32's rounding)."""
    from clik_pin.compiled import BadInput

    _, target = start_and_target
    controller = ClikController(panda.model, "panda_hand", method="it")
    engine = controller._engine
    value, velocity = array_of(target), np.linspace(0.01, 0.06, 6)
    expected, out = np.empty(panda.model.nq), np.empty(panda.model.nq)
    engine.step(Q0, value, velocity, value, velocity, expected, engine.cycle)
    for q, x, dx, tolerance in (
        (list(Q0), list(value), list(velocity), SAME),
        (tuple(Q0), tuple(value), tuple(velocity), SAME),
        (Q0, target.homogeneous.tolist(), velocity, 1e-12),  # a 4×4 nested list, through the quaternion
        (Q0.astype(np.float32), value.astype(np.float32), velocity.astype(np.float32), 1e-5),
        (np.repeat(Q0, 2)[::2], np.repeat(value, 2).astype(np.float32)[::2], velocity, 1e-5),
        (Q0, np.repeat(value, 2)[::2], np.repeat(velocity, 2)[::2], SAME),  # strided float64 views
    ):
        engine.step(q, x, dx, x, dx, out, engine.cycle)
        np.testing.assert_allclose(out, expected, rtol=0, atol=tolerance)
    for bad in (["a"] * 9, list(Q0[:3]), [list(Q0)] * 2):
        with pytest.raises(BadInput):  # the Python checks then name the problem
            engine.step(bad, value, velocity, value, velocity, out, engine.cycle)
    with pytest.raises(Exception, match="q"):
        controller.step(["a"] * 9, value, velocity, value, velocity)


def test_frame_placements_of_a_position_task_come_from_forward_kinematics(panda):
    task = make_task("position", panda.model, "panda_hand")
    x0 = task.value(panda.model.createData(), Q0)
    result = quiet_run(panda, "panda_hand", geodesic(x0, x0 + [0.02, 0, 0], 20, 0.01, ops=task), Q0, task=task)
    placements = result.frame_placements()
    assert len(placements) == result.n_steps + 1
    np.testing.assert_allclose([p.translation for p in placements], result.x, rtol=0, atol=SAME)


def test_run_takes_a_pose_target(panda, start_and_target):
    _, target = start_and_target
    task = make_task("pose", panda.model, "panda_hand")
    x0 = task.value(panda.model.createData(), Q0)
    by_path = quiet_run(panda, "panda_hand", geodesic(x0, array_of(target), 300, 0.01, ops=task), Q0)
    by_target = quiet_run(panda, "panda_hand", target, Q0)
    np.testing.assert_allclose(by_target.q, by_path.q, rtol=0, atol=SAME)
    assert by_target.status == "ok"
    by_matrix = quiet_run(panda, "panda_hand", target.homogeneous, Q0)
    np.testing.assert_allclose(by_matrix.q, by_path.q, rtol=0, atol=SAME)
