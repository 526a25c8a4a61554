"""Joint limits as constraints of the step on real arms: the path kept, no limit crossed at any step.

Limits are checked against the model's own ``lowerPositionLimit``/``upperPositionLimit`` in the
test, never through the result's records.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_Q7_AT_LIMIT, UR5_HOME, run_on, ur5_limit_case

import clik_pin
from clik_pin.defaults import start_configuration
from clik_pin.exceptions import ClikWarning, InvalidArgument
from clik_pin.integrators import METHOD_NAMES, PinocchioSpace
from clik_pin.limits import JointClamp, JointLimits
from clik_pin.reference.clamp import LimitedSpace
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

N, DT, ALPHA = 300, 0.01, 5.0
#: The path is followed when the final error is within these (the issue's bar).
LINEAR_TOL, ANGULAR_TOL = 1e-4, 1e-3  # [m], [rad]


def quiet_run(*args, engine: str = "core", **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)
        return run_on(engine, *args, **kwargs)


def model_violation(model: pin.Model, q: np.ndarray) -> float:
    """Largest excursion of any θ[k] beyond the model's finite position limits [rad]."""
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    finite = (np.abs(lower) < 1e10) & (np.abs(upper) < 1e10)
    return float(max(np.max(np.maximum(lower[finite] - q[:, finite], q[:, finite] - upper[finite])), 0.0))


@pytest.mark.parametrize(("method", "solver"), [*((m, "fixed-point") for m in METHOD_NAMES), ("it", "newton"),
                                                ("ie", "quasi-newton")])
def test_panda_keeps_the_pose_with_q7_held_at_its_limit(panda, panda_q7_case, method, solver):
    task, path = panda_q7_case
    result = quiet_run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, method=method, solver=solver,
                       theta=0.65 if method == "theta" else None, alpha=ALPHA)
    assert result.n_steps == N and model_violation(panda.model, result.q) == 0.0  # exactly, at every step
    assert np.linalg.norm(result.error[-1][:3]) <= LINEAR_TOL and np.linalg.norm(result.error[-1][3:]) <= ANGULAR_TOL
    assert np.max(result.q[:, 6]) == pytest.approx(panda.model.upperPositionLimit[6], abs=1e-12)  # q7 reaches its bound
    assert result.saturated[:, 6].any() and not result.saturated[:, :6].any()
    assert result.status == "ok"
    assert any(w["kind"] == "limit" and "panda_joint7" in w["message"] for w in result.warnings)


def test_the_clamp_leaves_the_path_and_says_limited(panda, panda_q7_case):
    task, path = panda_q7_case
    result = quiet_run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, limits="clamp")
    assert model_violation(panda.model, result.q) == 0.0
    assert np.linalg.norm(result.error[-1][3:]) > 0.05  # [rad]: q7 clipped, nothing compensates
    assert result.status == "limited" and result.saturated[:, 6].any()
    assert any("the clamp clipped panda_joint7" in w["message"] for w in result.warnings)


def test_without_limits_the_crossing_is_warned_about(panda, panda_q7_case):
    task, path = panda_q7_case
    with pytest.warns(ClikWarning, match="kept no joint limits"):
        result = clik_pin.run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, limits=False)
    assert model_violation(panda.model, result.q) > 0.05
    assert result.status == "ok" and result.saturated.shape == (N, panda.model.nv) and not result.saturated.any()
    (crossing,) = [w for w in result.warnings if w["kind"] == "limit"]
    assert "'panda_joint7' reached" in crossing["message"]


@pytest.fixture(scope="module")
def ur5():
    return clik_pin.load_robot("ur5")


def test_ur5_follows_a_path_with_the_elbow_held_at_an_installation_limit(ur5):
    model, task, path = ur5_limit_case(ur5, "elbow")  # the elbow may open 0.05 rad more
    free = quiet_run(model, "tool0", path, UR5_HOME, task=task, limits=False)
    assert model_violation(model, free.q) > 0.01  # the unconstrained solution crosses the limit
    result = quiet_run(model, "tool0", path, UR5_HOME, task=task)
    assert model_violation(model, result.q) == 0.0 and result.saturated[:, 2].sum() > 50
    assert np.linalg.norm(result.error[-1]) <= LINEAR_TOL and result.status == "ok"


def test_ur5_path_that_no_joint_set_can_follow_ends_limited_with_the_scale(ur5, tmp_path):
    model, task, path = ur5_limit_case(ur5, "pan")  # shoulder pan at its upper limit; the path needs it to grow
    result = quiet_run(model, "tool0", path, UR5_HOME, task=task)
    assert model_violation(model, result.q) == 0.0
    assert result.status == "limited" and np.min(result.task_scale) < 0.5 and result.saturated[:, 0].any()
    assert np.linalg.norm(result.error[-1][:3]) > 0.05
    saved = clik_pin.load(result.save(tmp_path / "limited.npz"))
    assert saved.status == "limited"
    np.testing.assert_array_equal(saved.task_scale, result.task_scale)


