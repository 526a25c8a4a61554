"""Generalized inverses J# of the task Jacobian, applied without forming an explicit inverse.

The CLIK step (eq. 9) needs Δθ = J#(θ)·t. An inverse here is an object with a method
``apply(J, t) -> Δθ``. The default, :class:`MinimumNorm`, solves J·Δθ = t exactly for a
square J and returns the minimum-norm solution Δθ = Jᵀ(JJᵀ)⁻¹t for a redundant arm
(more joints than task dimensions). Damped inverses plug in through the same interface.

This module is part of clik_pin's plain reference (:mod:`clik_pin.reference`): plain NumPy, one
expression per formula, held against by the tests. The compiled core (``src/clik_core/inverse.hpp``)
implements the same definitions — the measure, its threshold, the QR refinement and its constants,
the errors — with fast paths of its own (closed forms for up to three rows).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import CoreBound, InverseBase, ObjectiveBase
from clik_pin.exceptions import InvalidArgument, SingularJacobian, UnknownName
from clik_pin.validation import non_negative, positive

#: Below this singularity measure (see :func:`singularity_measure`) J counts as singular.
SINGULARITY_THRESHOLD = 1e-10  # [-], a ratio in [0, 1]
#: Below this the Gram-matrix value of the measure is recomputed from a QR factorization:
#: forming J·Jᵀ squares the condition number, so near zero its det carries round-off of
#: about √ε ≈ 1.5e-8 in the ratio, far above :data:`SINGULARITY_THRESHOLD`.
REFINE_BELOW = 1e-4  # [-]
#: A single task has at most this many rows; a stack's Hadamard ratio falls with its row count
#: even where J is well conditioned, so beyond it J·Jᵀ is refined only when its reciprocal
#: condition number (1-norm) is below :data:`REFINE_RCOND`, where the LU would lose 8 digits.
MAX_TASK_ROWS = 6
REFINE_RCOND = 1e-8  # [-]
_EPS = float(np.finfo(float).eps)


def singularity_measure(jacobian: NDArray[np.float64]) -> float:
    """Scale-free distance of a wide or square Jacobian from singularity, in [0, 1].

    The Hadamard ratio sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ of the rows Jᵢ: 1 when the rows are
    orthogonal, 0 when they are linearly dependent (J loses rank). It does not change when a
    row is scaled, so mixed units (metres and radians) do not distort it. J# of eq. (9) exists
    where it is positive; :class:`MinimumNorm` refuses J below :data:`SINGULARITY_THRESHOLD`.

    Computed from the Gram matrix G = J·Jᵀ (:func:`_gram_measure`). Round-off in det(G) is about
    ε·∏ᵢ‖Jᵢ‖², which puts an absolute error of about √ε ≈ 1e-8 on the ratio; so below
    :data:`REFINE_BELOW` it is recomputed as ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ from a QR factorization Jᵀ = QR
    (:func:`_qr_measure`), accurate to about ε.

    Args:
        jacobian: Task Jacobian J, shape (m, n) with m ≤ n, in task units per joint unit.

    Returns:
        The ratio [-]; 0.0 when a row is zero.
    """
    measure = _gram_measure(jacobian @ jacobian.T)
    return _qr_measure(jacobian) if measure < REFINE_BELOW else measure


def _gram_measure(gram: NDArray[np.float64]) -> float:
    """The Hadamard ratio sqrt(det G / ∏ᵢ Gᵢᵢ) of a Gram matrix G = J·Jᵀ, shape (m, m), in [0, 1].

    Gᵢᵢ = ‖Jᵢ‖², so this is sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖ (:func:`singularity_measure`); a det that
    round-off makes negative counts as 0. Returns 0.0 when a row of J is zero.
    """
    scale = float(np.prod(np.diagonal(gram)))
    if scale == 0.0:
        return 0.0
    det = float(np.linalg.det(gram))
    return math.sqrt(max(det, 0.0)) / math.sqrt(scale)


def _qr_measure(jacobian: NDArray[np.float64]) -> float:
    """The Hadamard ratio ∏|Rᵢᵢ| / ∏ᵢ‖Jᵢ‖ with Jᵀ = QR (Householder), shape (m, n): accurate to about ε near zero.

    |det R| = sqrt(det(J·Jᵀ)), so this is the ratio of :func:`singularity_measure` without
    squaring κ(J). Returns 0.0 when a row of J is zero.
    """
    return _qr_factors(jacobian)[0]


def _qr_factors(
    jacobian: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """The Hadamard ratio from Jᵀ = QR, and Q, shape (n, m), and R, shape (m, m), of J, shape (m, n).

    Returns:
        ``(ratio, Q, R)``; ``(0.0, None, None)`` when a row of J is zero.
    """
    scale = float(np.prod(np.linalg.norm(jacobian, axis=1)))
    if scale == 0.0:
        return 0.0, None, None
    orthonormal, triangle = np.linalg.qr(jacobian.T)
    return float(np.prod(np.abs(np.diagonal(triangle)))) / scale, orthonormal, triangle


def _refines(rows: int, measure: float, gram: NDArray[np.float64]) -> bool:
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


class GeneralizedInverse(CoreBound, InverseBase):
    """Interface of a generalized inverse J# of eq. (9): Δθ = J#·t without forming J#.

    An object of the compiled core (``clik_pin._core.InverseBase``, :mod:`clik_pin.bound`): the
    core runs the built-in inverses itself and calls any other's :meth:`apply` (and
    :meth:`apply_at`, when a subclass overrides it) back.
    """

    name: str
    _core_base = InverseBase

    def __init__(self) -> None:
        """Nothing to set (the C++ part is built in ``__new__``)."""

    @abstractmethod
    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J#·t of eq. (9).

        Args:
            jacobian: J, shape (m, n), in task units per joint unit (e.g. [m/rad]).
            task_vector: t of eq. (8), shape (m,), in task units (e.g. [m]).

        Returns:
            Δθ, shape (n,), in joint units (e.g. [rad]).

        Raises:
            SingularJacobian: If J# does not exist (``k`` is ``None``; the caller adds it).
        """

    def apply_at(
        self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64], q: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Δθ at configuration ``q``: :meth:`apply` unless the inverse adds a secondary objective.

        :class:`~clik_pin.reference.law.ClikLaw` calls this; :class:`TaskPriority` overrides it to add a
        null-space velocity that depends on ``q``.
        """
        return self.apply(jacobian, task_vector)

    def matrix(self, jacobian: NDArray[np.float64]) -> NDArray[np.float64]:
        """J# as a matrix, shape (n, m), column j = J#·e_j: for analysis (η ≥ ‖J#‖∞ of Theorem 1)."""
        return np.column_stack([self.apply(jacobian, column) for column in np.eye(jacobian.shape[0])])

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name}


