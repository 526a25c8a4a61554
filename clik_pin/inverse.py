"""Generalized inverses J# of the task Jacobian (eq. 9): what each one is, and the core's object of it.

The CLIK step (eq. 9) needs Δθ = J#(θ)·t. An inverse here is an object with a method
``apply(J, t) -> Δθ``. The default, :class:`MinimumNorm`, solves J·Δθ = t exactly for a
square J and returns the minimum-norm solution Δθ = Jᵀ(JJᵀ)⁻¹t for a redundant arm
(more joints than task dimensions). Damped inverses plug in through the same interface, and so
does yours (a :class:`GeneralizedInverse` subclass, called back by the core).

The built-in kinds compute on the compiled core (``src/clik_core/inverse.hpp``): their ``apply``
is the core's, through the object :func:`core_law_inverse` builds. Their plain-NumPy reference,
written as the definitions, is :mod:`clik_pin.reference.inverse`.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import CoreBound, InverseBase, ObjectiveBase, _core
from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.validation import non_negative, positive

#: Below this singularity measure (:func:`clik_pin.reference.inverse.singularity_measure`, the
#: Hadamard ratio of J·Jᵀ) J counts as singular.
SINGULARITY_THRESHOLD = 1e-10  # [-], a ratio in [0, 1]


def _checked(jacobian: Any, task_vector: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """J, shape (m, n), and t, shape (m,), as float arrays (from any array-like), for the core's ``apply``.

    Raises:
        InvalidArgument: When J is not a matrix or t not a vector of its m rows.
    """
    jacobian, task_vector = np.asarray(jacobian, dtype=float), np.asarray(task_vector, dtype=float)
    if jacobian.ndim != 2 or task_vector.shape != (jacobian.shape[0],):
        raise InvalidArgument(f"J# needs J of shape (m, n) and t of shape (m,), got {jacobian.shape} and "
                              f"{task_vector.shape}")
    return jacobian, task_vector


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

        The core calls it back on a user's inverse that overrides it; :class:`TaskPriority`
        overrides it to add a null-space velocity that depends on ``q``.
        """
        return self.apply(jacobian, task_vector)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name}


class MinimumNorm(GeneralizedInverse):
    r"""J# of eq. (9) for a full-row-rank J: the exact J⁻¹ (square J) or the minimum-norm Jᵀ(JJᵀ)⁻¹ (wide J).

    Δθ = J#t is the solution of J·Δθ = t of least ‖Δθ‖₂, solved without forming J# (through J·Jᵀ,
    or a QR factorization of Jᵀ near a singularity: :func:`clik_pin.reference.inverse.minimum_norm`).

    Args:
        threshold: J counts as singular when its singularity measure (the Hadamard ratio
            sqrt(det(J·Jᵀ)) / ∏ᵢ‖Jᵢ‖, :func:`clik_pin.reference.inverse.singularity_measure`) falls
            below this [-].
    """

    name = "minimum-norm"

    def __init__(self, threshold: float = SINGULARITY_THRESHOLD) -> None:
        self.threshold = float(threshold)

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J⁻¹t (square J) or Jᵀ(JJᵀ)⁻¹t (wide J) of eq. (9), on the core.

        Args:
            jacobian: J, shape (m, n) with m ≤ n, in task units per joint unit (e.g. [m/rad]).
            task_vector: t of eq. (8), shape (m,), in task units (e.g. [m]).

        Returns:
            Δθ, shape (n,), in joint units (e.g. [rad]).

        Raises:
            SingularJacobian: Below the threshold, or when J is exactly singular.
            InvalidArgument: For a tall J (more task dimensions than joints).
        """
        return np.asarray(self.core_inverse().apply(*_checked(jacobian, task_vector)))

    def core_inverse(self) -> Any:
        """The core's object of this kind, ``clik_pin._core.MinimumNorm(threshold)``."""
        return _core.MinimumNorm(float(self.threshold))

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
        """Δθ = Jᵀ(JJᵀ + λ²I)⁻¹t, shape (n,) [joint units], for J# of eq. (9), on the core (least squares when λ = 0).

        Args:
            jacobian: J, shape (m, n) (any m: also tall or singular).
            task_vector: t of eq. (8), shape (m,).
        """
        return np.asarray(self.core_inverse().apply(*_checked(jacobian, task_vector)))

    def core_inverse(self) -> Any:
        """The core's object of this kind, ``clik_pin._core.DampedLeastSquares(damping)``."""
        return _core.DampedLeastSquares(float(self.damping))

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
    """

    name = "singularity-robust"

    def __init__(self, threshold: float = 0.05, max_damping: float = 0.05) -> None:
        self.threshold = positive(threshold, "threshold (ε)")
        self.max_damping = positive(max_damping, "max_damping (λ_max)")

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = Σ σᵢ/(σᵢ² + λ²)·vᵢuᵢᵀt, shape (n,) [joint units], for J# of eq. (9), on the core.

        Args:
            jacobian: J, shape (m, n) (any m; a tall J has σ_min = 0, so full damping).
            task_vector: t of eq. (8), shape (m,).
        """
        return np.asarray(self.core_inverse().apply(*_checked(jacobian, task_vector)))

    def core_inverse(self) -> Any:
        """The core's object of this kind, ``clik_pin._core.SingularityRobust(threshold, max_damping)``."""
        return _core.SingularityRobust(float(self.threshold), float(self.max_damping))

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
        """Δθ = J#·t of the stack, shape (nv,) (see the class docstring), on the core."""
        return np.asarray(core_law_inverse(self).apply(*_checked(jacobian, task_vector)))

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


