"""The controller and the model it was given: it follows changes (placements, limits), refuses a
changed structure, takes Pinocchio's types on the fast route and is safe to share between threads."""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest

from clik_pin.controller import ClikController
from clik_pin.exceptions import InvalidArgument
from clik_pin.paths import geodesic, straight_line
from clik_pin.reference import ReferenceController
from clik_pin.tasks import make_task

#: Same arithmetic on the same inputs: agreement to round-off.
SAME = 1e-12
#: The controller on the compiled core, and on the reference numerics (the oracle).
CONTROLLERS = {"core": ClikController, "reference": ReferenceController}


@pytest.fixture()
def arm():
    """A fresh 6-joint sample arm (the tests change it in place) and a start inside its limits."""
    model = pin.buildSampleModelManipulator()
    q0 = pin.integrate(model, pin.neutral(model), np.array([0.3, -0.4, 0.6, 0.2, 0.5, -0.3]))
    return model, q0


def _line(model, q0, n=40):
    task = make_task("position", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    return straight_line(x0, [0.05, -0.03, 0.04], n, 0.01)


def _steps(controller, q0, n):
    q = q0
    for _ in range(n):
        q = controller.step(q)
    return q


@pytest.mark.parametrize("engine", CONTROLLERS)
def test_changed_limits_are_followed_like_a_new_controller(arm, engine):
    model, q0 = arm
    path = _line(model, q0)
    controller = CONTROLLERS[engine](model, "effector_body", path=path, method="it")
    q = _steps(controller, q0, 10)
    model.upperPositionLimit[1] = q[1] + 1e-3  # joint 2 may move 1 mrad more
    model.velocityLimit[0] = 0.05  # [rad/s]
    fresh = CONTROLLERS[engine](model, "effector_body", path=path, method="it")
    fresh.k = controller.k
    q_followed, q_fresh = q, q
    for _ in range(20):
        q_followed, q_fresh = controller.step(q_followed), fresh.step(q_fresh)
        np.testing.assert_allclose(q_followed, q_fresh, rtol=0, atol=SAME)
    assert q_followed[1] <= model.upperPositionLimit[1] + 1e-12
    assert controller.last_saturated is not None and controller.last_saturated.any()


@pytest.mark.parametrize("engine", CONTROLLERS)
def test_a_moved_frame_is_followed_like_a_new_controller(arm, engine):
    model, q0 = arm
    path = _line(model, q0)
    controller = CONTROLLERS[engine](model, "effector_body", path=path, method="ee")
    q = _steps(controller, q0, 5)
    frame = model.getFrameId("effector_body")
    model.frames[frame].placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])) * model.frames[frame].placement
    fresh = CONTROLLERS[engine](model, "effector_body", path=path, method="ee")
    fresh.k = controller.k
    np.testing.assert_allclose(controller.step(q), fresh.step(q), rtol=0, atol=SAME)


def test_the_core_and_python_follow_a_changed_model_alike(arm):
    model, q0 = arm
    path = _line(model, q0)
    core = ClikController(model, "effector_body", path=path, method="it")
    python = ReferenceController(model, "effector_body", path=path, method="it")
    q_core = q_python = q0
    for k in range(path.n_steps):
        if k == 15:
            model.lowerPositionLimit[2] = q_core[2] - 2e-3
            model.upperPositionLimit[2] = q_core[2] + 2e-3
        q_core, q_python = core.step(q_core), python.step(q_python)
        # equal to round-off, which the held joint's re-solve amplifies to ~1e-10 here; an engine
        # that kept the old limits would be off by millimetres
        np.testing.assert_allclose(q_core, q_python, rtol=0, atol=1e-8)
    assert abs(q_core[2] - np.clip(q_core[2], model.lowerPositionLimit[2], model.upperPositionLimit[2])) <= 1e-12


