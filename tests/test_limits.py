"""Joint limits: never exceeded at any step, by any integrator, on a path that would leave them."""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import METHOD_NAMES, PinocchioSpace
from clik_pin.limits import JointLimits, LimitedSpace
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

#: Panda's "ready" configuration (example-robot-data's reference pose).
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])
FRAME = "panda_hand"
N, DT, ALPHA = 150, 0.01, 5.0
#: Fast implicit steps: stop at a 1e-10 rad alteration (at most 40 iterations).
ITERATIONS = "tol:1e-10,cap:40"


@pytest.fixture(scope="module")
def panda():
    return clik_pin.load_robot("panda")


@pytest.fixture(scope="module")
def setup(panda):
    task = make_task("pose", panda.model, FRAME)
    x0 = task.value(panda.model.createData(), PANDA_Q0)
    # Turning the hand 150° about the world z axis needs joint 7 beyond its 2.8973 rad limit.
    path = geodesic(x0, offset_target("pose", x0, rotate_deg=[0, 0, -150]), N, DT, ops=task)
    return task, path, JointLimits.from_model(panda.model)


def test_the_path_leaves_the_limits_without_them(panda, setup):
    task, path, limits = setup
    free = clik_pin.run(panda, FRAME, path, PANDA_Q0, method="it", alpha=ALPHA, task=task, iterations=ITERATIONS)
    assert max(limits.violation(q) for q in free.q) > 0.05  # [rad]
    assert "limits" not in free.meta


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_limits_hold_at_every_step_and_the_result_says_so(panda, setup, method):
    task, path, limits = setup
    result = clik_pin.run(
        panda, FRAME, path, PANDA_Q0, method=method, theta=0.65 if method == "theta" else None,
        alpha=ALPHA, task=task, iterations=ITERATIONS, limits=True,
    )
    lower, upper = panda.model.lowerPositionLimit, panda.model.upperPositionLimit
    assert result.n_steps == N
    assert np.all(result.q >= lower) and np.all(result.q <= upper)  # exactly, every step
    report = result.meta["limits"]
    assert report["active"] and report["clamped_joints"] == ["panda_joint7"]
    assert "panda_joint7" in report["message"] and "LIMITS" in result.summary()
    assert np.linalg.norm(result.error[-1][3:]) > 0.01  # honest: the final orientation is not reached


def test_velocity_limits_scale_the_step(panda, setup):
    task, path, _ = setup
    speed = np.full(panda.model.nv, 0.8)  # [rad/s]
    result = clik_pin.run(panda, FRAME, path, PANDA_Q0, method="ee", alpha=ALPHA, task=task, velocity_limits=speed)
    rates = np.abs(np.diff(result.q, axis=0)) / DT
    assert np.max(rates) <= 0.8 + 1e-9
    assert result.meta["limits"]["velocity_scaled_steps"] > 0


def test_a_start_outside_the_limits_is_rejected(panda, setup):
    task, path, _ = setup
    q0 = PANDA_Q0.copy()
    q0[3] = 0.5  # joint 4 must stay in [-3.07, -0.07]
    with pytest.raises(InvalidArgument, match="joint 'panda_joint4' = 0.5 not in"):
        clik_pin.run(panda, FRAME, path, q0, task=task, limits=True)


def test_limited_space_clamps_only_scalar_joints():
    import pinocchio as pin

    model = pin.Model()
    free = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.addJoint(free, pin.JointModelRZ(), pin.SE3.Identity(), "j1", np.zeros(1), np.ones(1), -np.ones(1), np.ones(1))
    limits = JointLimits.from_model(model)
    assert limits.bounded.tolist() == [False] * 7 + [True]
    space = LimitedSpace(PinocchioSpace(model), limits)
    q = space.integrate(pin.neutral(model), np.r_[np.zeros(3), 4.0, 0, 0, 5.0])
    assert q[-1] == 1.0 and list(space.last_clamped) == [7]
    np.testing.assert_allclose(np.linalg.norm(q[3:7]), 1.0, atol=1e-12)
