"""The CLIK velocity law, eqs. (8)-(9): Δθ = J#(θ)·(Δx_d[k] + α·(x_d[k] ⊖ f(θ)))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.inverse import GeneralizedInverse, MinimumNorm
from clik_pin.paths import DesiredPath
from clik_pin.tasks.base import Task
from clik_pin.validation import non_negative


@dataclass(frozen=True)
class Kinematics:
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
    """The CLIK law of a task along a desired path.

    Implements eqs. (8)-(9):

    .. math::
        t(θ, k) = Δx_d[k] + α (x_d[k] ⊖ f(θ)), \\qquad Δθ = J^\\#(θ)\\, t(θ, k).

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
    """

    def __init__(
        self,
        task: Task,
        path: DesiredPath,
        alpha: float,
        inverse: GeneralizedInverse | None = None,
        data: pin.Data | None = None,
    ) -> None:
        if path.x_d.shape[1] != task.value_size or path.dx_d.shape[1] != task.dim:
            raise InvalidArgument(
                f"the {task.kind} task needs x_d of width {task.value_size} and dx_d of width {task.dim}, "
                f"got {path.x_d.shape[1]} and {path.dx_d.shape[1]}"
            )
        self.task = task
        self.path = path
        self.alpha = non_negative(alpha, "alpha", " [1/s]")
        self.inverse = inverse if inverse is not None else MinimumNorm()
        self.data = data if data is not None else task.model.createData()
        self.evaluations = 0

    @property
    def n_steps(self) -> int:
        """N of the path."""
        return self.path.n_steps

    def evaluate(self, q: NDArray[np.float64]) -> Kinematics:
        """One kinematics pass at ``q``: f(q) and J(q)."""
        self.evaluations += 1
        x, jacobian = self.task.kinematics(self.data, q)
        return Kinematics(q=q, x=x, jacobian=jacobian)

    def task_vector(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """t(θ, k) of eq. (8), shape (dim,)."""
        error = self.task.error(self.path.x_d[k], kinematics.x)
        return self.path.dx_d[k] + self.alpha * error

    def velocity(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """Δθ = J#(θ)·t(θ, k) of eq. (9), shape (nv,) [rad/s for revolute joints].

        Raises:
            SingularJacobian: If J(θ) is singular; the error names step ``k``.
        """
        try:
            return self.inverse.apply_at(kinematics.jacobian, self.task_vector(kinematics, k), kinematics.q)
        except SingularJacobian as error:
            raise SingularJacobian(k, error.measure) from None
