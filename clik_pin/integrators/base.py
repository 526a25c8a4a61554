"""The shared integrator: the update law (11) and Algorithm 1's first step, for every method.

An integrator sees only a velocity law (``evaluate(q)`` and ``velocity(kinematics, k)``, see
:class:`clik_pin.reference.law.ClikLaw`), the sample period ``dt`` and a configuration space (⊕, ⊖);
never Pinocchio directly. Analytic laws on :class:`~clik_pin.integrators.space.VectorSpace`
plug in for tests.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators.methods import Method
from clik_pin.integrators.space import ConfigurationSpace
from clik_pin.validation import positive


class VelocityLaw(Protocol):
    """What integrators and implicit solvers read of a CLIK law (see :class:`clik_pin.reference.law.ClikLaw`).

    Attributes:
        alpha: Feedback gain α ≥ 0 [1/s]: the one place it is declared (Algorithm 1's iteration
            budget, eq. 52, and the quasi-Newton relaxation read it here).
    """

    alpha: float

    def evaluate(self, q: NDArray[np.float64]) -> Any:
        """Kinematics at ``q`` (one pass), handed back to :meth:`velocity`."""
        ...

    def velocity(self, kinematics: Any, k: int) -> NDArray[np.float64]:
        """Δθ = J#(θ)·t(θ, k), shape (nv,)."""
        ...

    def jacobian_derivatives(self, kinematics: Any) -> NDArray[np.float64]:
        """∂J/∂θ_i at the kinematics' configuration, shape (nv, dim, nv) (Newton only)."""
        ...

    def velocity_jacobian(
        self,
        kinematics: Any,
        dtheta: NDArray[np.float64],
        k: int,
        *,
        exact: bool = True,
        jacobian_derivatives: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """∂Δθ/∂θ at the kinematics' configuration and step ``k``, shape (nv, nv) (Newton only)."""
        ...


class StepRecord(NamedTuple):
    """What one step θ[k] → θ[k+1] did.

    Attributes:
        q: θ[k+1], shape (nq,).
        iterations: Iterations of the implicit solver (0 for explicit methods).
        alteration: Last alteration ‖θ̃⁽ᵐ⁾ − θ̃⁽ᵐ⁻¹⁾‖∞ of the iterate [rad]; NaN if none.
        ratio: Last ratio of successive alterations, an estimate of the contraction
            factor q of eq. (18); NaN with fewer than two iterations or at round-off level.
        converged: Whether the implicit iteration converged (``True`` for explicit methods).
        evaluations: Kinematics passes (Jacobian evaluations) used by the step.
        residual: Final residual of the implicit equation, ∞-norm [rad]; NaN if not computed.
    """

    q: NDArray[np.float64]
    iterations: int = 0
    alteration: float = math.nan
    ratio: float = math.nan
    converged: bool = True
    evaluations: int = 1
    residual: float = math.nan


@dataclass
class ImplicitProblem:
    """The implicit equation of one step, for an :class:`ImplicitSolver`.

    Find θ[k+1] with θ[k+1] = θ[k] ⊕ T_s((1−ϑ)Δθ[k] + ϑ·Δθ(θ[k+1], k+1)), eqs. (10)-(11).

    Attributes:
        law: The velocity law.
        space: The configuration space.
        dt: T_s [s].
        weight: ϑ.
        k: Step index of θ[k].
        q_k: θ[k], shape (nq,).
        dq_k: Δθ[k] of eq. (12), shape (nv,).
        q_guess: θ̃[k+1] from Algorithm 1 step 1 (eqs. 12-13 into 11), shape (nq,).
        evaluations: Kinematics passes used so far by the step.
    """

    law: VelocityLaw
    space: ConfigurationSpace
    dt: float
    weight: float
    k: int
    q_k: NDArray[np.float64]
    dq_k: NDArray[np.float64]
    q_guess: NDArray[np.float64]
    evaluations: int

    @property
    def explicit_part(self) -> NDArray[np.float64]:
        """(1−ϑ)Δθ[k], the explicit part of ψ in eq. (44), shape (nv,) [rad/s]."""
        return (1.0 - self.weight) * self.dq_k

    def update(self, dq_next: NDArray[np.float64]) -> NDArray[np.float64]:
        """The update law (11)/(43) with ψ of eq. (44): θ[k] ⊕ T_s((1−ϑ)Δθ[k] + ϑΔθ[k+1]), shape (nq,).

        Eq. (15) when ``dq_next`` is Δθ̃[k+1] of eq. (14). Unlike :func:`update_law`, ϑΔθ[k+1]
        enters even when ϑ = 0 (a non-finite Δθ̃[k+1] then shows in θ̃[k+1]), as in the core.

        Args:
            dq_next: Δθ[k+1], shape (nv,) [rad/s].
        """
        return self.space.integrate(self.q_k, self.dt * (self.explicit_part + self.weight * dq_next))


def update_law(
    space: ConfigurationSpace,
    q_k: NDArray[np.float64],
    dt: float,
    weight: float,
    dq_k: NDArray[np.float64],
    dq_next: NDArray[np.float64] | None,
) -> NDArray[np.float64]:
    """Implements eq. (11) with ψ of eq. (44): θ[k] ⊕ T_s((1−ϑ)Δθ[k] + ϑΔθ[k+1]), shape (nq,).

    With ϑ = 0 (explicit Euler, eq. 5) Δθ[k+1] is not used. ⊕ is the configuration space's
    (``pin.integrate``), which is eq. (11)'s + on ℝⁿ.

    Args:
        space: Configuration space (⊕).
        q_k: θ[k], shape (nq,).
        dt: T_s [s].
        weight: ϑ ∈ [0, 1].
        dq_k: Δθ[k], shape (nv,).
        dq_next: Δθ[k+1], shape (nv,); unused (may be ``None``) when ϑ = 0.
    """
    if weight == 0.0 or dq_next is None:
        return space.integrate(q_k, dt * dq_k)
    return space.integrate(q_k, dt * ((1.0 - weight) * dq_k + weight * dq_next))


class ImplicitSolver(ABC):
    """Solves the implicit equation of one step (Algorithm 1, or a Newton method)."""

    name: str

    @abstractmethod
    def solve(self, problem: ImplicitProblem) -> StepRecord:
        """θ[k+1] and the record of how it was found."""

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"solver": self.name}


