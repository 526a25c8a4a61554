"""The minimum-norm inverse of eq. (9), the core's and the reference's, against independent truths.

Both implementations are held to the same truths, none of which shares their code:

- the singularity measure against its definition, the Hadamard ratio sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖,
  computed here as ∏σᵢ / ∏ᵢ‖Jᵢ‖ from the singular values of J (``np.linalg.svd``), and against
  rows at a known angle φ, whose ratio is sin φ;
- the raise exactly below the threshold, on both sides of it;
- a tall J refused (``InvalidArgument``) and a rank-deficient J raising ``SingularJacobian``,
  never a ``LinAlgError``;
- Δθ against ``np.linalg.lstsq`` (the minimum-norm least-squares solution, by SVD) within the
  forward-error bound of the route taken, J·Δθ = t, and Δθ in the row space of J
  (``np.linalg.pinv(J)·J·Δθ = Δθ``), also near singularities where J·Jᵀ has lost its digits.

The core's inverse is read through its ``_core.Inverse`` (what a solver is built on), on an arm
with as many joints as J has columns (as ``tests/test_core_components.py`` builds them);
its measure is the one a ``SingularJacobian`` carries when the threshold is above every measure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

import numpy as np
import pinocchio as pin
import pytest
from test_core_properties import serial_arm

from clik_pin import backend
from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.inverse import SINGULARITY_THRESHOLD, MinimumNorm, core_law_inverse
from clik_pin.reference.inverse import REFINE_BELOW, minimum_norm, singularity_measure
from clik_pin.tasks import make_task

EPS = float(np.finfo(float).eps)
#: Safety factor on the condition-number bound of the forward error of a linear solve.
SOLVE_FACTOR = 50.0
#: Agreement of a measure with its definition on well-conditioned J (round-off of det and SVD).
MEASURE_TOL = 1e-12
#: Absolute accuracy of the measure near zero (the QR route): a few ε.
NEAR_ZERO_TOL = 1e-14
#: A threshold above every measure (≤ 1): the core then raises for every J, with its measure.
READ_MEASURE = 2.0
SHAPES = [(1, 1), (2, 2), (3, 3), (1, 4), (2, 3), (2, 7), (3, 4), (3, 9), (4, 4), (4, 7), (6, 6), (6, 9)]

Inverse = Callable[[np.ndarray, np.ndarray], np.ndarray]


@cache
def core_probe(columns: int, threshold: float = SINGULARITY_THRESHOLD):
    """The core's minimum-norm J#·t for J of ``columns`` columns: its ``_core.Inverse``, on an arm of as many joints."""
    model = serial_arm(["RX"] * columns, [0.2] * columns)
    inverse = core_law_inverse(MinimumNorm(threshold))
    core_model, q = backend.core_model(model), pin.neutral(model)
    return lambda jacobian, task_vector: np.asarray(inverse.apply(core_model, jacobian, task_vector, q))


def inverses(columns: int, threshold: float = SINGULARITY_THRESHOLD) -> dict[str, Inverse]:
    """The core's and the reference's minimum-norm J#·t with ``threshold``."""
    return {"core": core_probe(columns, threshold),
            "reference": lambda jacobian, task_vector: minimum_norm(jacobian, task_vector, threshold)}


def core_measure(jacobian: np.ndarray) -> float:
    """The core's singularity measure of J: what its ``SingularJacobian`` says above every measure."""
    with pytest.raises(SingularJacobian) as raised:
        core_probe(jacobian.shape[1], READ_MEASURE)(jacobian, np.ones(jacobian.shape[0]))
    return raised.value.measure


MEASURES = {"core": core_measure, "reference": singularity_measure}


def defined_measure(jacobian: np.ndarray) -> float:
    """The Hadamard ratio by its definition, sqrt(det(J·Jᵀ)) = ∏σᵢ, over ∏ᵢ‖Jᵢ‖."""
    return float(np.prod(np.linalg.svd(jacobian, compute_uv=False)) / np.prod(np.linalg.norm(jacobian, axis=1)))


def near_singular(rng: np.random.Generator, rows: int, columns: int, gap: float) -> np.ndarray:
    """A random J whose last row is a combination of the others plus ``gap`` times noise."""
    jacobian = rng.normal(size=(rows, columns))
    if rows > 1:
        jacobian[-1] = rng.normal(size=rows - 1) @ jacobian[:-1] + gap * rng.normal(size=columns)
    return jacobian


def two_rows_at(angle: float, columns: int, scale: float = 1.0) -> np.ndarray:
    """Rows of lengths s and 3s at angle φ, turned by a random rotation: Hadamard ratio sin φ."""
    rotation = np.linalg.qr(np.random.default_rng(columns).normal(size=(columns, columns)))[0]
    plane = np.zeros((2, columns))
    plane[0, 0] = scale
    plane[1, 0], plane[1, 1] = 3.0 * scale * math.cos(angle), 3.0 * scale * math.sin(angle)
    return plane @ rotation.T


# ----------------------------------------------------------------------------- the measure