class MinimumNorm(GeneralizedInverse):
    r"""J# of eq. (9) for a full-row-rank J: the exact J⁻¹ (square J) or the minimum-norm Jᵀ(JJᵀ)⁻¹ (wide J).

    Δθ = J#t is the solution of J·Δθ = t of least ‖Δθ‖₂. Away from singularities (measure ≥
    :data:`REFINE_BELOW`) a square J is solved by LU (``np.linalg.solve``) and a wide one through
    the Gram matrix, Δθ = Jᵀ·solve(J·Jᵀ, t). Closer to one (:func:`_refines`) J·Jᵀ has lost the
    digits (its round-off grows with κ(J)²), so the measure is taken from Jᵀ = QR and a wide J is
    solved as Δθ = Q·R⁻ᵀt (J = RᵀQᵀ); a square J keeps its LU solve, whose error already grows
    with κ(J) only.

    Args:
        threshold: J counts as singular when :func:`singularity_measure` falls below this [-].
    """

    name = "minimum-norm"

    def __init__(self, threshold: float = SINGULARITY_THRESHOLD) -> None:
        self.threshold = float(threshold)

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J⁻¹t (square J) or Jᵀ(JJᵀ)⁻¹t (wide J) of eq. (9).

        Args:
            jacobian: J, shape (m, n) with m ≤ n, in task units per joint unit (e.g. [m/rad]).
            task_vector: t of eq. (8), shape (m,), in task units (e.g. [m]).

        Returns:
            Δθ, shape (n,), in joint units (e.g. [rad]).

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
        gram = jacobian @ jacobian.T
        measure = _gram_measure(gram)
        if _refines(rows, measure, gram):
            measure, orthonormal, triangle = _qr_factors(jacobian)
            if not measure >= self.threshold:  # also catches NaN entries
                raise SingularJacobian(None, measure)
            if rows == columns:
                return cast(NDArray[np.float64], np.linalg.solve(jacobian, task_vector))
            if orthonormal is None or triangle is None or measure < _EPS:  # rank-deficient, threshold ≈ 0
                raise SingularJacobian(None, measure)
            return orthonormal @ np.linalg.solve(triangle.T, task_vector)  # J = RᵀQᵀ: Δθ = Q·R⁻ᵀt
        if not measure >= self.threshold:  # also catches NaN entries
            raise SingularJacobian(None, measure)
        if rows == columns:
            return cast(NDArray[np.float64], np.linalg.solve(jacobian, task_vector))
        return jacobian.T @ np.linalg.solve(gram, task_vector)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "threshold": self.threshold}


