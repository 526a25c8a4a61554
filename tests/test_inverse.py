"""Generalized inverses: damped least squares, singularity-robust damping, task priority."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.exceptions import SingularJacobian, UnknownName
from clik_pin.inverse import (
    INVERSES,
    DampedLeastSquares,
    JointCentering,
    MinimumNorm,
    Posture,
    SingularityRobust,
    TaskPriority,
    make_inverse,
)
from clik_pin.paths import geodesic
from clik_pin.reference import inverse as plain
from clik_pin.tasks import make_task

SEED = 11
EXACT = 1e-10  # round-off tolerance of dense 3x3..7x7 solves
#: J#·t of an inverse on each engine: its own ``apply`` (the core's) and the plain reference's.
ENGINES = {
    "core": lambda inverse, jacobian, t: inverse.apply(jacobian, t),
    "reference": plain.apply,
}


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_damped_least_squares_minimises_the_damped_objective(engine):
    rng = np.random.default_rng(SEED)
    jacobian, t = rng.normal(size=(3, 5)), rng.normal(size=3)
    lam = 0.3
    # Independent truth: the augmented least-squares problem min ‖[J; λI]x − [t; 0]‖.
    augmented = np.vstack([jacobian, lam * np.eye(5)])
    truth = np.linalg.lstsq(augmented, np.r_[t, np.zeros(5)], rcond=None)[0]
    np.testing.assert_allclose(ENGINES[engine](DampedLeastSquares(lam), jacobian, t), truth, atol=EXACT)


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_singularity_robust_is_exact_far_from_singularities_and_bounded_at_them(engine):
    rng = np.random.default_rng(SEED)
    jacobian, t = rng.normal(size=(3, 3)), rng.normal(size=3)
    inverse = SingularityRobust(threshold=1e-3, max_damping=0.1)
    apply = ENGINES[engine]
    np.testing.assert_allclose(apply(inverse, jacobian, t), np.linalg.solve(jacobian, t), atol=EXACT)
    singular = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])  # exactly rank 2
    dq = apply(inverse, singular, t)
    assert np.all(np.isfinite(dq)) and np.linalg.norm(dq) <= gain_bound(inverse) * np.linalg.norm(t) + EXACT
    # at σ_min = 0 the damping is λ_max: the step is the damped least-squares one with λ = 0.1
    assert plain.singularity_robust_damping(0.0, inverse.threshold, inverse.max_damping) == pytest.approx(0.1)
    np.testing.assert_allclose(dq, apply(DampedLeastSquares(0.1), singular, t), atol=EXACT)
    with pytest.raises(SingularJacobian, match="singular"):
        apply(MinimumNorm(), singular, t)


def gain_bound(inverse: SingularityRobust) -> float:
    """max over σ ≥ 0 of σ/(σ² + λ(σ)²), the largest amplification of the damped inverse, on a fine grid."""
    sigma = np.linspace(0.0, 10 * inverse.threshold, 200001)
    lam2 = np.where(sigma < inverse.threshold, inverse.max_damping**2 * (1 - (sigma / inverse.threshold) ** 2), 0.0)
    return float(np.max(sigma / np.maximum(sigma**2 + lam2, 1e-300)))


def test_make_inverse_by_name():
    assert set(INVERSES) == {"minimum-norm", "damped", "singularity-robust", "task-priority"}
    assert make_inverse("damped", 0.2).damping == 0.2
    assert make_inverse("singularity-robust", 0.2).max_damping == 0.2
    with pytest.raises(UnknownName, match="task-priority needs an objective"):
        make_inverse("task-priority")


# --- A path into a singular configuration: the elbow arm stretched out ------------------------------

N, DT, ALPHA = 200, 0.01, 5.0
ELBOW_Q0 = np.array([0.3, 0.4, 0.6])  # [rad]
#: The undamped run counts J as singular below this Hadamard ratio (the default 1e-10 only
#: catches exact rank loss, which discrete steps never land on).
PRACTICAL_THRESHOLD = 1e-2
#: An undamped step this large [rad per step] means the inverse blew up (the path itself needs < 0.01).
BLOWN_UP_STEP = 1.0


@pytest.fixture(scope="module")
def stretched():
    """A straight line from inside the workspace to 0.3 m beyond full reach (2 m)."""
    robot = clik_pin.load_robot("elbow3r")
    task = make_task("position", robot.model, "ee")
    x0 = task.value(robot.model.createData(), ELBOW_Q0)
    return robot, task, geodesic(x0, x0 + 0.3 * x0 / np.linalg.norm(x0), N, DT)


@pytest.mark.parametrize("method", ["ee", "it"])
def test_without_damping_the_run_fails_naming_the_step(stretched, method):
    robot, task, path = stretched
    with pytest.raises(SingularJacobian, match=r"singular at step k=\d+") as failure:
        clik_pin.run(robot, "ee", path, ELBOW_Q0, method=method, alpha=ALPHA, task=task,
                     inverse=MinimumNorm(PRACTICAL_THRESHOLD), iterations="tol:1e-10,cap:40")
    assert 0 < failure.value.k < N


@pytest.mark.parametrize("method", ["ee", "ie", "et", "it"])
def test_singularity_robust_damping_completes_with_bounded_steps(stretched, method):
    robot, task, path = stretched
    inverse = SingularityRobust()
    result = clik_pin.run(robot, "ee", path, ELBOW_Q0, method=method, alpha=ALPHA, task=task,
                          inverse=inverse, iterations="tol:1e-10,cap:40")
    assert result.n_steps == N and not result.diverged and np.all(np.isfinite(result.q))
    # |Δθ| ≤ T_s·(gain bound)·max‖t‖ with ‖t‖ ≤ ‖Δx_d‖ + α‖e‖ along the run.
    t_max = np.max(np.linalg.norm(path.dx_d, axis=1)) + ALPHA * result.max_error_norm
    bound = DT * gain_bound(inverse) * t_max
    assert np.max(np.abs(np.diff(result.q, axis=0))) <= bound < BLOWN_UP_STEP
    # The arm ends stretched towards the unreachable target: the residual is the 0.3 m overshoot
    # minus what stretching gains, not a blow-up.
    assert abs(np.linalg.norm(result.x[-1]) - 2.0) < 1e-2


def test_undamped_steps_blow_up_on_the_same_path(stretched):
    robot, task, path = stretched
    result = clik_pin.run(robot, "ee", path, ELBOW_Q0, method="ee", alpha=ALPHA, task=task, limits=False)
    assert np.max(np.abs(np.diff(result.q, axis=0))) > BLOWN_UP_STEP


# --- Task priority on a redundant arm ----------------------------------------------------------------

PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])


@pytest.fixture(scope="module")
def panda_line():
    robot = clik_pin.load_robot("panda")
    task = make_task("position", robot.model, "panda_hand")
    x0 = task.value(robot.model.createData(), PANDA_Q0)
    return robot, task, geodesic(x0, x0 + [0.1, 0.05, -0.05], 300, DT)


@pytest.mark.parametrize("objective", ["posture", "centering"])
def test_null_space_objective_moves_the_posture_but_keeps_the_task(panda_line, objective):
    robot, task, path = panda_line
    model = robot.model
    q_ref = PANDA_Q0.copy()
    q_ref[0], q_ref[2] = 0.6, -0.6  # a different elbow posture with the same joint-1+3 sum
    goal = Posture(model, q_ref, gain=2.0) if objective == "posture" else JointCentering(model, gain=2.0)
    target = goal.q_ref
    plain = clik_pin.run(robot, "panda_hand", path, PANDA_Q0, method="it", alpha=ALPHA, task=task,
                         iterations="tol:1e-10,cap:40")
    prioritised = clik_pin.run(robot, "panda_hand", path, PANDA_Q0, method="it", alpha=ALPHA, task=task,
                               inverse=TaskPriority(goal), iterations="tol:1e-10,cap:40")
    distance = lambda q: np.linalg.norm(pin.difference(model, q, target)[:7])  # noqa: E731
    assert distance(prioritised.q[-1]) < 0.8 * distance(plain.q[-1])
    assert prioritised.max_error_norm < 1e-4  # [m]: the task is still tracked
    assert prioritised.max_error_norm < 10 * plain.max_error_norm + 1e-6


def test_joint_centering_leaves_a_floating_base_and_continuous_joints_alone():
    """talos' free flyer has finite limits (±1 in its URDF): their midpoint would be a quaternion of zeros.

    Only the coordinates of joints with nq = nv are centred; the objective is finite everywhere, zero on
    the base, and a task-priority run on talos keeps its quaternion a unit one.
    """
    robot = clik_pin.load_robot("talos")
    model = robot.model
    assert np.isfinite(model.lowerPositionLimit[:7]).all()  # what made the base look limited
    centering = JointCentering(model)
    assert not centering.bounded[:7].any() and centering.bounded[7:].any()
    q = pin.neutral(model)
    z = centering.velocity(q)
    assert np.isfinite(z).all() and np.all(z[:6] == 0.0) and np.abs(z[6:]).max() > 0.0
    arm = clik_pin.load_robot("elbow3r").model  # no free flyer: every limited joint is centred as before
    assert np.array_equal(JointCentering(arm).bounded, np.isfinite(arm.lowerPositionLimit))
    frame = "gripper_left_base_link"
    start = clik_pin.backend.task_kinematics(make_task("position", model, frame), q)[0]
    path = geodesic(start, start + np.array([0.03, 0.0, 0.02]), 20, 0.01)
    result = clik_pin.run(robot, frame, path, q, task="position", inverse=TaskPriority(centering), warn=False)
    assert result.status == "ok" and np.isfinite(result.q).all()
    np.testing.assert_allclose(np.linalg.norm(result.q[:, 3:7], axis=1), 1.0, atol=1e-12)


def test_a_subclass_that_keeps_a_kinds_apply_is_that_kind_called_back():
    """A user's subclass of a built-in kind is called back by the core (it might override anything);
    one that keeps the kind's ``apply`` computes the kind's J#·t on the core, with no recursion, and
    the reference treats it as the kind."""

    class Mine(MinimumNorm):
        name = "mine"

    arm = clik_pin.load_robot("elbow3r")
    assert clik_pin.inverse.is_external_inverse(Mine()) and not clik_pin.inverse.is_external_inverse(MinimumNorm())
    rng = np.random.default_rng(SEED)
    jacobian, t = rng.normal(size=(2, 3)), rng.normal(size=2)
    np.testing.assert_array_equal(Mine().apply(jacobian, t), MinimumNorm().apply(jacobian, t))
    np.testing.assert_allclose(plain.apply(Mine(), jacobian, t), np.linalg.pinv(jacobian) @ t, rtol=0, atol=EXACT)
    q0 = np.array([0.0, 0.3, 1.2])
    start = clik_pin.backend.task_kinematics(make_task("position", arm.model, "ee"), q0)[0]
    path = geodesic(start, start + np.array([0.02, 0.0, -0.02]), 10, 0.1)
    mine = clik_pin.run(arm, "ee", path, q0, task="position", inverse=Mine(), limits=False, warn=False)
    kind = clik_pin.run(arm, "ee", path, q0, task="position", limits=False, warn=False)
    np.testing.assert_allclose(mine.q, kind.q, rtol=0, atol=1e-13)