@pytest.mark.parametrize("engine", sorted(MEASURES))
@pytest.mark.parametrize("shape", SHAPES)
def test_the_measure_is_its_definition(engine: str, shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(shape[0] * 100 + shape[1])
    measure = MEASURES[engine]
    for _ in range(20):
        jacobian = rng.normal(size=shape) * rng.uniform(0.1, 10.0, size=(shape[0], 1))  # rows of mixed scale
        assert measure(jacobian) == pytest.approx(defined_measure(jacobian), abs=MEASURE_TOL)


@pytest.mark.parametrize("engine", sorted(MEASURES))
@pytest.mark.parametrize("rows", [1, 2, 3, 4, 6])
def test_the_measure_is_one_for_orthogonal_rows_and_zero_with_a_zero_row(engine: str, rows: int) -> None:
    measure = MEASURES[engine]
    orthogonal = np.linalg.qr(np.random.default_rng(rows).normal(size=(7, rows)))[0].T * np.arange(1, rows + 1)[:, None]
    assert measure(orthogonal) == pytest.approx(1.0, abs=MEASURE_TOL)
    with_zero_row = orthogonal.copy()
    with_zero_row[-1] = 0.0
    assert measure(with_zero_row) == 0.0


@pytest.mark.parametrize("engine", sorted(MEASURES))
@pytest.mark.parametrize("angle", [1e-1, 1e-3, 1e-6, 1e-9, 1e-12])
@pytest.mark.parametrize("columns", [2, 3, 9])
def test_the_measure_of_two_rows_at_a_known_angle_is_its_sine(engine: str, angle: float, columns: int) -> None:
    # below REFINE_BELOW the QR route is accurate to a few ε; above it the Gram route's round-off is ε / ratio
    tol = NEAR_ZERO_TOL if angle < REFINE_BELOW else 100.0 * EPS / angle
    assert MEASURES[engine](two_rows_at(angle, columns)) == pytest.approx(math.sin(angle), abs=tol)


@pytest.mark.parametrize("engine", sorted(MEASURES))
@pytest.mark.parametrize("elbow", [0.0, 1e-12, 1e-11])
def test_the_stretched_elbow_arm_is_singular(engine: str, elbow: float) -> None:
    # θ3 = 0 stretches the paper's arm; its ratio is ≈ 0.57·|θ3|, below the 1e-10 threshold here
    from clik_pin.robot import load_robot

    robot = load_robot("elbow3r")
    task = make_task("position", robot.model, "ee")
    _, jacobian = task.kinematics(robot.model.createData(), np.array([0.3, 0.2, elbow]))
    exact = abs(np.linalg.det(jacobian)) / float(np.prod(np.linalg.norm(jacobian, axis=1)))
    assert MEASURES[engine](jacobian) == pytest.approx(exact, abs=NEAR_ZERO_TOL)
    with pytest.raises(SingularJacobian, match="singular"):
        inverses(3)[engine](jacobian, np.ones(3))


# ----------------------------------------------------------------------------- what is refused


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("angle", [1e-2, 1e-5, 1e-8])
@pytest.mark.parametrize("columns", [2, 3, 9])
def test_it_raises_exactly_below_the_threshold(engine: str, angle: float, columns: int) -> None:
    """Rows at angle φ have measure sin φ: a threshold a hair above it raises, a hair below does not."""
    jacobian = two_rows_at(angle, columns)
    task_vector = np.array([1.0, -2.0])
    measure = math.sin(angle)
    with pytest.raises(SingularJacobian, match="singular") as raised:
        inverses(columns, measure * (1.0 + 1e-6))[engine](jacobian, task_vector)
    assert raised.value.measure == pytest.approx(measure, rel=1e-7)
    velocity = inverses(columns, measure * (1.0 - 1e-6))[engine](jacobian, task_vector)
    assert np.all(np.isfinite(velocity))


@pytest.mark.parametrize("engine", ["core", "reference"])
def test_random_jacobians_raise_exactly_when_their_measure_is_below_the_threshold(engine: str) -> None:
    rng = np.random.default_rng(11)
    threshold = 1e-3
    solve = inverses(3, threshold)[engine]
    raised = kept = 0
    for gap in np.geomspace(1e-6, 1e-1, 60):
        jacobian = near_singular(rng, 3, 3, gap)
        truth = defined_measure(jacobian)
        if abs(truth - threshold) <= 1e-9:
            continue  # within the round-off of either side
        if truth < threshold:
            with pytest.raises(SingularJacobian, match="singular"):
                solve(jacobian, np.ones(3))
            raised += 1
        else:
            solve(jacobian, np.ones(3))
            kept += 1
    assert raised and kept  # both sides of the threshold were exercised


@pytest.mark.parametrize("shape", [(2, 1), (4, 3), (6, 3)])
def test_a_tall_jacobian_is_refused_with_the_same_message(shape: tuple[int, int]) -> None:
    messages = []
    for engine, solve in inverses(shape[1]).items():
        with pytest.raises(InvalidArgument, match="degrees of freedom") as raised:
            solve(np.ones(shape), np.ones(shape[0]))
        messages.append((engine, str(raised.value)))
    assert messages[0][1] == messages[1][1], messages


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("shape", [(2, 2), (3, 3), (2, 5), (3, 9), (4, 6), (6, 6), (6, 9)])
def test_a_rank_deficient_jacobian_raises(engine: str, shape: tuple[int, int]) -> None:
    jacobian = np.random.default_rng(7).normal(size=shape)
    jacobian[-1] = 2.0 * jacobian[0]
    with pytest.raises(SingularJacobian, match="singular"):
        inverses(shape[1])[engine](jacobian, np.ones(shape[0]))


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("shape", [(1, 1), (2, 2), (3, 3), (1, 3), (2, 5), (3, 9), (4, 4), (4, 6)])
def test_exactly_singular_with_zero_threshold_raises_singular_jacobian(engine: str, shape: tuple[int, int]) -> None:
    """Where LAPACK's solve fails, the package's own error comes out, never a LinAlgError."""
    jacobian = np.zeros(shape) if shape[0] == 1 else np.ones(shape)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(jacobian if shape[0] == shape[1] else jacobian @ jacobian.T, np.ones(shape[0]))
    with pytest.raises(SingularJacobian):
        inverses(shape[1], 0.0)[engine](jacobian, np.ones(shape[0]))


# ----------------------------------------------------------------------------- what is solved


def solve_tolerance(jacobian: np.ndarray) -> float:
    """Forward-error bound of the solve relative to ‖Δθ‖∞: κ(J)·ε for a square J, κ(J)²·ε through J·Jᵀ."""
    cond = np.linalg.cond(jacobian)
    rows, columns = jacobian.shape
    return SOLVE_FACTOR * EPS * (cond if rows == columns else cond**2)


def assert_minimum_norm_solution(jacobian: np.ndarray, task_vector: np.ndarray, got: np.ndarray, tol: float) -> None:
    """Δθ is lstsq's minimum-norm solution within ``tol``·‖Δθ‖∞, solves J·Δθ = t and lies in the row space of J."""
    expected = np.linalg.lstsq(jacobian, task_vector, rcond=None)[0]
    scale = float(np.max(np.abs(expected)))
    assert got.shape == expected.shape
    assert np.max(np.abs(got - expected)) <= tol * scale
    np.testing.assert_allclose(jacobian @ got, task_vector, rtol=0, atol=tol * scale * np.abs(jacobian).sum())
    row_space = np.linalg.pinv(jacobian) @ jacobian  # the orthogonal projector onto the row space
    np.testing.assert_allclose(row_space @ got, got, rtol=0, atol=tol * scale * jacobian.shape[1])


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("gap", [None, 1e-3, 1e-5])
def test_the_solve_is_the_minimum_norm_solution(engine: str, shape: tuple[int, int], gap: float | None) -> None:
    rng = np.random.default_rng(shape[0] * 1000 + shape[1] * 10 + (0 if gap is None else round(-math.log10(gap))))
    solve = inverses(shape[1])[engine]
    for _ in range(20):
        jacobian = rng.normal(size=shape) if gap is None else near_singular(rng, *shape, gap)
        task_vector = rng.normal(size=shape[0])
        assert_minimum_norm_solution(jacobian, task_vector, solve(jacobian, task_vector), solve_tolerance(jacobian))


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("angle", [1e-9, 1e-7, 1e-5])
@pytest.mark.parametrize("columns", [2, 3, 9])
@pytest.mark.parametrize("scale", [1.0, 1e8])
def test_rows_at_a_tiny_angle_are_solved_to_kappa_eps(engine: str, angle: float, columns: int, scale: float) -> None:
    # above the 1e-10 threshold but where J·Jᵀ has lost all its digits (κ² ≥ 1e10): the Gram
    # solve would divide by a zero or noise determinant; the QR of Jᵀ keeps κ·ε
    jacobian = two_rows_at(angle, columns, scale)
    rotation = np.linalg.qr(np.random.default_rng(columns).normal(size=(columns, columns)))[0]
    expected = rotation[:, :2] @ np.array([1.0, -2.0])  # in the row space: the minimum-norm solution
    got = inverses(columns)[engine](jacobian, jacobian @ expected)
    kappa = np.linalg.cond(jacobian)
    assert np.max(np.abs(got - expected)) <= SOLVE_FACTOR * EPS * kappa * np.max(np.abs(expected))


@pytest.mark.parametrize("engine", ["core", "reference"])
def test_a_diagonal_jacobian_is_inverted_exactly(engine: str) -> None:
    jacobian = np.array([[2.0, 0.0], [0.0, 4.0]])
    np.testing.assert_array_equal(inverses(2)[engine](jacobian, np.array([1.0, 1.0])), [0.5, 0.25])


@pytest.mark.parametrize("engine", ["core", "reference"])
def test_minimum_norm_takes_a_list_task_vector(engine: str) -> None:
    """``MinimumNorm().apply`` (the core's) and the reference both read t as a list."""
    apply = MinimumNorm().apply if engine == "core" else lambda jacobian, t: minimum_norm(jacobian, t, 1e-10)
    np.testing.assert_array_equal(apply(np.array([[2.0, 0.0], [0.0, 4.0]]), [1.0, 1.0]), [0.5, 0.25])