class DampedLeastSquares(GeneralizedInverse):
    """Damped least squares with a fixed damping λ: Δθ = Jᵀ(JJᵀ + λ²I)⁻¹t.

    Minimises ‖JΔθ − t‖² + λ²‖Δθ‖²: defined at every configuration (also singular ones and
    for tasks with more dimensions than joints), at the price of a tracking error of order
    λ²/σ² along directions with singular value σ. λ = 0 is the minimum-norm solution.

    Args:
        damping: λ ≥ 0, in task units per joint unit (e.g. [m/rad]).
    """

    name = "damped"

    def __init__(self, damping: float = 1e-2) -> None:
        self.damping = non_negative(damping, "damping (λ)")

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = Jᵀ(JJᵀ + λ²I)⁻¹t, shape (n,) [joint units], for J# of eq. (9); ``np.linalg.lstsq`` when λ = 0.

        Args:
            jacobian: J, shape (m, n) (any m: also tall or singular).
            task_vector: t of eq. (8), shape (m,).
        """
        if self.damping == 0.0:
            return cast(NDArray[np.float64], np.linalg.lstsq(jacobian, task_vector, rcond=None)[0])
        gram = jacobian @ jacobian.T + self.damping**2 * np.eye(jacobian.shape[0])
        return jacobian.T @ np.linalg.solve(gram, task_vector)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "damping": self.damping}


class SingularityRobust(GeneralizedInverse):
    r"""Damping that switches on near singular configurations, from the smallest singular value.

    With the singular values σᵢ of J (SVD J = UΣVᵀ) and σ_min the smallest of the min(m, n),

    .. math::
        λ^2 = \begin{cases} 0 & σ_{min} ≥ ε \\ λ_{max}^2 (1 - (σ_{min}/ε)^2) & σ_{min} < ε \end{cases},
        \qquad Δθ = \sum_i \frac{σ_i}{σ_i^2 + λ^2} v_i u_i^\top t,

    (Maciejewski and Klein's / Chiaverini's damped least squares), so far from singularities it
    is the exact minimum-norm inverse and near them the joint velocities stay bounded:
    ‖Δθ‖ ≤ ‖t‖·max_σ σ/(σ² + λ(σ)²), which is 1/ε for λ_max ≥ ε and
    max(1/ε, 1/(2λ_max·sqrt(1 − λ_max²/ε²))) for λ_max < ε.

    Args:
        threshold: ε > 0, the singular value below which damping starts [task unit/joint unit].
        max_damping: λ_max > 0, the damping at an exact singularity.

    Attributes:
        last_damping: λ used by the last call (for diagnostics).
    """

    name = "singularity-robust"

    def __init__(self, threshold: float = 0.05, max_damping: float = 0.05) -> None:
        self.threshold = positive(threshold, "threshold (ε)")
        self.max_damping = positive(max_damping, "max_damping (λ_max)")
        self.last_damping = 0.0

    def damping(self, smallest_singular_value: float) -> float:
        """λ = λ_max·sqrt(1 − (σ_min/ε)²) below ε, else 0 (the class docstring), for σ_min [task unit/joint unit]."""
        if smallest_singular_value >= self.threshold:
            return 0.0
        return self.max_damping * math.sqrt(1.0 - (smallest_singular_value / self.threshold) ** 2)

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = Σ σᵢ/(σᵢ² + λ²)·vᵢuᵢᵀt, shape (n,) [joint units], for J# of eq. (9), from ``np.linalg.svd``.

        Args:
            jacobian: J, shape (m, n) (any m; a tall J has σ_min = 0, so full damping).
            task_vector: t of eq. (8), shape (m,).
        """
        u, sigma, vt = np.linalg.svd(jacobian, full_matrices=False)
        smallest = float(sigma[-1]) if jacobian.shape[0] <= jacobian.shape[1] else 0.0
        self.last_damping = lam = self.damping(smallest)
        if lam > 0.0:
            gains = sigma / (sigma**2 + lam**2)
        else:
            gains = np.divide(1.0, sigma, out=np.zeros_like(sigma), where=sigma > 0)
        return vt.T @ (gains * (u.T @ task_vector))

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "threshold": self.threshold, "max_damping": self.max_damping}


