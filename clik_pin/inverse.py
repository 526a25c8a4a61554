"""Generalized inverses J# of the task Jacobian, applied without forming an explicit inverse.

The CLIK step (eq. 9) needs Δθ = J#(θ)·t. An inverse here is an object with a method
``apply(J, t) -> Δθ``. The default, :class:`MinimumNorm`, solves J·Δθ = t exactly for a
square J and returns the minimum-norm solution Δθ = Jᵀ(JJᵀ)⁻¹t for a redundant arm
(more joints than task dimensions). Damped inverses plug in through the same interface.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, SingularJacobian

#: Below this singularity measure (see :func:`singularity_measure`) J counts as singular.
SINGULARITY_THRESHOLD = 1e-10  # [-], a ratio in [0, 1]
#: Below this the Gram-matrix value of the measure is recomputed from a QR factorization:
#: forming J·Jᵀ squares the condition number, so near zero its det carries round-off of
#: about √ε ≈ 1.5e-8 in the ratio, far above :data:`SINGULARITY_THRESHOLD`.
REFINE_BELOW = 1e-4  # [-]
_EPS = float(np.finfo(float).eps)


def singularity_measure(jacobian: NDArray[np.float64]) -> float:
    """Scale-free distance of a wide or square Jacobian from singularity, in [0, 1].

    The Hadamard ratio sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ of the rows Jᵢ: 1 when the rows are
    orthogonal, 0 when they are linearly dependent (J loses rank). It does not change when a
    row is scaled, so mixed units (metres and radians) do not distort it.

    Computed from the Gram matrix G = J·Jᵀ (its diagonal holds the squared row norms); for
    m ≤ 3 rows in closed form on Python floats (numpy's generic dispatch costs more than the
    arithmetic at this size). Round-off in det(G) is about ε·∏ᵢ‖Jᵢ‖², which puts an absolute
    error of about √ε ≈ 1e-8 on the ratio; so below :data:`REFINE_BELOW` it is recomputed as
    ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ from a QR factorization Jᵀ = QR, accurate to about ε.

    Args:
        jacobian: Task Jacobian, shape (m, n) with m ≤ n.

    Returns:
        The ratio; 0.0 when a row is zero.
    """
    rows = jacobian.shape[0]
    measure = _small_gram(jacobian)[0] if rows <= 3 else _gram_measure(jacobian @ jacobian.T)
    return _qr_measure(jacobian) if measure < REFINE_BELOW else measure


def _qr_measure(jacobian: NDArray[np.float64]) -> float:
    """The Hadamard ratio ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ with Jᵀ = QR (Householder): accurate to about ε near zero."""
    return _qr_factors(jacobian)[0]


def _qr_factors(
    jacobian: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """Hadamard ratio from Jᵀ = QR, and Q (n, m), R (m, m); ``(0.0, None, None)`` when a row is zero."""
    scale = float(np.prod(np.linalg.norm(jacobian, axis=1)))
    if scale == 0.0:
        return 0.0, None, None
    orthonormal, triangle = np.linalg.qr(jacobian.T)
    return float(np.prod(np.abs(np.diagonal(triangle)))) / scale, orthonormal, triangle


def _gram_measure(gram: NDArray[np.float64]) -> float:
    """The Hadamard ratio from the Gram matrix G = J·Jᵀ, shape (m, m) (numpy route, any m)."""
    scale = float(np.prod(np.diagonal(gram)))
    if scale == 0.0:
        return 0.0
    det = float(np.linalg.det(gram))
    return math.sqrt(max(det, 0.0)) / math.sqrt(scale)


def _small_gram(jacobian: NDArray[np.float64]) -> tuple[float, list[list[float]]]:
    """Hadamard ratio and Gram matrix G = J·Jᵀ (nested lists) of a J with 1 to 3 rows, in Python floats.

    G comes from one BLAS product; its determinant and the ratio are closed-form.
    """
    gram = jacobian.dot(jacobian.T).tolist()
    rows = len(gram)
    if rows == 1:
        scale = gram[0][0]
        det = scale
    elif rows == 2:
        (a, b), (_, d) = gram
        scale = a * d
        det = a * d - b * b
    else:
        (a, b, c), (_, d, e), (_, _, f) = gram
        scale = a * d * f
        det = a * (d * f - e * e) - b * (b * f - c * e) + c * (b * e - c * d)
    if scale == 0.0:
        return 0.0, gram
    return math.sqrt(max(det, 0.0)) / math.sqrt(scale), gram


def _solve_small(matrix: list[list[float]], rhs: list[float]) -> list[float]:
    """Solve A·x = b for a non-singular 1×1, 2×2 or 3×3 A (nested lists), by the adjugate (Cramer's rule)."""
    size = len(matrix)
    if size == 1:
        det = matrix[0][0]
        if det == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        return [rhs[0] / det]
    if size == 2:
        (a, b), (c, d) = matrix
        u, v = rhs
        det = a * d - b * c
        if det == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        return [(d * u - b * v) / det, (a * v - c * u) / det]
    (a, b, c), (d, e, f), (g, h, i) = matrix
    u, v, w = rhs
    c00, c01, c02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c00 + b * c01 + c * c02
    if det == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    return [
        (c00 * u + (c * h - b * i) * v + (b * f - c * e) * w) / det,
        (c01 * u + (a * i - c * g) * v + (c * d - a * f) * w) / det,
        (c02 * u + (b * g - a * h) * v + (a * e - b * d) * w) / det,
    ]


class GeneralizedInverse(ABC):
    """Interface of a generalized inverse: Δθ = J#·t without forming J#."""

    name: str

    @abstractmethod
    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J#·t.

        Args:
            jacobian: J, shape (m, n).
            task_vector: t, shape (m,).

        Returns:
            Δθ, shape (n,).

        Raises:
            SingularJacobian: If J# does not exist (``k`` is ``None``; the caller adds it).
        """

    def matrix(self, jacobian: NDArray[np.float64]) -> NDArray[np.float64]:
        """J# as a matrix, shape (n, m): only for analysis (e.g. ‖J#‖∞ in Theorem 1)."""
        return np.column_stack([self.apply(jacobian, column) for column in np.eye(jacobian.shape[0])])

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name}