@pytest.mark.parametrize("engine", CONTROLLERS)
def test_a_changed_structure_is_refused(arm, engine):
    model, q0 = arm
    controller = CONTROLLERS[engine](model, "effector_body", path=_line(model, q0))
    controller.step(q0)
    model.addFrame(pin.Frame("extra", 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    with pytest.raises(InvalidArgument, match="structure .* changed .* build a new ClikController"):
        controller.step(q0)


@pytest.mark.parametrize("engine", CONTROLLERS)
def test_one_controller_shared_by_threads_steps_every_cycle_once(arm, engine):
    model, q0 = arm
    path = _line(model, q0, n=400)
    controller = CONTROLLERS[engine](model, "effector_body", path=path, method="ee", limits=False)
    errors: list[BaseException] = []

    def work() -> None:
        try:
            for _ in range(100):
                controller.step(q0)
        except BaseException as error:  # noqa: BLE001 - handed to the main thread
            errors.append(error)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert controller.k == 400


def test_step_refuses_none_and_takes_numpy_integers(arm):
    model, q0 = arm
    controller = ClikController(model, np.int64(model.getFrameId("effector_body")), path=_line(model, q0))
    with pytest.raises(InvalidArgument, match=r"q must be the configuration θ\[k\], shape \(6,\), got None"):
        controller.step(None)
    np.testing.assert_allclose(controller.step(q0, k=np.int64(3)), controller.step(q0, k=3), rtol=0, atol=0)
    with pytest.raises(InvalidArgument, match="k must be an integer cycle"):
        controller.step(q0, k=1.5)


# ----------------------------------------------------------------------------- input frames


def _pose_line(model, q0):
    task = make_task("pose", model, "effector_body")
    start = pin.XYZQUATToSE3(task.value(model.createData(), q0))
    target = start * pin.SE3(pin.rpy.rpyToMatrix(0.2, -0.1, 0.3), np.array([0.03, -0.02, 0.04]))
    return geodesic(start, target, 30, 0.01, ops=task)


@pytest.mark.parametrize("frame", [pin.WORLD, pin.LOCAL_WORLD_ALIGNED])
def test_a_motion_in_a_named_frame_gives_the_body_twist_trajectory(arm, frame):
    """The path's Δx_d is the desired frame's body twist; the same motion given in WORLD or LWA is converted back."""
    model, q0 = arm
    path = _pose_line(model, q0)
    body = ClikController(model, "effector_body", method="it")
    named = ClikController(model, "effector_body", method="it", velocity_frame=frame)
    q_body = q_named = q0
    for k in range(path.n_steps):
        placements = [pin.XYZQUATToSE3(path.x_d[i]) for i in (k, k + 1)]
        twists = [pin.Motion(path.dx_d[i]) for i in (k, k + 1)]
        if frame == pin.WORLD:
            given = [m.act(v) for m, v in zip(placements, twists, strict=True)]
        else:
            given = [pin.Motion(m.rotation @ v.linear, m.rotation @ v.angular)
                     for m, v in zip(placements, twists, strict=True)]
        q_body = body.step(q_body, path.x_d[k], path.dx_d[k], path.x_d[k + 1], path.dx_d[k + 1])
        q_named = named.step(q_named, placements[0], given[0], placements[1], given[1])
        np.testing.assert_allclose(q_named, q_body, rtol=0, atol=1e-10)


def test_a_motion_without_a_named_frame_is_refused(arm):
    model, q0 = arm
    controller = ClikController(model, "effector_body")
    x = controller.value(q0)
    with pytest.raises(InvalidArgument, match="pin.Motion, which carries no frame: name it"):
        controller.step(q0, x, pin.Motion.Zero(), x, np.zeros(6))


def test_velocity_frames_a_task_cannot_take_are_refused(arm):
    model, q0 = arm
    with pytest.raises(InvalidArgument, match="position task takes its velocity in world axes"):
        ClikController(model, "effector_body", task="position", velocity_frame=pin.LOCAL)
    with pytest.raises(InvalidArgument, match="velocity_frame must be None"):
        ClikController(model, "effector_body", velocity_frame="world")
    with pytest.raises(InvalidArgument, match="a path's Δx_d is in the task's frame"):
        ClikController(model, "effector_body", path=_line(model, q0), velocity_frame=pin.WORLD)


def test_an_orientation_velocity_in_world_axes_is_rotated_into_the_desired_frame(arm):
    model, q0 = arm
    task = make_task("orientation", model, "effector_body")
    x = task.value(model.createData(), q0)
    omega_body = np.array([0.1, -0.2, 0.3])
    rotation = pin.Quaternion(x[3], x[0], x[1], x[2]).matrix()
    body = ClikController(model, "effector_body", task="orientation", method="ee")
    world = ClikController(model, "effector_body", task="orientation", method="ee",
                           velocity_frame=pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(world.step(q0, x, rotation @ omega_body), body.step(q0, x, omega_body),
                               rtol=0, atol=SAME)


# ----------------------------------------------------------------------------- the fast route


def test_pinocchio_types_reach_the_core_without_the_python_conversions(arm, monkeypatch):
    """pin.SE3, 4×4 and 3×3 matrices, pin.Quaternion and pin.Motion step without clik_pin.poses' conversions."""
    model, q0 = arm
    pose = ClikController(model, "effector_body", method="it", velocity_frame=pin.LOCAL)
    orientation = ClikController(model, "effector_body", task="orientation", method="it")
    x_pose, x_rotation = pose.value(q0), orientation.value(q0)
    dx = np.array([0.1, 0.0, -0.1, 0.0, 0.2, 0.0])
    expected_pose = pose.step(q0, x_pose, dx, x_pose, dx)
    expected_rotation = orientation.step(q0, x_rotation, dx[3:], x_rotation, dx[3:])

    def no_conversion(*args, **kwargs):
        raise AssertionError("the Python conversion ran")

    monkeypatch.setattr("clik_pin.controller.task_value", no_conversion)
    monkeypatch.setattr("clik_pin.controller.task_velocity", no_conversion)
    placement = pin.XYZQUATToSE3(x_pose)
    for target in (placement, placement.homogeneous, np.asfortranarray(placement.homogeneous)):
        np.testing.assert_allclose(pose.step(q0, target, pin.Motion(dx), target, pin.Motion(dx)), expected_pose,
                                   rtol=0, atol=SAME)
    quaternion = pin.Quaternion(x_rotation[3], x_rotation[0], x_rotation[1], x_rotation[2])
    for target in (quaternion, quaternion.matrix()):
        np.testing.assert_allclose(orientation.step(q0, target, dx[3:], target, dx[3:]), expected_rotation,
                                   rtol=0, atol=SAME)


def test_matrices_that_are_not_poses_are_named(arm):
    model, q0 = arm
    controller = ClikController(model, "effector_body", method="ee")
    x = controller.value(q0)
    skewed = pin.XYZQUATToSE3(x).homogeneous
    skewed[0, 1] += 0.1
    with pytest.raises(InvalidArgument, match="but not a rotation"):
        controller.step(q0, skewed, np.zeros(6))
    not_homogeneous = pin.XYZQUATToSE3(x).homogeneous
    not_homogeneous[3, 0] = 1.0
    with pytest.raises(InvalidArgument, match="not homogeneous"):
        controller.step(q0, not_homogeneous, np.zeros(6))


def test_a_floating_base_is_held_by_the_controller_unless_freed():
    """As clik_pin.run: a free-flyer base stays bit for bit by default; free_base=True lets it move."""
    model = pin.buildSampleModelHumanoidRandom()
    q0 = pin.neutral(model)
    frame = model.frames[model.nframes - 1].name
    held = ClikController(model, frame, task="position", method="ee", limits=False)
    freed = ClikController(model, frame, task="position", method="ee", limits=False, free_base=True)
    x = held.value(q0)
    target, velocity = x + np.array([0.02, 0.0, 0.02]), np.zeros(3)
    q_held = held.step(q0, target, velocity)
    q_freed = freed.step(q0, target, velocity)
    np.testing.assert_array_equal(q_held[:7], q0[:7])
    assert np.abs(q_freed[:7] - q0[:7]).max() > 1e-6


def test_the_controller_checks_the_iteration_budget_like_run(arm):
    """A gain whose paper budget M = ⌊5(1+α)⌋ passes the core's integers is refused at construction, as run() refuses it."""
    model, q0 = arm
    with pytest.raises(InvalidArgument, match="iteration"):
        ClikController(model, "effector_body", method="it", iterations="paper", alpha=1e12)