# ------------------------------------------------------------------------- the core's objects

#: The built-in kinds of a primary inverse, each with its core object (``core_inverse``).
PRIMARY_KINDS = (MinimumNorm, DampedLeastSquares, SingularityRobust)


def is_external_inverse(inverse: GeneralizedInverse) -> bool:
    """Whether the core runs ``inverse`` by calling its ``apply(J, t)`` back: one that is not built in.

    Any :class:`GeneralizedInverse` but the built-in minimum-norm, damped, singularity-robust,
    task-priority and stack ones (a subclass of one of them is the user's); the core calls its
    ``apply_at(J, t, q)`` too when it overrides it.
    """
    built_in = (TaskPriority, StackInverse, *PRIMARY_KINDS)
    return isinstance(inverse, GeneralizedInverse) and type(inverse) not in built_in


def core_inverse(inverse: GeneralizedInverse) -> Any:
    """The core's object for one plain inverse (a stack's or task priority's primary one).

    The bound kind of the same name (``_core.MinimumNorm``, ``_core.DampedLeastSquares``,
    ``_core.SingularityRobust``, from the class's ``core_inverse``), or a user's inverse itself,
    which the core calls back.
    """
    if is_external_inverse(inverse):
        return inverse
    if not isinstance(inverse, PRIMARY_KINDS):
        raise InvalidArgument(f"a {inverse.name} inverse cannot be a primary inverse; use one of minimum-norm, "
                              "damped, singularity-robust or your own")
    return inverse.core_inverse()


def core_objective(objective: NullSpaceObjective) -> Any:
    """The core's object for task priority's null-space objective.

    ``_core.Posture`` for :class:`Posture` (every coordinate pulled) and :class:`JointCentering`
    (the limited ones), or a user's objective itself, which the core calls back.
    """
    if type(objective) not in (Posture, JointCentering):
        return objective
    assert isinstance(objective, Posture)
    bounded = objective.bounded if type(objective) is JointCentering else np.ones(objective.q_ref.size, dtype=bool)
    return _core.Posture(float(objective.gain), np.asarray(objective.q_ref, dtype=float), [bool(b) for b in bounded])


def core_law_inverse(inverse: GeneralizedInverse) -> Any:
    """The core's ``_core.Inverse``: J# of eq. (9) as the law applies it.

    Its primary inverse (:func:`core_inverse`); a :class:`StackInverse`'s row weights and levels
    around it; a :class:`TaskPriority`'s objective (:func:`core_objective`).
    """
    objective = None
    if type(inverse) is TaskPriority:
        objective = core_objective(inverse.objective)
        inverse = inverse.primary
    stack: dict[str, Any] = {}
    if type(inverse) is StackInverse:  # a stack's weights and levels around its first level's inverse
        if inverse.row_scale is not None:
            stack["row_scale"] = np.asarray(inverse.row_scale, dtype=float)
        stack.update(level_sizes=[int(size) for size in inverse.level_sizes],
                     level_threshold=float(inverse.lower.threshold), level_max_damping=float(inverse.lower.max_damping))
        inverse = inverse.primary
    user_apply_at = is_external_inverse(inverse) and type(inverse).apply_at is not GeneralizedInverse.apply_at
    return _core.Inverse(core_inverse(inverse), objective, **stack, user_apply_at=user_apply_at)
