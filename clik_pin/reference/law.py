"""The CLIK velocity law, eqs. (8)-(9): Δθ = J#(θ)·(Δx_d[k] + α·(x_d[k] ⊖ f(θ)))."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

import clik_pin.reference.inverse as plain_inverse
import clik_pin.reference.tasks as plain_tasks
from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.inverse import GeneralizedInverse, MinimumNorm, StackInverse
from clik_pin.law_spec import NO_EXACT_DERIVATIVE, LawSpec
from clik_pin.paths import DesiredPath
from clik_pin.reference.stack_derivative import prioritized_velocity_jacobian
from clik_pin.tasks.base import Task


class Kinematics(NamedTuple):
    """The kinematic quantities at one configuration, evaluated once and reused.

    Attributes:
        q: Configuration, shape (nq,).
        x: Task value f(q), shape (value_size,).
        jacobian: Task Jacobian J(q), shape (dim, nv).
    """

    q: NDArray[np.float64]
    x: NDArray[np.float64]
    jacobian: NDArray[np.float64]


class ClikLaw:
    r"""The CLIK law of a task along a desired path.

    Implements eqs. (8)-(9):

    .. math::
        t(θ, k) = Δx_d[k] + α (x_d[k] ⊖ f(θ)), \qquad Δθ = J^\#(θ)\, t(θ, k).

    The law is split in two calls so that a step can reuse one kinematics pass for several
    task vectors (Algorithm 1, step 1 evaluates eq. 12 and eq. 13 both at θ[k]):
    :meth:`evaluate` computes f(θ) and J(θ); :meth:`velocity` combines them with step k.

    Args:
        task: The task (f and J).
        path: Desired path, with ``path.x_d`` of width ``task.value_size`` and
            ``path.dx_d`` of width ``task.dim``.
        alpha: Feedback gain α ≥ 0, [1/s].
        inverse: Generalized inverse; :class:`~clik_pin.inverse.MinimumNorm` by default.
        data: A ``pin.Data`` of the task's model to work in; a new one by default.

    Attributes:
        evaluations: Number of kinematics passes (each gives one Jacobian) so far.
        derivative_evaluations: Number of kinematic-Hessian passes (∂J/∂θ_i) so far, made by
            :meth:`jacobian_derivatives` for the Newton solver.
    """

    def __init__(
        self,
        task: Task,
        path: DesiredPath,
        alpha: float,
        inverse: GeneralizedInverse | None = None,
        data: pin.Data | None = None,
    ) -> None:
        spec = LawSpec.make(task, path, alpha, inverse)  # the checks, and a stack's inverse combined
        self.task = spec.task
        self.path = spec.path
        self.alpha = spec.alpha
        self.inverse = spec.inverse
        self.data = data if data is not None else task.model.createData()
        self.evaluations = 0
        self.derivative_evaluations = 0

    @property
    def spec(self) -> LawSpec:
        """The description of this law (its task, path, α and inverse), what the core is built from."""
        return LawSpec(self.task, self.path, self.alpha, self.inverse)

    @classmethod
    def of(cls, spec: LawSpec, data: pin.Data | None = None) -> ClikLaw:
        """The plain law of a :class:`~clik_pin.law_spec.LawSpec` (its inverse combined already)."""
        return cls(spec.task, spec.path, spec.alpha, inverse=spec.inverse, data=data)

    @property
    def n_steps(self) -> int:
        """N of the path."""
        return self.path.n_steps

    def evaluate(self, q: NDArray[np.float64]) -> Kinematics:
        """One kinematics pass at ``q``: f(q) and J(q)."""
        self.evaluations += 1
        x, jacobian = plain_tasks.kinematics(self.task, self.data, q)
        return Kinematics(q=q, x=x, jacobian=jacobian)

    def task_vector(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """t(θ, k) of eq. (8), shape (dim,)."""
        error = plain_tasks.error(self.task, self.path.x_d[k], kinematics.x)
        return self.path.dx_d[k] + self.alpha * error

    def velocity(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """Δθ = J#(θ)·t(θ, k) of eq. (9), shape (nv,) [rad/s for revolute joints].

        Raises:
            SingularJacobian: If J(θ) is singular; the error names step ``k``.
        """
        try:
            task_vector = self.task_vector(kinematics, k)
            return plain_inverse.apply_at(self.inverse, kinematics.jacobian, task_vector, kinematics.q)
        except SingularJacobian as error:
            raise SingularJacobian(k, error.measure) from None

    def jacobian_derivatives(self, kinematics: Kinematics) -> NDArray[np.float64]:
        """∂J/∂θ_i at ``kinematics.q`` for every tangent direction i, shape (nv, dim, nv).

        One kinematic-Hessian pass (counted in :attr:`derivative_evaluations`), from
        :meth:`clik_pin.tasks.Task.jacobian_derivatives`; ``[i]`` is ∂J/∂θ_i, the derivative
        along q ⊕ ε e_i.

        Raises:
            InvalidArgument: If the task does not provide them (the message names the solvers
                that do without).
        """
        self.derivative_evaluations += 1
        try:
            return plain_tasks.jacobian_derivatives(self.task, self.data, kinematics.q)
        except NotImplementedError as error:
            raise InvalidArgument(f"{error}; {NO_EXACT_DERIVATIVE}") from None

    def exact_error_jacobian(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """E = ∂e/∂θ at ``kinematics.q`` and step ``k``, shape (dim, nv), for an exact law derivative.

        Raises:
            InvalidArgument: With an inverse other than the minimum-norm one, or for a task without
                an exact error Jacobian (a mask on a pose or orientation task); the message names
                the way out.
        """
        inverse = self.inverse
        if isinstance(inverse, StackInverse):
            inverse = inverse.primary  # every level of a stack differentiates (clik_pin.reference.stack_derivative)
        if not isinstance(inverse, MinimumNorm):
            raise InvalidArgument(
                f"the exact law derivative needs the minimum-norm inverse, not {inverse.name!r}; "
                "use the quasi-newton solver or the minimum-norm inverse"
            )
        try:
            return plain_tasks.error_jacobian(self.task, self.path.x_d[k], kinematics.x, kinematics.jacobian)
        except NotImplementedError as error:
            raise InvalidArgument(f"{error}; {NO_EXACT_DERIVATIVE}") from None

    def velocity_jacobian(
        self,
        kinematics: Kinematics,
        dtheta: NDArray[np.float64],
        k: int,
        *,
        exact: bool = True,
        jacobian_derivatives: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        r"""∂Δθ/∂θ of the law at ``kinematics.q`` and step ``k``, shape (nv, nv): eq. (26), generalised.

        With Δθ = J#(θ)·t(θ, k) and t = Δx_d[k] + α·e(θ), e(θ) = x_d[k] ⊖ f(θ) (eq. 8), column i is

        .. math::
            ∂_{θ_i} Δθ = (∂_{θ_i} J^\#)\, t + α J^\# E_{·,i}, \qquad E = ∂e/∂θ,

        where E is the task's own error Jacobian (:meth:`clik_pin.tasks.Task.error_jacobian`):
        −J for vector tasks, which gives eq. (23)'s −α J#J e_i, and −Jlog₃/Jlog₆-weighted J for
        the orientation and pose tasks. For a square J, ∂_i J# t = −J#(∂_i J)Δθ, so that

        .. math::
            ∂_{θ_i} Δθ = -J^\# (∂_{θ_i} J) Δθ + α J^\# E_{·,i}

        (eq. 26 for a vector task). For a wide (redundant) J and the minimum-norm inverse
        J# = Jᵀ(JJᵀ)⁻¹, ∂_i J# = −J#(∂_i J)J# + N(∂_i J)ᵀ(JJᵀ)⁻¹ with N = I − J#J adds the
        null-space term N(∂_i J)ᵀ w, w = (JJᵀ)⁻¹t (Δθ = Jᵀw). A stack with priority levels
        differentiates through its levels' recursion, projectors included
        (:func:`clik_pin.reference.stack_derivative.prioritized_velocity_jacobian`). Derivatives are along the
        tangent space, θ ⊕ ε e_i, so they hold for nq ≠ nv models too.

        Args:
            kinematics: The kinematics at θ, from :meth:`evaluate`.
            dtheta: Δθ = J#(θ)·t(θ, k) at that θ, shape (nv,) (from :meth:`velocity`).
            k: The step of x_d[k] in the error.
            exact: ``False`` drops the Hessian terms and uses E ≈ −J, returning −α J#J (the
                quasi-Newton approximation, −α I for a square J); no Hessian pass is made then.
            jacobian_derivatives: ∂J/∂θ_i from :meth:`jacobian_derivatives`, if already
                computed at this θ; computed here otherwise (one Hessian pass).

        Raises:
            InvalidArgument: If the exact derivative is asked for with an inverse other than the
                minimum-norm one, or for a task without an exact error Jacobian (a mask on a
                pose or orientation task); the message names the way out.
            SingularJacobian: If J(θ)J(θ)ᵀ is singular.
        """
        jacobian = kinematics.jacobian
        rows, nv = jacobian.shape
        square = rows == nv
        if exact and isinstance(self.inverse, StackInverse) and self.inverse.prioritized:  # through the levels
            d_jacobian = self.jacobian_derivatives(kinematics) if jacobian_derivatives is None else jacobian_derivatives
            return prioritized_velocity_jacobian(
                self.inverse, jacobian, self.task_vector(kinematics, k), d_jacobian,
                self.alpha * self.exact_error_jacobian(kinematics, k),
            )
        try:
            projector = np.eye(nv) if square else plain_inverse.matrix(self.inverse, jacobian) @ jacobian
        except SingularJacobian as error:
            raise SingularJacobian(k, error.measure) from None
        if not exact:
            return -self.alpha * projector  # eq. (23) with E = −J: J#·∂t/∂θ_i = −α P e_i
        error_jacobian = self.exact_error_jacobian(kinematics, k)
        d_jacobian = self.jacobian_derivatives(kinematics) if jacobian_derivatives is None else jacobian_derivatives
        dtheta = np.asarray(dtheta, dtype=float)
        d_jacobian_dtheta = np.einsum("imn,n->mi", d_jacobian, dtheta)  # column i: (∂_i J) Δθ
        if square:
            return np.linalg.solve(jacobian, self.alpha * error_jacobian - d_jacobian_dtheta)  # eq. (25)-(26)
        # a weighted stack (StackInverse): J, E and ∂_iJ enter with their rows scaled by S = diag(√w)
        scale = self.inverse.row_scale if isinstance(self.inverse, StackInverse) else None
        rhs = d_jacobian_dtheta - self.alpha * error_jacobian
        if scale is not None:
            jacobian, rhs = scale[:, None] * jacobian, scale[:, None] * rhs
        gram = jacobian @ jacobian.T
        w = np.linalg.solve(gram, jacobian @ dtheta)  # Δθ = Jᵀ w, so w = (JJᵀ)⁻¹JΔθ
        pinv_term = jacobian.T @ np.linalg.solve(gram, rhs)
        if scale is not None:
            w = scale * w  # (S ∂_iJ)ᵀ w = (∂_iJ)ᵀ (S w)
        null_term = (np.eye(nv) - projector) @ np.einsum("imn,m->ni", d_jacobian, w)  # N(∂_i J)ᵀ w
        return null_term - pinv_term
