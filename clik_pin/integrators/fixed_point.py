"""Algorithm 1, steps 2-4: the paper's fixed-point iteration for the implicit step (its configuration)."""

from __future__ import annotations

from clik_pin.integrators.base import ImplicitSolver
from clik_pin.integrators.iteration import IterationRule


class FixedPoint(ImplicitSolver):
    """Algorithm 1 as written: repeat eq. (14) and eq. (15) from the guess of step 1.

    Each iteration evaluates Δθ̃[k+1] = J#(θ̃[k+1])·t(θ̃[k+1], k+1) (eq. 14) and updates
    θ̃[k+1] = θ[k] ⊕ T_s ψ(Δθ[k], Δθ̃[k+1]) (eq. 15). It stops after the rule's count, or
    when the alteration ‖θ̃⁽ᵐ⁾ ⊖ θ̃⁽ᵐ⁻¹⁾‖∞ is at most the rule's tolerance (step 4).
    The map is a contraction, and the iteration converges, when the bound of Theorem 1
    (eq. 17) holds; its factor is about T_s·ϑ·α (eq. 32). The iteration itself is the core's
    (``fixed_point`` in ``src/clik_core/solvers.hpp``) and the reference's
    (:func:`clik_pin.reference.integrator.fixed_point`).

    Args:
        rule: The iteration rule; M = ⌊5(1+α)⌋ (eq. 52) by default.
    """

    name = "fixed-point"

    def __init__(self, rule: IterationRule | str | int = "paper") -> None:
        self.rule = IterationRule.parse(rule)

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"solver": self.name, "iterations": self.rule.label}