class Integrator:
    """One integration method applied to a velocity law.

    :meth:`step` is Algorithm 1's step 1 for every method: Δθ[k] from eq. (12) and, for
    ϑ > 0, the first guess Δθ[k+1] from eq. (13) (both at θ[k], one kinematics pass),
    put into the update law (11). Explicit methods stop there (EE, ET); implicit methods
    hand the guess to their :class:`ImplicitSolver` (Algorithm 1 steps 2-4, or Newton).

    Args:
        method: The method (weight ϑ, implicit or not).
        law: The velocity law.
        space: The configuration space.
        dt: Sample period T_s > 0 [s].
        solver: The implicit solver; required for implicit methods.
    """

    def __init__(
        self,
        method: Method,
        law: VelocityLaw,
        space: ConfigurationSpace,
        dt: float,
        solver: ImplicitSolver | None = None,
    ) -> None:
        if method.implicit and solver is None:
            raise InvalidArgument(f"implicit method {method.label!r} needs an implicit solver (e.g. FixedPoint())")
        self.method = method
        self.law = law
        self.space = space
        self.dt = positive(dt, "dt", " [s]")
        self.solver = solver

    def step(self, q_k: NDArray[np.float64], k: int, kinematics: Any = None) -> StepRecord:
        """θ[k+1] from θ[k].

        Args:
            q_k: θ[k], shape (nq,).
            k: Step index; the law is evaluated at k and k+1.
            kinematics: The law's kinematics at ``q_k`` (``law.evaluate(q_k)``) when the caller
                already has them (a run records x[k] from the same pass); evaluated here otherwise.

        Raises:
            SingularJacobian: If the task Jacobian is singular where the law is evaluated.
        """
        weight = self.method.weight
        kinematics_k = self.law.evaluate(q_k) if kinematics is None else kinematics
        dq_k = self.law.velocity(kinematics_k, k)  # eq. (12)
        if weight == 0.0 and not self.method.implicit:
            return StepRecord(q=update_law(self.space, q_k, self.dt, 0.0, dq_k, None))
        dq_guess = self.law.velocity(kinematics_k, k + 1) if weight > 0.0 else None  # eq. (13), at θ[k]
        q_guess = update_law(self.space, q_k, self.dt, weight, dq_k, dq_guess)  # eq. (11)
        if not self.method.implicit:
            return StepRecord(q=q_guess)
        assert self.solver is not None  # checked in __init__
        problem = ImplicitProblem(
            law=self.law,
            space=self.space,
            dt=self.dt,
            weight=weight,
            k=k,
            q_k=q_k,
            dq_k=dq_k,
            q_guess=q_guess,
            evaluations=1,
        )
        return self.solver.solve(problem)
