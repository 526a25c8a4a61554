"""Algorithm 1, steps 2-4: the paper's fixed-point iteration for the implicit step."""

from __future__ import annotations

import math

import numpy as np

from clik_pin.integrators.base import ImplicitProblem, ImplicitSolver, StepRecord
from clik_pin.integrators.iteration import CONVERGED_ALTERATION, IterationRule

#: Alterations below this are at round-off level and give no contraction estimate.
ROUND_OFF_ALTERATION = 1e-13  # [rad]


class FixedPoint(ImplicitSolver):
    """Algorithm 1 as written: repeat eq. (14) and eq. (15) from the guess of step 1.

    Each iteration evaluates Δθ̃[k+1] = J#(θ̃[k+1])·t(θ̃[k+1], k+1) (eq. 14) and updates
    θ̃[k+1] = θ[k] ⊕ T_s ψ(Δθ[k], Δθ̃[k+1]) (eq. 15). It stops after the rule's count, or
    when the alteration ‖θ̃⁽ᵐ⁾ ⊖ θ̃⁽ᵐ⁻¹⁾‖∞ is at most the rule's tolerance (step 4).
    The map is a contraction, and the iteration converges, when the bound of Theorem 1
    (eq. 17) holds; its factor is about T_s·ϑ·α (eq. 32).

    Args:
        rule: The iteration rule; M = ⌊5(1+α)⌋ (eq. 52) by default.
    """

    name = "fixed-point"

    def __init__(self, rule: IterationRule | str | int = "paper") -> None:
        self.rule = IterationRule.parse(rule)

    def solve(self, problem: ImplicitProblem) -> StepRecord:
        """Iterate eqs. (14)-(15) from ``problem.q_guess`` (Algorithm 1, steps 2-4).

        Args:
            problem: The implicit equation of the step; θ̃[k+1] starts at ``problem.q_guess``,
                shape (nq,).

        Returns:
            θ[k+1] = the last θ̃[k+1], shape (nq,), with the iteration count, the last alteration
            ‖θ̃⁽ᵐ⁾ ⊖ θ̃⁽ᵐ⁻¹⁾‖∞ [rad], the ratio of the last two (an estimate of q in eq. 18), whether
            it converged and the kinematics passes used.

        Raises:
            SingularJacobian: If J(θ̃[k+1]) is singular at an iterate (from eq. 14).
            InvalidArgument: If the paper's rule (eq. 52) at the law's α is too large.
        """
        max_iterations, tol = self.rule.budget(problem.law.alpha)
        law, space = problem.law, problem.space
        q_tilde = problem.q_guess  # θ̃[k+1] of step 1 (eqs. 12-13 into 11)
        evaluations = problem.evaluations
        alteration = previous = ratio = math.nan
        converged = False
        iterations = 0
        for _ in range(max_iterations):
            iterations += 1
            dq_next = law.velocity(law.evaluate(q_tilde), problem.k + 1)  # eq. (14)
            evaluations += 1
            q_new = problem.update(dq_next)  # eq. (15)
            change = space.difference(q_tilde, q_new)
            alteration = float(np.max(np.abs(change))) if change.size else 0.0  # ‖·‖∞, NaN kept (step 4)
            if previous > ROUND_OFF_ALTERATION and alteration > ROUND_OFF_ALTERATION:
                ratio = alteration / previous  # estimates the contraction factor q of eq. (18)
            previous = alteration
            q_tilde = q_new
            if not math.isfinite(alteration):
                break
            if tol is not None and alteration <= tol:  # step 4
                converged = True
                break
        else:
            converged = tol is None and alteration <= CONVERGED_ALTERATION
        return StepRecord(
            q=q_tilde,
            iterations=iterations,
            alteration=alteration,
            ratio=ratio,
            converged=bool(converged),
            evaluations=evaluations,
            residual=alteration,
        )

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"solver": self.name, "iterations": self.rule.label}
