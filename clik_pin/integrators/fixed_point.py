"""Algorithm 1, steps 2-4: the paper's fixed-point iteration for the implicit step."""

from __future__ import annotations

import math

import numpy as np

from clik_pin.integrators.base import ImplicitProblem, ImplicitSolver, StepRecord
from clik_pin.integrators.iteration import CONVERGED_ALTERATION, IterationRule

#: Alterations below this are at round-off level and give no contraction estimate.
ROUND_OFF_ALTERATION = 1e-13  # [rad]


def max_abs(vector: np.ndarray) -> float:
    """‖v‖∞ = max |vᵢ| of a non-empty vector, NaN if any vᵢ is NaN: ``float(np.max(np.abs(v)))``.

    In Python floats, which is about twice as fast as numpy's reduction for the few
    coordinates of a robot. Python's ``max`` skips a NaN unless it comes first, so a
    non-finite sum (NaN or ±∞ present) triggers an explicit NaN check.
    """
    values = vector.tolist()
    largest = max(map(abs, values))
    if not math.isfinite(sum(values)) and any(value != value for value in values):
        return math.nan
    return float(largest)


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
        """Iterate eqs. (14)-(15) from ``problem.q_guess``."""
        max_iterations, tol = self.rule.budget(problem.law.alpha)
        k1 = problem.k + 1
        evaluate, velocity = problem.law.evaluate, problem.law.velocity
        update, difference = problem.update, problem.space.difference
        q_tilde = problem.q_guess
        evaluations = problem.evaluations
        alteration = previous = ratio = math.nan
        converged = False
        iterations = 0
        for _ in range(max_iterations):
            iterations += 1
            dq_next = velocity(evaluate(q_tilde), k1)  # eq. (14)
            evaluations += 1
            q_new = update(dq_next)  # eq. (15)
            alteration = max_abs(difference(q_tilde, q_new)) if q_new.size else 0.0
            if previous > ROUND_OFF_ALTERATION and alteration > ROUND_OFF_ALTERATION:
                ratio = alteration / previous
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