class NullSpaceObjective(CoreBound, ObjectiveBase):
    """A secondary joint velocity z(θ) for redundant arms, projected into the null space of J.

    An object of the compiled core (``clik_pin._core.ObjectiveBase``): the core computes
    :class:`Posture` and :class:`JointCentering` itself and calls any other's :meth:`velocity` back.
    """

    name: str
    _core_base = ObjectiveBase

    def __init__(self) -> None:
        """Nothing to set (the C++ part is built in ``__new__``)."""

    @abstractmethod
    def velocity(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """z(θ), shape (nv,) [rad/s]."""

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"objective": self.name}


class Posture(NullSpaceObjective):
    """Pull towards a posture: z = k·(θ_ref ⊖ θ), through ``pin.difference``.

    Args:
        model: The Pinocchio model.
        q_ref: θ_ref, shape (nq,).
        gain: k ≥ 0 [1/s].
    """

    name = "posture"

    def __init__(self, model: pin.Model, q_ref: NDArray[np.float64], gain: float = 1.0) -> None:
        self.model = model
        self.q_ref = np.array(q_ref, dtype=float)
        if self.q_ref.shape != (model.nq,):
            raise InvalidArgument(f"q_ref must have shape ({model.nq},), got {self.q_ref.shape}")
        self.gain = non_negative(gain, "gain", " [1/s]")

    def velocity(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """k·pin.difference(model, q, q_ref), shape (nv,)."""
        return self.gain * pin.difference(self.model, q, self.q_ref)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"objective": self.name, "gain": self.gain, "q_ref": self.q_ref.tolist()}