class MinimumNorm(GeneralizedInverse):
    """Exact solve for a square J, minimum-norm solution Jᵀ(JJᵀ)⁻¹t for a wide (redundant) J.

    Away from singularities (measure ≥ :data:`REFINE_BELOW`) the solve is closed-form for up to
    3 rows (Cramer's rule on J, or on J·Jᵀ for a wide J) and LAPACK otherwise; closer to one a
    square J is solved by LU and a wide J through Jᵀ = QR (Δθ = Q·R⁻ᵀt): errors that grow with
    κ(J), not κ(J)² as through J·Jᵀ.

    Args:
        threshold: J counts as singular when :func:`singularity_measure` falls below this.
    """

    name = "minimum-norm"

    def __init__(self, threshold: float = SINGULARITY_THRESHOLD) -> None:
        self.threshold = float(threshold)

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J⁻¹t (square J) or Jᵀ(JJᵀ)⁻¹t (wide J), shape (n,).

        Raises:
            SingularJacobian: Below the threshold, or when LAPACK finds J exactly singular
                (possible with ``threshold=0``).
            InvalidArgument: For a tall J (more task dimensions than joints).
        """
        try:
            return self._apply(jacobian, task_vector)
        except np.linalg.LinAlgError:
            raise SingularJacobian(None, 0.0) from None

    def _apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        rows, columns = jacobian.shape
        if rows > columns:
            raise InvalidArgument(
                f"the task has {rows} dimensions but the robot only {columns} degrees of freedom; "
                "no exact inverse exists: track fewer axes (a task mask) or use a damped inverse"
            )
        if rows <= 3:  # closed form on Python floats: cheaper than numpy's dispatch at this size
            measure, gram = _small_gram(jacobian)
        else:
            gram = jacobian @ jacobian.T
            measure = _gram_measure(gram)
        if measure < REFINE_BELOW:
            # near a singularity: J·Jᵀ has lost the accuracy (κ² round-off), so measure and solve use
            # Jᵀ = QR instead: J = RᵀQᵀ, and the minimum-norm (or exact) solution is Q·R⁻ᵀt
            measure, orthonormal, triangle = _qr_factors(jacobian)
            if not measure >= self.threshold:  # also catches NaN entries
                raise SingularJacobian(None, measure)
            if rows == columns:  # LU on J itself: its error already grows with κ(J) only
                return np.linalg.solve(jacobian, task_vector)
            if orthonormal is None or triangle is None or measure < _EPS:  # rank-deficient, threshold ≈ 0
                raise SingularJacobian(None, measure)
            return orthonormal @ np.linalg.solve(triangle.T, task_vector)
        if not measure >= self.threshold:  # also catches NaN entries
            raise SingularJacobian(None, measure)
        if rows <= 3:
            if rows == columns:
                return np.array(_solve_small(jacobian.tolist(), np.asarray(task_vector, dtype=float).tolist()))
            return np.array(_solve_small(gram, np.asarray(task_vector, dtype=float).tolist())).dot(jacobian)
        if rows == columns:
            return np.linalg.solve(jacobian, task_vector)
        return jacobian.T @ np.linalg.solve(gram, task_vector)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "threshold": self.threshold}


#: Inverse classes by CLI name.
INVERSES: dict[str, type[GeneralizedInverse]] = {"minimum-norm": MinimumNorm}
