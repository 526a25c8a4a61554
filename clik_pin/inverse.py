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


def singularity_measure(jacobian: NDArray[np.float64]) -> float:
    """Scale-free distance of a wide or square Jacobian from singularity, in [0, 1].

    The Hadamard ratio sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ of the rows Jᵢ: 1 when the rows are
    orthogonal, 0 when they are linearly dependent (J loses rank). It does not change when a
    row is scaled, so mixed units (metres and radians) do not distort it.

    Args:
        jacobian: Task Jacobian, shape (m, n) with m ≤ n.

    Returns:
        The ratio; 0.0 when a row is zero.
    """
    row_norms = np.sqrt(np.einsum("ij,ij->i", jacobian, jacobian))
    scale = float(np.prod(row_norms))
    if scale == 0.0:
        return 0.0
    gram = jacobian @ jacobian.T
    det = float(np.linalg.det(gram))
    return math.sqrt(max(det, 0.0)) / scale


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

    Args:
        threshold: J counts as singular when :func:`singularity_measure` falls below this.
    """

    name = "minimum-norm"

    def __init__(self, threshold: float = SINGULARITY_THRESHOLD) -> None:
        self.threshold = float(threshold)

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J⁻¹t (square J) or Jᵀ(JJᵀ)⁻¹t (wide J), shape (n,)."""
        rows, columns = jacobian.shape
        if rows > columns:
            raise InvalidArgument(
                f"the task has {rows} dimensions but the robot only {columns} degrees of freedom; "
                "no exact inverse exists: track fewer axes (a task mask) or use a damped inverse"
            )
        measure = singularity_measure(jacobian)
        if measure < self.threshold:
            raise SingularJacobian(None, measure)
        if rows == columns:
            return np.linalg.solve(jacobian, task_vector)
        return jacobian.T @ np.linalg.solve(jacobian @ jacobian.T, task_vector)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "threshold": self.threshold}


#: Inverse classes by CLI name.
INVERSES: dict[str, type[GeneralizedInverse]] = {"minimum-norm": MinimumNorm}
