"""Kinematics through the clik_pin API against the paper arm's closed form and finite differences.

tests/test_screw.py checks the URDF with raw Pinocchio calls; here the same truths check
what the algorithm uses: ``PositionTask.kinematics`` (one pass: x and J), the CLIK law
``ClikLaw.velocity`` (eqs. 8-9) and ``Task.jacobian_derivatives`` (eq. 16's ∂J/∂θ_i).

Closed form of the elbow arm (paper Section 4, eqs. 47-49), with s_ij = sin(θ_i + θ_j):
p(θ) = R_z(θ1)·(0, y, z), y = −(l1 s2 + l2 s23), z = l1 c2 + l2 c23, and its Jacobian by hand:
∂p/∂θ1 = (−c1 y, −s1 y, 0), ∂p/∂θ2 = (s1 z, −c1 z, y), ∂p/∂θ3 = (s1 l2 c23, −c1 l2 c23, −l2 s23).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin import PositionTask, SingularJacobian, load_robot, straight_line
from clik_pin.reference.law import ClikLaw
from clik_pin.paper import get_scenario
from clik_pin.tools.screw import ScrewArm, ScrewJoint, urdf_string

L1 = L2 = 1.0  # [m], eqs. (48)-(49)
FK_TOL = 1e-12  # [m]: Pinocchio and the closed form differ by rounding only
JAC_TOL = 1e-12  # [m/rad]
FD_STEP = 1e-6  # [rad]
FD_TOL = 1e-7  # central differences: O(h²)·|∂³p| + O(eps/h) ≈ 1e-10 for unit-size arms
N_SAMPLES = 40


def closed_form_position(theta: np.ndarray) -> np.ndarray:
    t1, t2, t3 = theta
    y = -(L1 * math.sin(t2) + L2 * math.sin(t2 + t3))
    z = L1 * math.cos(t2) + L2 * math.cos(t2 + t3)
    return np.array([-math.sin(t1) * y, math.cos(t1) * y, z])


def closed_form_jacobian(theta: np.ndarray) -> np.ndarray:
    t1, t2, t3 = theta
    s1, c1 = math.sin(t1), math.cos(t1)
    y = -(L1 * math.sin(t2) + L2 * math.sin(t2 + t3))
    z = L1 * math.cos(t2) + L2 * math.cos(t2 + t3)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    return np.column_stack(
        [
            [-c1 * y, -s1 * y, 0.0],
            [s1 * z, -c1 * z, y],
            [s1 * L2 * c23, -c1 * L2 * c23, -L2 * s23],
        ]
    )


@pytest.fixture(scope="module")
def elbow():
    return load_robot("elbow3r")


@pytest.fixture(scope="module")
def configurations() -> np.ndarray:
    return np.random.default_rng(2024).uniform(-np.pi, np.pi, size=(N_SAMPLES, 3))


def test_position_task_matches_closed_form(elbow, configurations) -> None:
    task = PositionTask(elbow.model, "ee")
    data = elbow.model.createData()
    for theta in configurations:
        x, jacobian = task.kinematics(data, theta)
        np.testing.assert_allclose(x, closed_form_position(theta), rtol=0, atol=FK_TOL)
        np.testing.assert_allclose(jacobian, closed_form_jacobian(theta), rtol=0, atol=JAC_TOL)
        np.testing.assert_allclose(task.value(data, theta), x, rtol=0, atol=0)


def test_closed_form_jacobian_is_derivative_of_closed_form(configurations) -> None:
    """Guards the hand-derived Jacobian above by differentiating the closed form."""
    for theta in configurations[:10]:
        fd = np.column_stack(
            [
                (closed_form_position(theta + FD_STEP * e) - closed_form_position(theta - FD_STEP * e)) / (2 * FD_STEP)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(closed_form_jacobian(theta), fd, rtol=0, atol=FD_TOL)


def test_task_jacobian_matches_finite_differences_of_task_value(elbow, configurations) -> None:
    task = PositionTask(elbow.model, "ee")
    data = elbow.model.createData()
    for theta in configurations[:15]:
        _, jacobian = task.kinematics(data, theta)
        fd = np.column_stack(
            [
                (task.value(data, theta + FD_STEP * e) - task.value(data, theta - FD_STEP * e)) / (2 * FD_STEP)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(jacobian, fd, rtol=0, atol=FD_TOL)


def test_paper_home_and_initial_configuration(elbow) -> None:
    """Eq. (49): p(0) = (0, 0, l1 + l2); θ[0] = (0, 0, π/2) puts the tool at (0, −1, 1) = x_d[0]."""
    task = PositionTask(elbow.model, "ee")
    data = elbow.model.createData()
    np.testing.assert_allclose(task.value(data, np.zeros(3)), [0, 0, L1 + L2], rtol=0, atol=FK_TOL)
    scenario = get_scenario("paper")
    np.testing.assert_allclose(task.value(data, scenario.q0), scenario.path.x_d[0], rtol=0, atol=FK_TOL)


def _fd_jacobian_derivatives(task, data, theta: np.ndarray) -> np.ndarray:
    """[i] = ∂J/∂θ_i by central differences of the task Jacobian, shape (nv, dim, nv)."""
    nv = task.model.nv
    out = np.empty((nv, task.dim, nv))
    for i in range(nv):
        step = np.zeros(nv)
        step[i] = FD_STEP
        plus = task.kinematics(data, pin.integrate(task.model, theta, step))[1]
        minus = task.kinematics(data, pin.integrate(task.model, theta, -step))[1]
        out[i] = (plus - minus) / (2 * FD_STEP)
    return out


def test_jacobian_derivatives_match_finite_differences_elbow(elbow, configurations) -> None:
    task = PositionTask(elbow.model, "ee")
    data = elbow.model.createData()
    for theta in configurations[:15]:
        derivatives = task.jacobian_derivatives(data, theta)
        assert derivatives.shape == (3, 3, 3)
        np.testing.assert_allclose(derivatives, _fd_jacobian_derivatives(task, data, theta), rtol=0, atol=FD_TOL)


def test_jacobian_derivatives_are_symmetric_second_derivatives(elbow, configurations) -> None:
    """∂J[:, j]/∂θ_i = ∂²p/∂θ_i∂θ_j = ∂J[:, i]/∂θ_j for a position task on revolute joints."""
    task = PositionTask(elbow.model, "ee")
    data = elbow.model.createData()
    for theta in configurations[:10]:
        d = task.jacobian_derivatives(data, theta)
        np.testing.assert_allclose(d, np.transpose(d, (2, 1, 0)), rtol=0, atol=1e-12)


def test_jacobian_derivatives_random_arm_with_prismatic_joint() -> None:
    """A 5-joint arm with a prismatic joint and tilted axes, built by the screw builder."""
    s = 1 / math.sqrt(2)
    arm = ScrewArm(
        joints=(
            ScrewJoint("a", (0, 0, 1)),
            ScrewJoint("b", (s, s, 0), (0, 0, 0.3)),
            ScrewJoint("c", (0, 0, 1), (0.2, 0.1, 0.6), kind="prismatic"),
            ScrewJoint("d", (0, s, s), (0.1, 0.4, 0.9)),
            ScrewJoint("e", (1, 0, 0), (0.0, 0.5, 1.2)),
        ),
        home_ee=(0.1, 0.7, 1.4),
    )
    model = pin.buildModelFromXML(urdf_string(arm, "random5"))
    task = PositionTask(model, "ee")
    data = model.createData()
    rng = np.random.default_rng(16)
    for theta in rng.uniform(-1.0, 1.0, size=(10, model.nq)):
        np.testing.assert_allclose(
            task.jacobian_derivatives(data, theta), _fd_jacobian_derivatives(task, data, theta), rtol=0, atol=FD_TOL
        )


def test_clik_law_velocity_is_closed_form_solve(elbow) -> None:
    """Eqs. (8)-(9) with J from the closed form: Δθ = J⁻¹ (Δx_d[k] + α (x_d[k] − p(θ)))."""
    scenario = get_scenario("paper-consistent")
    alpha = 3.7
    law = ClikLaw(PositionTask(elbow.model, "ee"), scenario.path, alpha)
    rng = np.random.default_rng(9)
    checked = 0
    for theta in rng.uniform(-np.pi, np.pi, size=(60, 3)):
        jacobian = closed_form_jacobian(theta)
        if np.linalg.cond(jacobian) > 1e3:  # keep clear of the arm's singularities
            continue
        k = int(rng.integers(0, scenario.path.n_steps + 1))
        t = scenario.path.dx_d[k] + alpha * (scenario.path.x_d[k] - closed_form_position(theta))
        velocity = law.velocity(law.evaluate(theta), k)
        np.testing.assert_allclose(velocity, np.linalg.solve(jacobian, t), rtol=1e-10, atol=1e-10)
        checked += 1
    assert checked > 30
    assert law.evaluations == checked


def test_clik_law_at_stretched_arm_is_singular(elbow) -> None:
    """θ = 0: the arm is stretched along z, J loses rank (column 1 is zero)."""
    law = ClikLaw(PositionTask(elbow.model, "ee"), get_scenario("paper").path, 1.0)
    with pytest.raises(SingularJacobian, match=r"singular at step k=4"):
        law.velocity(law.evaluate(np.zeros(3)), 4)


@pytest.fixture(scope="module")
def panda7() -> pin.Model:
    """The panda arm with its two finger joints locked: 7 joints."""
    full = load_robot("panda").model
    fingers = [full.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")]
    return pin.buildReducedModel(full, fingers, pin.neutral(full))


PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # [rad], the usual ready pose


def test_redundant_law_is_minimum_norm(panda7: pin.Model) -> None:
    """7 joints, 3D task: Δθ solves J Δθ = t and equals the pseudo-inverse (minimum-norm) solution."""
    assert panda7.nq == 7
    task = PositionTask(panda7, "panda_hand")
    data = panda7.createData()
    x0 = task.value(data, PANDA_Q0)
    path = straight_line(x0, [0.05, 0.1, -0.05], 10, 0.01)
    law = ClikLaw(task, path, 10.0)
    rng = np.random.default_rng(7)
    for _ in range(10):
        theta = PANDA_Q0 + rng.normal(scale=0.2, size=7)
        kin = law.evaluate(theta)
        t = law.task_vector(kin, 3)
        velocity = law.velocity(kin, 3)
        np.testing.assert_allclose(kin.jacobian @ velocity, t, rtol=0, atol=1e-10)
        np.testing.assert_allclose(velocity, np.linalg.pinv(kin.jacobian) @ t, rtol=1e-9, atol=1e-11)


def test_jacobian_derivatives_match_finite_differences_panda(panda7: pin.Model) -> None:
    task = PositionTask(panda7, "panda_hand")
    data = panda7.createData()
    theta = PANDA_Q0 + np.random.default_rng(3).normal(scale=0.3, size=7)
    np.testing.assert_allclose(
        task.jacobian_derivatives(data, theta), _fd_jacobian_derivatives(task, data, theta), rtol=0, atol=FD_TOL
    )
