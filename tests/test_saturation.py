"""Joint limits as constraints of the step: the SNS saturation (clik_pin.saturation)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.integrators import PinocchioSpace
from clik_pin.reference.law import ClikLaw
from clik_pin.paths import geodesic, offset_target
from clik_pin.reference.saturated import SaturatedLaw
from clik_pin.reference.sns import saturate, task_scale
from clik_pin.saturation import VelocityBounds
from clik_pin.tasks import make_task

#: Round-off of a small least-squares solve.
SOLVE_TOL = 1e-10
#: Finite-difference step and tolerance for derivatives (as pink and mink).
FD_STEP, FD_TOL = 1e-6, 1e-5


def pinv_solve(jacobian, task_vector):
    return np.linalg.pinv(jacobian) @ task_vector


def test_a_feasible_velocity_is_the_minimum_norm_one():
    jacobian = np.array([[1.0, 2.0, 0.5]])
    result = saturate(jacobian, np.array([0.3]), -np.ones(3), np.ones(3), pinv_solve)
    np.testing.assert_allclose(result.velocity, pinv_solve(jacobian, np.array([0.3])), rtol=0, atol=SOLVE_TOL)
    assert result.scale == 1.0 and not result.saturated.any()


def test_held_joints_are_replaced_by_the_others():
    # J = [1, 1, 0.1], t = 2.05, |v_i| <= 1: v0 and v1 are held at 1, v2 = 0.05 / 0.1 = 0.5 keeps J v = t.
    result = saturate(np.array([[1.0, 1.0, 0.1]]), np.array([2.05]), -np.ones(3), np.ones(3), pinv_solve)
    np.testing.assert_allclose(result.velocity, [1.0, 1.0, 0.5], rtol=0, atol=SOLVE_TOL)
    assert result.saturated.tolist() == [True, True, False] and result.scale == 1.0


def test_an_infeasible_task_is_scaled_to_the_largest_feasible_share():
    # J = [1, 1], t = 3, |v_i| <= 1: at most J v = 2, so s = 2/3 with v = (1, 1).
    result = saturate(np.array([[1.0, 1.0]]), np.array([3.0]), -np.ones(2), np.ones(2), pinv_solve)
    assert result.scale == pytest.approx(2.0 / 3.0, abs=1e-12)
    np.testing.assert_allclose(result.velocity, [1.0, 1.0], rtol=0, atol=SOLVE_TOL)


def test_random_boxes_are_kept_and_the_scale_never_beats_the_linear_program():
    linprog = pytest.importorskip("scipy.optimize").linprog
    rng = np.random.default_rng(7)
    for _ in range(300):
        rows, columns = 3, int(rng.integers(3, 8))
        jacobian = rng.normal(size=(rows, columns))
        task_vector = 3.0 * rng.normal(size=rows)
        lower, upper = -rng.uniform(0.0, 1.5, columns), rng.uniform(0.0, 1.5, columns)
        result = saturate(jacobian, task_vector, lower, upper, pinv_solve)
        assert np.all(result.velocity >= lower) and np.all(result.velocity <= upper)
        np.testing.assert_allclose(jacobian @ result.velocity, result.scale * task_vector, rtol=0, atol=1e-9)
        # max s subject to J v = s t, lower <= v <= upper, 0 <= s <= 1 (the optimum SNS approaches)
        program = linprog(
            np.r_[np.zeros(columns), -1.0], A_eq=np.c_[jacobian, -task_vector], b_eq=np.zeros(rows),
            bounds=[*zip(lower, upper, strict=True), (0.0, 1.0)],
        )
        assert result.scale <= -program.fun + 1e-9


def test_task_scale_bounds_each_free_coordinate():
    a, b = np.array([2.0, -1.0, 0.0]), np.array([0.0, 0.5, 0.2])
    scale, critical = task_scale(a, b, -np.ones(3), np.ones(3), np.ones(3, dtype=bool))
    assert scale == pytest.approx(0.5) and critical == 0  # 2 s <= 1
    scale, _ = task_scale(a, np.array([0.0, 0.5, 2.0]), -np.ones(3), np.ones(3), np.ones(3, dtype=bool))
    assert scale == 0.0  # coordinate 2 is outside whatever s is


def test_the_box_of_a_step_respects_position_and_speed_limits():
    model = pin.Model()
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.addJoint(base, pin.JointModelRZ(), pin.SE3.Identity(), "j1", np.zeros(1), np.ones(1), -np.ones(1), np.ones(1))
    bounds = VelocityBounds(model, np.r_[np.full(6, np.inf), 2.0])
    assert bounds.q_index.tolist() == [7] and bounds.v_index.tolist() == [6]
    q = pin.neutral(model)
    q[7] = 0.99
    lower, upper = bounds.box(q, 0.1)
    np.testing.assert_allclose(upper[6], 0.1, rtol=1e-12)  # (1 - 0.99) / 0.1 before the 2 rad/s speed limit
    assert lower[6] == -2.0 and np.all(np.isinf(lower[:6]))
    q[7] = 1.0
    assert bounds.box(q, 0.1)[1][6] == 0.0  # at the bound: no motion beyond it


@pytest.mark.parametrize(("kind", "share"), [("position", 0.9), ("pose", 0.98)])
def test_the_saturated_law_derivative_matches_finite_differences(kind, share):
    """With the held set fixed (the derivative Newton uses; a scaled step also holds s fixed); the
    pose task's error Jacobian is not −J, so it checks that the task's own E is used."""
    panda = clik_pin.load_robot("panda")
    model = panda.model
    q = np.array([0.1, -0.5, 0.2, -2.0, 0.1, 1.6, 2.85, 0.02, 0.02])
    task = make_task(kind, model, "panda_hand")
    x0 = task.value(model.createData(), q)
    path = geodesic(x0, offset_target(kind, x0, [0.05, 0.08, -0.05], [10, -20, 30] if kind == "pose" else [0, 0, 0]),
                    10, 0.01, ops=task)
    free = ClikLaw(task, path, 5.0)
    unconstrained = free.velocity(free.evaluate(q), 5)
    bounds = VelocityBounds(model, np.full(model.nv, share * np.max(np.abs(unconstrained))))  # one joint too fast
    law = SaturatedLaw(ClikLaw(task, path, 5.0), bounds, 0.01)
    law.begin_step(q, 0)
    kinematics = law.evaluate(q)
    held = law.saturation(kinematics, 5)
    assert held.saturated.any() and held.scale == 1.0  # a held joint, the task kept by the others
    analytic = law.velocity_jacobian(kinematics, held.velocity, 5)
    space = PinocchioSpace(model)
    numeric = np.empty_like(analytic)
    for i in range(model.nv):
        step = np.zeros(model.nv)
        step[i] = FD_STEP
        plus = law.velocity(law.evaluate(space.integrate(q, step)), 5)
        minus = law.velocity(law.evaluate(space.integrate(q, -step)), 5)
        numeric[:, i] = (plus - minus) / (2 * FD_STEP)
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=FD_TOL)
