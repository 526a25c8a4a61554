"""The CLIK law's description, eqs. (8)-(9): its task, desired path, gain α and inverse J#, checked once.

What a run's and a controller's compiled solver is built from (:mod:`clik_pin.backend`), and what
the plain law of the reference computes with (:class:`clik_pin.reference.law.ClikLaw` is built on one). It
holds no numerics and no ``pin.Data``, so building one per gain of a study costs only its checks.
"""

from __future__ import annotations

from dataclasses import dataclass

from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import GeneralizedInverse, MinimumNorm
from clik_pin.paths import DesiredPath
from clik_pin.tasks.base import Task
from clik_pin.tasks.stack import TaskStack
from clik_pin.validation import non_negative

#: The way out when the exact law derivative (Newton's solver) is not available for a task.
NO_EXACT_DERIVATIVE = "Newton's exact derivative is not available for it: use the quasi-newton or fixed-point solver"


@dataclass(frozen=True)
class LawSpec:
    """t(θ, k) = Δx_d[k] + α (x_d[k] ⊖ f(θ)) and Δθ = J#(θ) t(θ, k), described (build with :meth:`make`).

    Attributes:
        task: The task (f and J).
        path: Desired path: ``path.x_d`` of width ``task.value_size``, ``path.dx_d`` of ``task.dim``.
        alpha: Feedback gain α ≥ 0 [1/s].
        inverse: The law's J#: the one given, combined with a stack's weights and levels
            (:meth:`~clik_pin.tasks.TaskStack.combine`).
    """

    task: Task
    path: DesiredPath
    alpha: float
    inverse: GeneralizedInverse

    @classmethod
    def make(cls, task: Task, path: DesiredPath, alpha: float, inverse: GeneralizedInverse | None = None) -> LawSpec:
        """The checked description; ``inverse`` is :class:`~clik_pin.inverse.MinimumNorm` by default.

        Raises:
            InvalidArgument: For a path of the wrong widths, a quaternion of the path that is not a
                rotation's, or α < 0.
        """
        if path.x_d.shape[1] != task.value_size or path.dx_d.shape[1] != task.dim:
            raise InvalidArgument(
                f"the {task.kind} task needs x_d of width {task.value_size} and dx_d of width {task.dim}, "
                f"got {path.x_d.shape[1]} and {path.dx_d.shape[1]}"
            )
        task.check_values(path.x_d, "x_d")  # a pose's quaternions must be rotations'
        law_inverse = inverse if inverse is not None else MinimumNorm()
        if isinstance(task, TaskStack):  # a stack's weights and levels are its inverse's (tasks/stack.py)
            law_inverse = task.combine(law_inverse)
        return cls(task, path, non_negative(alpha, "alpha", " [1/s]"), law_inverse)

    def at_gain(self, alpha: float) -> LawSpec:
        """The same law at gain ``alpha`` [1/s].

        Raises:
            InvalidArgument: If α < 0.
        """
        return LawSpec(self.task, self.path, non_negative(alpha, "alpha", " [1/s]"), self.inverse)