def test_velocity_limits_are_kept_by_the_step(panda, panda_q7_case):
    task, path = panda_q7_case
    speed = np.full(panda.model.nv, 0.5)  # [rad/s]
    result = quiet_run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, velocity_limits=speed)
    rates = np.abs(np.diff(result.q, axis=0)) / DT
    assert np.max(rates) <= 0.5 * (1 + 1e-9)
    assert np.min(result.task_scale) < 1.0  # the turn needs more than 0.5 rad/s somewhere


def test_continuous_joints_and_nq_different_from_nv():
    kinova = clik_pin.load_robot("kinova")
    model = kinova.model
    assert model.nq != model.nv
    task = make_task("pose", model, "j2s6s200_end_effector")
    q0 = start_configuration(kinova)
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0.0, -0.05], [0, 0, 30]), N, DT, ops=task)
    result = quiet_run(kinova, "j2s6s200_end_effector", path, q0, task=task, solver="newton")
    assert model_violation(model, result.q) == 0.0 and result.status == "ok"


def test_a_start_outside_the_limits_is_rejected(panda, panda_q7_case):
    task, path = panda_q7_case
    q0 = PANDA_Q7_AT_LIMIT.copy()
    q0[3] = 0.5  # joint 4 must stay in [-3.07, -0.07]
    with pytest.raises(InvalidArgument, match="joint 'panda_joint4' = 0.5 not in"):
        clik_pin.run(panda, "panda_hand", path, q0, task=task)


def test_limited_space_clamps_only_scalar_joints():
    model = pin.Model()
    free = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.addJoint(free, pin.JointModelRZ(), pin.SE3.Identity(), "j1", np.zeros(1), np.ones(1), -np.ones(1), np.ones(1))
    limits = JointLimits.from_model(model)
    assert limits.bounded.tolist() == [False] * 7 + [True]
    space = LimitedSpace(PinocchioSpace(model), JointClamp(limits))
    q = space.integrate(pin.neutral(model), np.r_[np.zeros(3), 4.0, 0, 0, 5.0])
    assert q[-1] == 1.0 and list(space.last_clamped) == [7]
    np.testing.assert_allclose(np.linalg.norm(q[3:7]), 1.0, atol=1e-12)


def test_a_mobile_manipulator_keeps_the_hand_pose_with_its_torso_at_its_limit():
    """The issue's common case: TIAGo (nq = 14 ≠ nv = 12, continuous wheels) with the torso lift at 0 m."""
    tiago = clik_pin.load_robot("tiago_no_hand")
    model = tiago.model
    q0 = pin.neutral(model)
    q0[1:8] = [0.4, -0.5, -1.0, 1.5, 0.0, 0.5, 0.0]  # the arm; torso lift q0[0] = 0 is its lower limit
    task = make_task("pose", model, "arm_tool_link")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.0, 0.0, -0.1], [0, 0, 20]), N, DT, ops=task)
    free = quiet_run(tiago, "arm_tool_link", path, q0, task=task, limits=False)
    assert np.min(free.q[:, 0]) < -0.1  # [m]: the minimum-norm answer lowers the torso through the floor
    result = quiet_run(tiago, "arm_tool_link", path, q0, task=task)
    assert model_violation(model, result.q) == 0.0 and result.saturated[:, 0].all()
    assert np.linalg.norm(result.error[-1][:3]) <= LINEAR_TOL and np.linalg.norm(result.error[-1][3:]) <= ANGULAR_TOL
    assert result.status == "ok"


def test_the_clamp_on_the_compiled_core_keeps_the_same_records(panda, panda_q7_case):

    task, path = panda_q7_case
    python = quiet_run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, limits="clamp", engine="reference")
    core = quiet_run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, limits="clamp", engine="core")
    assert python.meta["engine"] == "reference" and "engine" not in core.meta
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(core.saturated, python.saturated)
    np.testing.assert_array_equal(core.task_scale, python.task_scale)
    assert core.status == python.status == "limited" and core.meta["limits"] == python.meta["limits"]


def test_speed_limits_alone_on_a_model_without_position_limits():
    """An array of speed limits on an arm with no position limits saturates the speeds only."""
    model = pin.buildSampleModelManipulator()
    model.lowerPositionLimit[:] = -np.inf
    model.upperPositionLimit[:] = np.inf
    q0 = pin.integrate(model, pin.neutral(model), np.array([0.3, -0.4, 0.6, 0.2, 0.5, -0.3]))
    task = make_task("position", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("position", x0, [0.1, 0.0, 0.0]), 50, DT, ops=task)
    result = quiet_run(model, "effector_body", path, q0, task=task, velocity_limits=np.full(model.nv, 0.2))
    assert result.params["limits"] == "saturate"
    assert np.max(np.abs(np.diff(result.q, axis=0))) / DT <= 0.2 * (1 + 1e-9)
