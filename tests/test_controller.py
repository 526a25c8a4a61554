"""The one-cycle solver: same trajectory as the whole-path run, own pin.Data, user loop."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.controller import ClikController
from clik_pin.exceptions import ClikWarning, InvalidArgument
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

#: Same arithmetic in a different loop: agreement to round-off.
SAME = 1e-12


@pytest.fixture(scope="module")
def arm():
    model = pin.buildSampleModelManipulator()
    q0 = pin.integrate(model, pin.neutral(model), np.array([0.3, -0.4, 0.6, 0.2, 0.5, -0.3]))
    return model, q0


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_step_by_step_equals_the_whole_path_run(arm, method):
    model, q0 = arm
    task = make_task("pose", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0, 0], [0, 0, 20]), 50, 0.01, ops=task)
    theta = 0.65 if method == "theta" else None
    whole = clik_pin.run(model, "effector_body", path, q0, method=method, theta=theta, alpha=5.0, task=task)
    solver = ClikController(model, "effector_body", task="pose", alpha=5.0, dt=0.01, method=method, theta=theta)
    q = q0
    for k in range(path.n_steps):
        q = solver.step(q, path.x_d[k], path.dx_d[k], path.x_d[k + 1], path.dx_d[k + 1])
        np.testing.assert_allclose(q, whole.q[k + 1], atol=SAME, rtol=0)


def test_predicted_next_sample_tracks_a_constant_velocity(arm):
    model, q0 = arm
    solver = ClikController(model, "effector_body", task="position", alpha=5.0, dt=0.01, method="it")
    x, velocity = solver.value(q0), np.array([0.05, 0.0, 0.0])
    q = q0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)  # the prediction is exact here: constant velocity
        for k in range(100):
            q = solver.step(q, x + k * 0.01 * velocity, velocity)
    assert np.linalg.norm(solver.error(q, x + 100 * 0.01 * velocity)) < 1e-5  # [m]


def test_each_solver_has_its_own_data(arm):
    model, _ = arm
    data = model.createData()
    first = ClikController(model, "effector_body", data=data)
    second = ClikController(model, "effector_body")
    assert first.data is data and first.stepper.data is data and second.data is not data


def test_wrong_shapes_are_named(arm):
    model, q0 = arm
    solver = ClikController(model, "effector_body", task="pose")
    with pytest.raises(InvalidArgument, match="x_d"):
        solver.step(q0, np.zeros(3), np.zeros(6))


def readme_loop(robot, path, q0):
    """The README's controller loop, as written there."""
    solver = ClikController(robot, "panda_hand", path=path, method="it")
    q = q0
    trajectory = [q]
    for _ in range(path.n_steps):
        q = solver.step(q)
        trajectory.append(q)
    return np.array(trajectory)


def test_the_readme_loop_matches_run_with_the_trapezoid():
    panda = clik_pin.load_robot("panda")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])
    x0 = make_task("position", panda.model, "panda_hand").value(panda.model.createData(), q0)
    path = clik_pin.circle(x0 + [0.0, -0.05, 0.0], 0.05, 200, 0.01, normal=[1, 0, 0], start_angle=np.pi / 2)
    # a position path on a pose-task default would not fit: the loop uses the position task
    solver = ClikController(panda, "panda_hand", path=path, task="position")
    whole = clik_pin.run(panda, "panda_hand", path, q0, task="position")
    q = q0
    for k in range(path.n_steps):
        q = solver.step(q)
        np.testing.assert_allclose(q, whole.q[k + 1], rtol=0, atol=1e-9)
    task = make_task("pose", panda.model, "panda_hand")
    pose_start = task.value(panda.model.createData(), q0)
    pose_path = geodesic(pose_start, offset_target("pose", pose_start, [0.05, 0, 0], [0, 0, 20]), 100, 0.01, ops=task)
    np.testing.assert_allclose(readme_loop(panda, pose_path, q0), clik_pin.run(panda, "panda_hand", pose_path, q0).q,
                               rtol=0, atol=1e-9)


def test_the_trapezoid_without_next_samples_warns_once(arm):
    model, q0 = arm
    solver = ClikController(model, "effector_body", method="it")
    x, v = solver.value(q0), np.zeros(6)
    with pytest.warns(ClikWarning, match="x_d_next"):
        solver.step(q0, x, v)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ClikWarning)
        solver.step(q0, x, v)  # once is enough
        ClikController(model, "effector_body", method="ee").step(q0, x, v)  # explicit Euler needs no next sample


def test_a_path_controller_refuses_samples_and_steps_past_its_end(arm):
    model, q0 = arm
    task = make_task("pose", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.02, 0, 0]), 3, 0.01, ops=task)
    solver = ClikController(model, "effector_body", path=path)
    with pytest.raises(InvalidArgument, match="follows its path"):
        solver.step(q0, x0, np.zeros(6))
    q = q0
    for _ in range(3):
        q = solver.step(q)
    with pytest.raises(InvalidArgument, match="outside the path's steps 0..2"):
        solver.step(q)


@pytest.mark.parametrize("method", ["ee", "it"])
def test_arrays_handed_over_as_they_are_step_like_converted_inputs(arm, method):
    """float64 arrays go to the core unconverted; lists, SE3 and other dtypes through the checks: the same θ[k+1]."""

    model, q0 = arm
    controller = ClikController(model, "effector_body", method=method)
    x = controller.value(q0)
    target = pin.XYZQUATToSE3(x)
    target.translation += np.array([0.01, 0.0, -0.01])
    x_d, dx_d = pin.SE3ToXYZQUAT(target), np.array([0.1, 0.0, -0.1, 0.0, 0.2, 0.0])
    x_next = controller.task.integrate(x_d, 0.01 * dx_d)
    arrays = controller.step(q0, x_d, dx_d, x_next, dx_d)
    assert controller.last_record is not None and controller.last_record.q is arrays
    converted = [
        controller.step(list(q0), list(x_d), list(dx_d), list(x_next), list(dx_d)),  # lists
        controller.step(tuple(q0), target, dx_d, x_next, dx_d),  # a pin type with a list
        controller.step(np.asfortranarray(np.c_[q0, q0])[:, 0], x_d, dx_d, x_next, dx_d),  # a strided view
    ]
    for q in converted:
        np.testing.assert_allclose(q, arrays, rtol=0, atol=SAME)
    with pytest.raises(InvalidArgument, match="q must be finite"):
        controller.step(np.r_[q0[:-1], np.nan], x_d, dx_d, x_next, dx_d)
    with pytest.raises(InvalidArgument, match="q must have shape"):
        controller.step(q0[:-1], x_d, dx_d, x_next, dx_d)
