"""Newton and quasi-Newton solves of the implicit step (beyond the paper's Algorithm 1): their configurations.

The implicit step of every ϑ-method (eqs. 10-11, 43) is the root θ[k+1] = z of
R(z) = (z ⊖ θ[k]) − T_s((1−ϑ)Δθ[k] + ϑ Δθ(z, k+1)). Algorithm 1's fixed-point iteration on it is a
contraction only while T_s·ϑ·‖∂Δθ/∂θ‖ < 1 (eqs. 17, 32); Newton's method on R is not limited by α.
:class:`Newton` uses the full law derivative (eq. 26), :class:`QuasiNewton` drops its Hessian term.
Their stopping rule, backtracking, initial guess and residual space are described, and written
plainly, in :mod:`clik_pin.reference.integrator`; the core runs the same iteration
(``newton`` in ``src/clik_core/solvers.hpp``).
"""

from __future__ import annotations

from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.integrators.iteration import IterationRule

#: Step tolerance when the rule gives none (``"paper"`` or a fixed count): ‖δ‖∞ [rad].
DEFAULT_TOL = 1e-12  # [rad]
#: Iteration cap when the rule gives none (``"paper"``).
DEFAULT_NEWTON_CAP = 50

GUESSES = ("current", "predictor")
RESIDUALS = ("joint", "task")


def newton_budget(rule: IterationRule) -> tuple[int, float]:
    """``(cap, tol)`` of a Newton-type solve from an iteration rule.

    ``tol:X,cap:C`` gives (C, X); a fixed count M gives (M, 1e-12); ``"paper"`` (eq. 52, which
    is Algorithm 1's own budget) gives (:data:`DEFAULT_NEWTON_CAP`, 1e-12).
    """
    if rule.tol is not None:
        return rule.cap, rule.tol
    if rule.count is not None:
        return rule.count, DEFAULT_TOL
    return DEFAULT_NEWTON_CAP, DEFAULT_TOL


class _NewtonBase(ImplicitSolver):
    """A damped Newton iteration on R(z) = 0 over the configuration space (see the module)."""

    exact: bool

    def __init__(
        self,
        rule: IterationRule | str | int = "paper",
        *,
        guess: str = "current",
        residual: str = "joint",
    ) -> None:
        if guess not in GUESSES:
            raise InvalidArgument(f"unknown initial guess {guess!r}; use one of {', '.join(GUESSES)}")
        if residual not in RESIDUALS:
            raise InvalidArgument(f"unknown residual space {residual!r}; use one of {', '.join(RESIDUALS)}")
        self.rule = IterationRule.parse(rule)
        self.cap, self.tol = newton_budget(self.rule)
        self.guess = guess
        self.residual_space = residual

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {
            "solver": self.name,
            "iterations": f"tol:{self.tol:g},cap:{self.cap}",
            "guess": self.guess,
            "residual_space": self.residual_space,
        }


class Newton(_NewtonBase):
    """Newton's method on the implicit step with the full derivative of eq. (26).

    Each iteration costs one kinematic-Hessian pass (∂J/∂θ_i) and one kinematics pass per
    trial point. See :mod:`clik_pin.reference.integrator` for the stopping rule, backtracking, initial guess
    and residual space.

    Args:
        rule: Iteration rule; ``tol:X,cap:C`` sets the step tolerance [rad] and cap, a count M
            is the cap with tol 1e-12, ``"paper"`` means cap 50, tol 1e-12.
        guess: ``"current"`` (θ[k], default) or ``"predictor"`` (Algorithm 1's step 1).
        residual: ``"joint"`` (default) or ``"task"`` (square J only).
    """

    name = "newton"
    exact = True


class QuasiNewton(_NewtonBase):
    """Quasi-Newton: eq. (26) without its Hessian term, ∂Δθ/∂θ ≈ -αJ#J (a relaxed fixed point).

    One kinematics pass per iteration, no Hessians. Args as :class:`Newton`; ``residual`` must
    be ``"joint"`` (the task-space variant needs ∂J).
    """

    name = "quasi-newton"
    exact = False

    def __init__(
        self, rule: IterationRule | str | int = "paper", *, guess: str = "current", residual: str = "joint"
    ) -> None:
        if residual != "joint":
            raise InvalidArgument(
                "the quasi-newton solver works on the joint-space residual only; use residual='joint'"
            )
        super().__init__(rule, guess=guess, residual=residual)
