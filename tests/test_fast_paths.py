"""The hot path's fast routes against numpy/LAPACK and against the plain formulas they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.integrators import FixedPoint, ImplicitProblem, IterationRule, VectorSpace, update_law
from clik_pin.inverse import REFINE_BELOW, MinimumNorm, singularity_measure
from clik_pin.paper import get_scenario
from conftest import Kinematics, LinearLaw

EPS = np.finfo(float).eps
#: Safety factor on the condition-number bound of the forward error of a linear solve.
SOLVE_FACTOR = 50.0
#: Agreement of the closed-form Hadamard ratio with the numpy formula on well-conditioned J.
MEASURE_TOL = 1e-12
SHAPES = [(1, 1), (2, 2), (3, 3), (1, 4), (2, 3), (2, 7), (3, 4), (3, 9), (4, 4), (4, 7)]


def reference_measure(jacobian: np.ndarray) -> float:
    """The Hadamard ratio by its definition, with numpy."""
    norms = np.linalg.norm(jacobian, axis=1)
    det = np.linalg.det(jacobian @ jacobian.T)
    return math.sqrt(max(det, 0.0)) / float(np.prod(norms))


def reference_apply(jacobian: np.ndarray, task_vector: np.ndarray) -> np.ndarray:
    """J⁻¹t (square) or Jᵀ(JJᵀ)⁻¹t (wide) with np.linalg.solve."""
    rows, columns = jacobian.shape
    if rows == columns:
        return np.linalg.solve(jacobian, task_vector)
    return jacobian.T @ np.linalg.solve(jacobian @ jacobian.T, task_vector)


def near_singular(rng: np.random.Generator, rows: int, columns: int, gap: float) -> np.ndarray:
    """A random J whose last row is a combination of the others plus ``gap`` times noise."""
    jacobian = rng.normal(size=(rows, columns))
    if rows > 1:
        jacobian[-1] = rng.normal(size=rows - 1) @ jacobian[:-1] + gap * rng.normal(size=columns)
    return jacobian


def solve_tolerance(jacobian: np.ndarray) -> float:
    """Forward-error bound of the solve, relative to ‖Δθ‖∞: κ(J)·ε (square) or κ(J)²·ε (wide, via JJᵀ)."""
    cond = np.linalg.cond(jacobian)
    rows, columns = jacobian.shape
    return SOLVE_FACTOR * EPS * (cond if rows == columns else cond**2)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("gap", [None, 1e-3, 1e-5])
def test_minimum_norm_matches_numpy_solve(shape: tuple[int, int], gap: float | None) -> None:
    rng = np.random.default_rng(shape[0] * 1000 + shape[1] * 10 + (0 if gap is None else round(-math.log10(gap))))
    inverse = MinimumNorm()
    for _ in range(50):
        jacobian = rng.normal(size=shape) if gap is None else near_singular(rng, *shape, gap)
        task_vector = rng.normal(size=shape[0])
        expected = reference_apply(jacobian, task_vector)
        got = inverse.apply(jacobian, task_vector)
        assert got.shape == (shape[1],)
        scale = float(np.max(np.abs(expected)))
        assert np.max(np.abs(got - expected)) <= solve_tolerance(jacobian) * scale
        # independent of numpy's answer: it solves J·Δθ = t and lies in the row space of J
        residual_tol = solve_tolerance(jacobian) * scale * np.abs(jacobian).sum()
        np.testing.assert_allclose(jacobian @ got, task_vector, atol=residual_tol)


@pytest.mark.parametrize("shape", SHAPES)
def test_singularity_measure_matches_definition(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    for _ in range(50):
        jacobian = rng.normal(size=shape)
        assert singularity_measure(jacobian) == pytest.approx(reference_measure(jacobian), abs=MEASURE_TOL)


@pytest.mark.parametrize("rows", [1, 2, 3, 4])
def test_singularity_measure_extremes(rows: int) -> None:
    orthogonal = np.linalg.qr(np.random.default_rng(rows).normal(size=(6, rows)))[0].T * np.arange(1, rows + 1)[:, None]
    assert singularity_measure(orthogonal) == pytest.approx(1.0, abs=MEASURE_TOL)
    with_zero_row = orthogonal.copy()
    with_zero_row[-1] = 0.0
    assert singularity_measure(with_zero_row) == 0.0


@pytest.mark.parametrize("shape", [(2, 2), (3, 3), (2, 5), (3, 9), (4, 6)])
def test_rank_deficient_jacobian_raises(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(7)
    jacobian = rng.normal(size=shape)
    jacobian[-1] = 2.0 * jacobian[0]
    with pytest.raises(SingularJacobian, match="singular"):
        MinimumNorm().apply(jacobian, np.ones(shape[0]))


def test_apply_raises_exactly_when_measure_is_below_threshold() -> None:
    rng = np.random.default_rng(11)
    inverse = MinimumNorm(threshold=1e-3)
    raised = kept = 0
    for gap in np.geomspace(1e-6, 1e-1, 60):
        jacobian = near_singular(rng, 3, 3, gap)
        if singularity_measure(jacobian) < inverse.threshold:
            with pytest.raises(SingularJacobian, match="singular"):
                inverse.apply(jacobian, np.ones(3))
            raised += 1
        else:
            inverse.apply(jacobian, np.ones(3))
            kept += 1
    assert raised and kept  # both sides of the threshold were exercised


@pytest.mark.parametrize("shape", [(2, 1), (4, 3), (6, 3)])
def test_tall_jacobian_is_invalid(shape: tuple[int, int]) -> None:
    with pytest.raises(InvalidArgument, match="degrees of freedom"):
        MinimumNorm().apply(np.ones(shape), np.ones(shape[0]))


@pytest.mark.parametrize("shape", [(1, 1), (2, 2), (3, 3), (1, 3), (2, 5), (3, 9), (4, 4), (4, 6)])
def test_exactly_singular_with_zero_threshold_raises_singular_jacobian(shape: tuple[int, int]) -> None:
    """Where numpy's solve fails, the package's own error comes out, never a LinAlgError."""
    jacobian = np.ones(shape)
    if shape[0] == 1:
        jacobian[:] = 0.0
    gram = jacobian @ jacobian.T
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(jacobian if shape[0] == shape[1] else gram, np.ones(shape[0]))
    with pytest.raises(SingularJacobian):
        MinimumNorm(threshold=0.0).apply(jacobian, np.ones(shape[0]))


def test_list_task_vector_is_accepted() -> None:
    jacobian = np.array([[2.0, 0.0], [0.0, 4.0]])
    np.testing.assert_array_equal(MinimumNorm().apply(jacobian, [1.0, 1.0]), [0.5, 0.25])


# ----------------------------------------------------------------------------- implicit step reuse


def make_problem(law: LinearLaw, q_k: np.ndarray, weight: float, dt: float) -> ImplicitProblem:
    dq_k = law.velocity(law.evaluate(q_k), 0)
    guess = update_law(VectorSpace(q_k.size), q_k, dt, weight, dq_k, dq_k)
    return ImplicitProblem(law=law, space=VectorSpace(q_k.size), dt=dt, weight=weight, k=0, q_k=q_k, dq_k=dq_k,
                           q_guess=guess, evaluations=1)


@pytest.mark.parametrize("weight", [0.0, 0.3, 0.5, 1.0])
def test_problem_update_is_bitwise_update_law(weight: float) -> None:
    rng = np.random.default_rng(3)
    problem = make_problem(LinearLaw(2.0), rng.normal(size=5), weight, 0.1)
    for _ in range(3):  # the explicit part, computed once, is reused on later calls
        dq_next = rng.normal(size=5)
        expected = update_law(problem.space, problem.q_k, problem.dt, weight, problem.dq_k, dq_next)
        np.testing.assert_array_equal(problem.update(dq_next), expected)


@pytest.mark.parametrize("weight", [0.5, 1.0])
def test_fixed_point_reaches_analytic_implicit_step(weight: float) -> None:
    a, dt, q_k = 3.0, 0.1, np.array([1.0, -2.0, 0.5])
    record = FixedPoint(IterationRule.tolerance(1e-14)).solve(make_problem(LinearLaw(a), q_k, weight, dt))
    # θ⁺ = θ + T_s((1−ϑ)(−aθ) + ϑ(−aθ⁺))  ⇒  θ⁺ = θ(1 − (1−ϑ)aT_s) / (1 + ϑaT_s)
    expected = q_k * (1.0 - (1.0 - weight) * a * dt) / (1.0 + weight * a * dt)
    np.testing.assert_allclose(record.q, expected, rtol=1e-12)
    assert record.converged
    assert record.ratio == pytest.approx(weight * a * dt, rel=1e-2)  # the contraction factor, eq. (32)


class NanLaw(LinearLaw):
    """A law whose velocity turns non-finite after the first evaluation."""

    def velocity(self, kinematics: Kinematics, k: int) -> np.ndarray:
        return np.array([1.0, math.nan]) if self.evaluations > 1 else np.array([1.0, 1.0])


def test_fixed_point_stops_on_non_finite_alteration() -> None:
    law = NanLaw(1.0)
    record = FixedPoint(IterationRule.fixed(10)).solve(make_problem(law, np.zeros(2), 0.5, 0.1))
    assert record.iterations == 1
    assert math.isnan(record.alteration)
    assert not record.converged


# ----------------------------------------------------------------------------- accuracy near singularity

#: Absolute accuracy of the measure near zero (QR route): a few ε times the row-scale spread.
NEAR_ZERO_TOL = 1e-14


@pytest.mark.parametrize("angle", [1e-3, 1e-6, 1e-9, 1e-12])
@pytest.mark.parametrize("columns", [2, 3, 9])
def test_measure_of_two_rows_at_a_known_angle(angle: float, columns: int) -> None:
    # two rows at angle φ have Hadamard ratio sin φ; a random rotation hides the structure
    rotation = np.linalg.qr(np.random.default_rng(columns).normal(size=(columns, columns)))[0]
    rows = np.zeros((2, columns))
    rows[0, 0] = 1.0
    rows[1, 0], rows[1, 1] = 3.0 * math.cos(angle), 3.0 * math.sin(angle)
    # above REFINE_BELOW the Gram route is used: its round-off is about ε / ratio
    tol = NEAR_ZERO_TOL if angle < REFINE_BELOW else 100.0 * EPS / angle
    assert singularity_measure(rows @ rotation.T) == pytest.approx(math.sin(angle), abs=tol)


@pytest.mark.parametrize("elbow", [0.0, 1e-12, 1e-11])
def test_stretched_elbow_arm_is_singular(elbow: float) -> None:
    # θ3 = 0 stretches the paper's arm; its ratio is ≈ 0.57·|θ3|, below the 1e-10 threshold here
    from clik_pin.robot import load_robot
    from clik_pin.tasks import make_task

    robot = load_robot("elbow3r")
    task = make_task("position", robot.model, "ee")
    _, jacobian = task.kinematics(robot.model.createData(), np.array([0.3, 0.2, elbow]))
    exact = abs(np.linalg.det(jacobian)) / float(np.prod(np.linalg.norm(jacobian, axis=1)))
    assert singularity_measure(jacobian) == pytest.approx(exact, abs=NEAR_ZERO_TOL)
    with pytest.raises(SingularJacobian, match="singular"):
        MinimumNorm().apply(jacobian, np.ones(3))


@pytest.mark.parametrize(
    "vector",
    [[0.0], [-0.0, 0.0], [1.0, -3.0, 2.0], [-1e-300, 5e-324], [math.inf, 1.0], [1.0, -math.inf], [math.inf, -math.inf],
     [math.nan, 1.0], [1.0, math.nan], [1.0, math.nan, math.inf], [math.inf, -math.inf, math.nan, 2.0]],
)
def test_max_abs_matches_numpy(vector: list[float]) -> None:
    from clik_pin.integrators.fixed_point import max_abs

    expected = float(np.max(np.abs(np.array(vector))))
    got = max_abs(np.array(vector))
    assert (math.isnan(got) and math.isnan(expected)) or got == expected


def test_max_abs_random_vectors() -> None:
    from clik_pin.integrators.fixed_point import max_abs

    rng = np.random.default_rng(5)
    for size in (1, 3, 9, 40):
        for _ in range(20):
            vector = rng.normal(size=size) * 10.0 ** rng.integers(-20, 20)
            assert max_abs(vector) == float(np.max(np.abs(vector)))


@pytest.mark.parametrize("angle", [1e-9, 1e-7, 1e-5])
@pytest.mark.parametrize("columns", [2, 3, 9])
@pytest.mark.parametrize("scale", [1.0, 1e8])
def test_rows_at_a_tiny_angle_are_solved_to_kappa_eps(angle: float, columns: int, scale: float) -> None:
    # above the 1e-10 threshold but where J·Jᵀ has lost all its digits (κ² ≥ 1e10·…): the
    # closed-form Gram solve would divide by a zero or noise determinant
    rotation = np.linalg.qr(np.random.default_rng(columns).normal(size=(columns, columns)))[0]
    plane = np.zeros((2, columns))
    plane[0, 0] = scale
    plane[1, 0], plane[1, 1] = 3.0 * scale * math.cos(angle), 3.0 * scale * math.sin(angle)
    jacobian = plane @ rotation.T
    expected = rotation[:, :2] @ np.array([1.0, -2.0])  # in the row space: the minimum-norm solution
    task_vector = jacobian @ expected
    got = MinimumNorm().apply(jacobian, task_vector)
    kappa = np.linalg.cond(jacobian)
    assert np.max(np.abs(got - expected)) <= SOLVE_FACTOR * EPS * kappa * np.max(np.abs(expected))


@pytest.mark.parametrize("robot_name, frame", [("elbow3r", "ee"), ("panda", "panda_hand")])
def test_position_jacobian_derivatives_layout(robot_name: str, frame: str) -> None:
    # [i] must be ∂J/∂θ_i: compare with central finite differences of the task Jacobian
    import pinocchio as pin

    from clik_pin.robot import load_robot
    from clik_pin.tasks import make_task

    robot = load_robot(robot_name)
    task = make_task("position", robot.model, frame)
    data = robot.model.createData()
    q = pin.neutral(robot.model) + 0.3
    derivatives = task.jacobian_derivatives(data, q)
    assert derivatives.shape == (robot.model.nv, 3, robot.model.nv) and derivatives.flags.c_contiguous
    step = 1e-6
    for i in range(robot.model.nv):
        dq = np.zeros(robot.model.nv)
        dq[i] = step
        plus = task.kinematics(data, pin.integrate(robot.model, q, dq))[1].copy()
        minus = task.kinematics(data, pin.integrate(robot.model, q, -dq))[1].copy()
        np.testing.assert_allclose(derivatives[i], (plus - minus) / (2 * step), atol=1e-7)


def test_law_float_task_vector_matches_numpy_route_bitwise() -> None:
    """The Python-float form of eq. (8) in ClikLaw.velocity gives the numpy route's Δθ exactly."""
    import clik_pin
    from clik_pin.law import ClikLaw

    scenario = get_scenario("paper-consistent")
    robot = clik_pin.load_robot("elbow3r")
    fast = ClikLaw(clik_pin.PositionTask(robot.model, "ee"), scenario.path, 7.5)
    slow = ClikLaw(clik_pin.PositionTask(robot.model, "ee"), scenario.path, 7.5)
    slow._float_task_vector = False
    rng = np.random.default_rng(3)
    for k in range(scenario.path.n_steps + 1):
        q = scenario.q0 + rng.normal(scale=0.3, size=3)
        np.testing.assert_array_equal(fast.velocity(fast.evaluate(q), k), slow.velocity(slow.evaluate(q), k))
