r"""J# of eq. (9), plainly: Δθ = J#·t of each built-in inverse, and the singularity measure.

The reference of ``src/clik_core/inverse.hpp``. :func:`apply` is eq. (9)'s J#·t of any
:class:`clik_pin.inverse.GeneralizedInverse` (the classes hold what to compute; the core and this
module compute it): :func:`minimum_norm`, :func:`damped_least_squares`, :func:`singularity_robust`,
a stack's weights and levels (:func:`stack`). :func:`apply_at` adds task priority's null-space
term (I − J#J)·z(θ) with z of :func:`objective_velocity`; a user's inverse is called as it is. The
core implements the same definitions — the measure, its threshold, the QR refinement and its
constants, the errors — with fast paths of its own (closed forms for up to three rows).

Plain means one NumPy expression per formula: ``np.linalg.solve`` for J⁻¹t and (J·Jᵀ)⁻¹t,
``np.linalg.det`` of J·Jᵀ for the singularity measure, ``np.linalg.qr`` near singularities,
``np.linalg.svd`` for the singularity-robust damping and a level's null space.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.inverse import (
    DampedLeastSquares,
    GeneralizedInverse,
    MinimumNorm,
    NullSpaceObjective,
    SingularityRobust,
    StackInverse,
    TaskPriority,
)

#: Below this the Gram-matrix value of the measure is recomputed from a QR factorization:
#: forming J·Jᵀ squares the condition number, so near zero its det carries round-off of
#: about √ε ≈ 1.5e-8 in the ratio, far above the threshold (1e-10 by default).
REFINE_BELOW = 1e-4  # [-]
#: A single task has at most this many rows; a stack's Hadamard ratio falls with its row count
#: even where J is well conditioned, so beyond it J·Jᵀ is refined only when its reciprocal
#: condition number (1-norm) is below :data:`REFINE_RCOND`, where the LU would lose 8 digits.
MAX_TASK_ROWS = 6
REFINE_RCOND = 1e-8  # [-]
#: A level's singular values below this fraction of its largest leave the null space to the
#: levels below.
PROJECTOR_RANK_TOLERANCE = 1e-10
_EPS = float(np.finfo(float).eps)

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


# ----------------------------------------------------------------------------- the measure


def singularity_measure(jacobian: Matrix) -> float:
    """Scale-free distance of a wide or square Jacobian from singularity, in [0, 1].

    The Hadamard ratio sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ of the rows Jᵢ: 1 when the rows are
    orthogonal, 0 when they are linearly dependent (J loses rank). It does not change when a
    row is scaled, so mixed units (metres and radians) do not distort it. J# of eq. (9) exists
    where it is positive; the minimum-norm inverse refuses J below its threshold
    (:data:`clik_pin.inverse.SINGULARITY_THRESHOLD` by default).

    Computed from the Gram matrix G = J·Jᵀ (:func:`_gram_measure`). Round-off in det(G) is about
    ε·∏ᵢ‖Jᵢ‖², which puts an absolute error of about √ε ≈ 1e-8 on the ratio; so below
    :data:`REFINE_BELOW` it is recomputed as ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ from a QR factorization Jᵀ = QR
    (:func:`_qr_factors`), accurate to about ε.

    Args:
        jacobian: Task Jacobian J, shape (m, n) with m ≤ n, in task units per joint unit.

    Returns:
        The ratio [-]; 0.0 when a row is zero.
    """
    measure = _gram_measure(jacobian @ jacobian.T)
    return _qr_factors(jacobian)[0] if measure < REFINE_BELOW else measure


def _gram_measure(gram: Matrix) -> float:
    """The Hadamard ratio sqrt(det G / ∏ᵢ Gᵢᵢ) of a Gram matrix G = J·Jᵀ, shape (m, m), in [0, 1].

    Gᵢᵢ = ‖Jᵢ‖², so this is sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ (:func:`singularity_measure`); a det that
    round-off makes negative counts as 0. Returns 0.0 when a row of J is zero.
    """
    scale = float(np.prod(np.diagonal(gram)))
    if scale == 0.0:
        return 0.0
    det = float(np.linalg.det(gram))
    return math.sqrt(max(det, 0.0)) / math.sqrt(scale)


def _qr_factors(jacobian: Matrix) -> tuple[float, Matrix | None, Matrix | None]:
    """The Hadamard ratio ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ from Jᵀ = QR (Householder), and Q, shape (n, m), and R, shape (m, m).

    |det R| = sqrt(det(J·Jᵀ)), so the ratio is that of :func:`singularity_measure` without
    squaring κ(J), accurate to about ε near zero.

    Returns:
        ``(ratio, Q, R)``; ``(0.0, None, None)`` when a row of J is zero.
    """
    scale = float(np.prod(np.linalg.norm(jacobian, axis=1)))
    if scale == 0.0:
        return 0.0, None, None
    orthonormal, triangle = np.linalg.qr(jacobian.T)
    return float(np.prod(np.abs(np.diagonal(triangle)))) / scale, orthonormal, triangle


def _refines(rows: int, measure: float, gram: Matrix) -> bool:
    """Whether the minimum-norm solve goes through the QR of Jᵀ instead of J·Jᵀ (``refines`` in ``inverse.hpp``).

    Below :data:`REFINE_BELOW` J·Jᵀ has lost the accuracy of J (its round-off grows with κ(J)²),
    unless J has more rows than a single task (:data:`MAX_TASK_ROWS`: a stack, whose Hadamard
    ratio falls with its row count) and G = J·Jᵀ is still well conditioned (reciprocal 1-norm
    condition number ≥ :data:`REFINE_RCOND`).

    Args:
        rows: m, the rows of J.
        measure: :func:`_gram_measure` of G [-].
        gram: G = J·Jᵀ, shape (m, m).
    """
    if not measure < REFINE_BELOW:
        return False
    return not (rows > MAX_TASK_ROWS and 1.0 / np.linalg.cond(gram, 1) >= REFINE_RCOND)


# ----------------------------------------------------------------------------- the kinds


def minimum_norm(jacobian: Matrix, task_vector: Vector, threshold: float) -> Vector:
    """Δθ = J⁻¹t (square J) or Jᵀ(JJᵀ)⁻¹t (wide J) of eq. (9), shape (n,) [joint units].

    Away from singularities (measure ≥ :data:`REFINE_BELOW`) a square J is solved by LU
    (``np.linalg.solve``) and a wide one through the Gram matrix, Δθ = Jᵀ·solve(J·Jᵀ, t). Closer to
    one (:func:`_refines`) J·Jᵀ has lost the digits, so the measure is taken from Jᵀ = QR and a
    wide J is solved as Δθ = Q·R⁻ᵀt (J = RᵀQᵀ); a square J keeps its LU solve, whose error
    already grows with κ(J) only.

    Args:
        jacobian: J, shape (m, n) with m ≤ n, in task units per joint unit (e.g. [m/rad]).
        task_vector: t of eq. (8), shape (m,), in task units (e.g. [m]).
        threshold: J counts as singular below this :func:`singularity_measure` [-].

    Raises:
        SingularJacobian: Below the threshold, or when LAPACK finds J exactly singular
            (possible with ``threshold=0``).
        InvalidArgument: For a tall J (more task dimensions than joints).
    """
    rows, columns = jacobian.shape
    if rows > columns:
        raise InvalidArgument(
            f"the task has {rows} dimensions but the robot only {columns} degrees of freedom; "
            "no exact inverse exists: track fewer axes (a task mask) or use a damped inverse"
        )
    try:
        gram = jacobian @ jacobian.T
        measure = _gram_measure(gram)
        if _refines(rows, measure, gram):
            measure, orthonormal, triangle = _qr_factors(jacobian)
            if not measure >= threshold:  # also catches NaN entries
                raise SingularJacobian(None, measure)
            if rows == columns:
                return cast(Vector, np.linalg.solve(jacobian, task_vector))
            if orthonormal is None or triangle is None or measure < _EPS:  # rank-deficient, threshold ≈ 0
                raise SingularJacobian(None, measure)
            return orthonormal @ np.linalg.solve(triangle.T, task_vector)  # J = RᵀQᵀ: Δθ = Q·R⁻ᵀt
        if not measure >= threshold:  # also catches NaN entries
            raise SingularJacobian(None, measure)
        if rows == columns:
            return cast(Vector, np.linalg.solve(jacobian, task_vector))
        return jacobian.T @ np.linalg.solve(gram, task_vector)
    except np.linalg.LinAlgError:
        raise SingularJacobian(None, 0.0) from None


def damped_least_squares(jacobian: Matrix, task_vector: Vector, damping: float) -> Vector:
    """Δθ = Jᵀ(JJᵀ + λ²I)⁻¹t, shape (n,) [joint units]; ``np.linalg.lstsq`` when λ = 0.

    Args:
        jacobian: J, shape (m, n) (any m: also tall or singular).
        task_vector: t of eq. (8), shape (m,).
        damping: λ ≥ 0 [task unit/joint unit].
    """
    if damping == 0.0:
        return cast(Vector, np.linalg.lstsq(jacobian, task_vector, rcond=None)[0])
    gram = jacobian @ jacobian.T + damping**2 * np.eye(jacobian.shape[0])
    return jacobian.T @ np.linalg.solve(gram, task_vector)


def singularity_robust_damping(smallest_singular_value: float, threshold: float, max_damping: float) -> float:
    """λ = λ_max·sqrt(1 − (σ_min/ε)²) below σ_min = ε, else 0 (:class:`~clik_pin.inverse.SingularityRobust`)."""
    if smallest_singular_value >= threshold:
        return 0.0
    return max_damping * math.sqrt(1.0 - (smallest_singular_value / threshold) ** 2)


def singularity_robust(jacobian: Matrix, task_vector: Vector, threshold: float, max_damping: float) -> Vector:
    """Δθ = Σ σᵢ/(σᵢ² + λ²)·vᵢuᵢᵀt, shape (n,) [joint units], from ``np.linalg.svd``.

    λ from the smallest singular value (:func:`singularity_robust_damping`); a tall J has
    σ_min = 0, so full damping.
    """
    u, sigma, vt = np.linalg.svd(jacobian, full_matrices=False)
    smallest = float(sigma[-1]) if jacobian.shape[0] <= jacobian.shape[1] else 0.0
    lam = singularity_robust_damping(smallest, threshold, max_damping)
    if lam > 0.0:
        gains = sigma / (sigma**2 + lam**2)
    else:
        gains = np.divide(1.0, sigma, out=np.zeros_like(sigma), where=sigma > 0)
    return vt.T @ (gains * (u.T @ task_vector))


def stack(inverse: StackInverse, jacobian: Matrix, task_vector: Vector) -> Vector:
    """Δθ = J#·t of a task stack, shape (nv,): row weights, then strict priorities (Siciliano–Slotine).

    Δθ₁ = J₁#t₁, Δθ_l = Δθ_{l−1} + (J_l P_{l−1})#(t_l − J_l Δθ_{l−1}), P_l = P_{l−1} − (J_l P_{l−1})⁺(J_l P_{l−1}),
    on the rows scaled by √w (:class:`~clik_pin.inverse.StackInverse`).
    """
    if inverse.row_scale is not None:
        jacobian = inverse.row_scale[:, None] * jacobian
        task_vector = inverse.row_scale * task_vector
    if not inverse.prioritized:
        return apply(inverse.primary, jacobian, task_vector)
    nv = jacobian.shape[1]
    velocity = np.zeros(nv)
    projector = np.eye(nv)
    start = 0
    for level, size in enumerate(inverse.level_sizes):
        block, wanted = jacobian[start:start + size], task_vector[start:start + size]
        start += size
        if level == 0:
            velocity = apply(inverse.primary, block, wanted)
        else:
            rest = wanted - block @ velocity  # t_l − J_l Δθ_{l−1}, with J_l itself
            block = block @ projector
            velocity = velocity + apply(inverse.lower, block, rest)
        if level + 1 < len(inverse.level_sizes):
            _, sigma, vt = np.linalg.svd(block, full_matrices=False)
            rank = int(np.count_nonzero(sigma > PROJECTOR_RANK_TOLERANCE * sigma[0])) if sigma.size else 0
            if rank == nv:
                break  # no null space left: the lower levels get nothing
            projector = projector - vt[:rank].T @ vt[:rank]
    return velocity


def objective_velocity(objective: NullSpaceObjective, q: Vector) -> Vector:
    """Task priority's z(θ), shape (nv,) [rad/s]: the objective's own ``velocity(q)``.

    A posture's is k·(θ_ref ⊖ θ) by ``pin.difference`` (:class:`~clik_pin.inverse.Posture`, one
    Pinocchio call that the core's ``Posture`` is held against), a user objective's is its own.
    """
    return np.asarray(objective.velocity(q), dtype=float)


# ----------------------------------------------------------------------------- any inverse


def apply(inverse: GeneralizedInverse, jacobian: Matrix, task_vector: Vector) -> Vector:
    """Δθ = J#·t of eq. (9), shape (n,), for any inverse: a built-in kind plainly, a user's by its ``apply``.

    A subclass of a built-in kind that keeps the kind's ``apply`` is that kind.

    Raises:
        SingularJacobian: If J# does not exist (``k`` is ``None``; the caller adds it).
    """
    method = type(inverse).apply
    if method is MinimumNorm.apply:
        return minimum_norm(jacobian, task_vector, cast(MinimumNorm, inverse).threshold)
    if method is DampedLeastSquares.apply:
        return damped_least_squares(jacobian, task_vector, cast(DampedLeastSquares, inverse).damping)
    if method is SingularityRobust.apply:
        robust = cast(SingularityRobust, inverse)
        return singularity_robust(jacobian, task_vector, robust.threshold, robust.max_damping)
    if method is StackInverse.apply:
        return stack(cast(StackInverse, inverse), jacobian, task_vector)
    if method is TaskPriority.apply:
        return apply(cast(TaskPriority, inverse).primary, jacobian, task_vector)
    return np.asarray(inverse.apply(jacobian, task_vector), dtype=float)


def apply_at(inverse: GeneralizedInverse, jacobian: Matrix, task_vector: Vector, q: Vector) -> Vector:
    """Δθ at configuration θ, shape (n,): :func:`apply`, plus task priority's null-space term.

    Task priority: Δθ = J#·t + (I − J#J)·z, written J#·t + z − J#·(J·z), with z of
    :func:`objective_velocity`. A user's inverse that overrides ``apply_at`` is called by it.

    Args:
        inverse: Any inverse.
        jacobian: J, shape (m, n).
        task_vector: t of eq. (8), shape (m,).
        q: θ, shape (nq,).
    """
    method = type(inverse).apply_at
    if method is TaskPriority.apply_at:
        priority = cast(TaskPriority, inverse)
        z = objective_velocity(priority.objective, q)
        return apply(priority.primary, jacobian, task_vector) + z - apply(priority.primary, jacobian, jacobian @ z)
    if method is not GeneralizedInverse.apply_at:
        return np.asarray(inverse.apply_at(jacobian, task_vector, q), dtype=float)
    return apply(inverse, jacobian, task_vector)


def matrix(inverse: GeneralizedInverse, jacobian: Matrix) -> Matrix:
    """J# as a matrix, shape (n, m), column j = J#·e_j: for analysis (η ≥ ‖J#‖∞ of Theorem 1)."""
    return np.column_stack([apply(inverse, jacobian, column) for column in np.eye(jacobian.shape[0])])