class JointCentering(Posture):
    """Joint centring: a posture at the middle of each joint's position limits.

    Coordinates without finite limits, and those of joints whose configuration is not a vector
    (nq ≠ nv: free-flyer bases, spherical, planar and continuous joints, whose midpoint of limits
    is no configuration, e.g. a quaternion of zeros), keep their current value (z = 0 there).

    Args:
        model: The Pinocchio model.
        gain: k ≥ 0 [1/s].
    """

    name = "joint-centering"

    def __init__(self, model: pin.Model, gain: float = 1.0) -> None:
        lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
        with np.errstate(over="ignore"):  # a free flyer's ±DBL_MAX limits span inf: unbounded
            limited = np.isfinite(lower) & np.isfinite(upper) & (upper - lower < 1e10)
        self.bounded = limited & _vector_coordinates(model)
        super().__init__(model, pin.neutral(model), gain)
        self.q_ref[self.bounded] = 0.5 * (lower + upper)[self.bounded]

    def velocity(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """k·(θ_mid ⊖ θ) on the bounded coordinates, 0 elsewhere, shape (nv,)."""
        target = np.array(q, dtype=float)
        target[self.bounded] = self.q_ref[self.bounded]
        return self.gain * pin.difference(self.model, q, target)


def _vector_coordinates(model: pin.Model) -> NDArray[np.bool_]:
    """Which configuration coordinates, shape (nq,), belong to joints with nq = nv (revolute, prismatic)."""
    vector = np.zeros(model.nq, dtype=bool)
    for joint in list(model.joints)[1:]:
        if joint.nq == joint.nv:
            vector[joint.idx_q:joint.idx_q + joint.nq] = True
    return vector


class TaskPriority(GeneralizedInverse):
    r"""The primary task first, a secondary objective in its null space.

    .. math::
        Δθ = J^{\#} t + (I - J^{\#} J)\, z(θ),

    where J# is the ``primary`` inverse and z the objective's velocity. With the exact
    (minimum-norm) J#, (I − J#J) is the orthogonal projector onto the null space of J, so the
    secondary motion does not change the task velocity J·Δθ = t (the task error is kept);
    with a damped J# it is only approximately so.

    Args:
        objective: The secondary objective (e.g. :class:`JointCentering`, :class:`Posture`).
        primary: The inverse of the primary task; :class:`MinimumNorm` by default.
    """

    name = "task-priority"

    def __init__(self, objective: NullSpaceObjective, primary: GeneralizedInverse | None = None) -> None:
        self.objective = objective
        self.primary = primary if primary is not None else MinimumNorm()

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """J#·t of the primary inverse, shape (n,) (no configuration, so no secondary term)."""
        return self.primary.apply(jacobian, task_vector)

    def apply_at(
        self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64], q: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Δθ = J#·t + (I − J#J)·z, written J#·t + z − J#·(J·z), with z = objective.velocity(q), shape (n,).

        Args:
            jacobian: J, shape (m, n).
            task_vector: t of eq. (8), shape (m,).
            q: θ, shape (nq,).
        """
        z = self.objective.velocity(q)
        return self.primary.apply(jacobian, task_vector) + z - self.primary.apply(jacobian, jacobian @ z)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "primary": self.primary.describe(), **self.objective.describe()}


#: A level's singular values below this fraction of its largest leave the null space to the
#: levels below (``PROJECTOR_RANK_TOLERANCE`` in ``src/clik_core/inverse.hpp``).
PROJECTOR_RANK_TOLERANCE = 1e-10


class StackInverse(GeneralizedInverse):
    r"""How a task stack's rows combine (:mod:`clik_pin.tasks.stack`): weights within a level, strict priorities across.

    With S = diag(√w) row by row and one level, Δθ = J₁#(S J, S t): the weighted least-squares
    step (the ``primary`` inverse of the scaled rows). With levels 1..L (rows in level order),
    Siciliano–Slotine:

    .. math::
        Δθ_1 = J_1^{\#} t_1, \quad
        Δθ_l = Δθ_{l-1} + (J_l P_{l-1})^{\#}(t_l - J_l Δθ_{l-1}), \quad
        P_l = P_{l-1} - (J_l P_{l-1})^{+} (J_l P_{l-1}),

    with P₀ = I, J₁# the ``primary`` inverse and each lower level's (J_l P_{l−1})# singularity-robust
    (``lower``), so a lower task that conflicts with a higher one is damped, not forced. With an
    exact J₁# the higher levels' task velocities are untouched by the lower ones: J_k P_l = 0 for k ≤ l.

    Args:
        primary: The inverse of the first level (minimum-norm, damped, singularity-robust, a user's).
        level_sizes: Rows per level, highest first.
        row_scale: √w per row, shape (dim,), or ``None`` for weights 1.
        lower: The inverse of the lower levels; ``SingularityRobust()`` by default.
    """

    name = "stack"

    def __init__(
        self,
        primary: GeneralizedInverse,
        level_sizes: tuple[int, ...],
        row_scale: NDArray[np.float64] | None = None,
        lower: SingularityRobust | None = None,
    ) -> None:
        self.primary = primary
        self.level_sizes = tuple(int(size) for size in level_sizes)
        self.row_scale = None if row_scale is None else np.asarray(row_scale, dtype=float)
        self.lower = lower if lower is not None else SingularityRobust()

    @property
    def prioritized(self) -> bool:
        """Whether there is more than one level."""
        return len(self.level_sizes) > 1

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J#·t of the stack, shape (nv,) (see the class docstring)."""
        if self.row_scale is not None:
            jacobian = self.row_scale[:, None] * jacobian
            task_vector = self.row_scale * task_vector
        if not self.prioritized:
            return self.primary.apply(jacobian, task_vector)
        nv = jacobian.shape[1]
        velocity = np.zeros(nv)
        projector = np.eye(nv)
        start = 0
        for level, size in enumerate(self.level_sizes):
            block, wanted = jacobian[start:start + size], task_vector[start:start + size]
            start += size
            if level == 0:
                velocity = self.primary.apply(block, wanted)
            else:
                rest = wanted - block @ velocity  # t_l − J_l Δθ_{l−1}, with J_l itself
                block = block @ projector
                velocity = velocity + self.lower.apply(block, rest)
            if level + 1 < len(self.level_sizes):
                _, sigma, vt = np.linalg.svd(block, full_matrices=False)
                rank = int(np.count_nonzero(sigma > PROJECTOR_RANK_TOLERANCE * sigma[0])) if sigma.size else 0
                if rank == nv:
                    break  # no null space left: the lower levels get nothing
                projector = projector - vt[:rank].T @ vt[:rank]
        return velocity

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {**self.primary.describe(), "levels": list(self.level_sizes), "weighted": self.row_scale is not None}


#: Inverse classes by CLI name (``task-priority`` needs an objective; see :func:`make_inverse`).
INVERSES: dict[str, type[GeneralizedInverse]] = {
    "minimum-norm": MinimumNorm,
    "damped": DampedLeastSquares,
    "singularity-robust": SingularityRobust,
    "task-priority": TaskPriority,
}


#: The inverses :func:`make_inverse` builds from a name alone: the CLI's ``--inverse`` choices.
INVERSE_NAMES: tuple[str, ...] = ("minimum-norm", "damped", "singularity-robust")


def make_inverse(name: str, damping: float | None = None) -> GeneralizedInverse:
    """The inverse called ``name``, with an optional damping (λ, or λ_max for singularity-robust).

    The one factory for named inverses (runs, sweeps, the CLI): ``task-priority`` is not among
    them, since it needs an objective; build :class:`TaskPriority` in Python.

    Raises:
        UnknownName: If ``name`` is not in :data:`INVERSE_NAMES`.
        InvalidArgument: For a damping on an inverse without one.
    """
    if name not in INVERSE_NAMES:
        raise UnknownName(
            "inverse", name, INVERSE_NAMES, "task-priority needs an objective: build TaskPriority(...) in Python"
        )
    if damping is None:
        return INVERSES[name]()
    if name == "damped":
        return DampedLeastSquares(damping)
    if name == "singularity-robust":
        return SingularityRobust(max_damping=damping)
    raise InvalidArgument(f"the {name} inverse has no damping; use --inverse damped or singularity-robust")


def priority_level_sizes(inverse: GeneralizedInverse) -> tuple[int, ...]:
    """A task stack's rows per priority level (its :class:`StackInverse`, also under task priority), or ()."""
    stacked = inverse.primary if isinstance(inverse, TaskPriority) else inverse
    return stacked.level_sizes if isinstance(stacked, StackInverse) and stacked.prioritized else ()
