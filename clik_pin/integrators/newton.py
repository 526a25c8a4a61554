r"""Newton and quasi-Newton solves of the implicit step (beyond the paper's Algorithm 1).

The implicit step of every ϑ-method (eqs. 10-11, 43) is the root θ[k+1] = z of

.. math::
    R(z) = (z ⊖ θ[k]) - T_s\big((1-ϑ)Δθ[k] + ϑ\, Δθ(z, k+1)\big) \in ℝ^{n_v},

with Δθ(z, k+1) = J#(z)·t(z, k+1) (eq. 14). Algorithm 1 iterates z ← θ[k] ⊕ T_sψ, a
contraction only while T_s·ϑ·‖∂Δθ/∂θ‖ < 1 (eqs. 17, 32), i.e. roughly α < 1/(T_sϑ). The
equation itself is well posed for every α; Newton's method on R is not limited by α.

Both solvers iterate on the configuration space: an iterate moves as z ← z ⊕ λδ with a tangent
step δ ∈ ℝ^{n_v}, and R is measured with ⊖, so nq ≠ nv models (continuous joints, free
flyers) work. With dR/dδ = D_⊖ - T_sϑ ∂Δθ/∂θ (D_⊖ = ∂(z ⊖ θ[k])/∂z, from
``pin.dDifference`` on a :class:`~clik_pin.integrators.space.PinocchioSpace`, the identity on
a vector space):

- :class:`Newton` uses the full law derivative, eq. (26) generalised to wide J and to each task's
  own error Jacobian (:meth:`clik_pin.reference.law.ClikLaw.velocity_jacobian`), with ∂J/∂θ_i from
  Pinocchio's kinematic Hessian. Converges quadratically.
- :class:`QuasiNewton` drops eq. (26)'s Hessian term, ∂Δθ/∂θ ≈ -αP (P = J#J, = I for square
  J), so dR/dδ ≈ I + T_sϑα·P (taking D_⊖ ≈ I), inverted in closed form. This is a
  fixed-point iteration relaxed by 1/(1 + T_sϑα) in the row space of J; its contraction factor
  is about T_sϑ‖J#(∂J)Δθ‖/(1 + T_sϑα), which does not grow with α (the issue's
  "∂Δθ/∂θ ≈ -αI"; using P instead of I keeps the null-space directions of a redundant arm,
  whose true derivative is 0, from being relaxed to a standstill). No Hessian passes.

Design choices (measured with ``scripts/bench_newton.py``; numbers in ``docs/newton.md``):

Stopping.
    A solve stops when the proposed step ‖λδ‖∞ ≤ tol (default 1e-12 [rad]) and then takes that
    last step without evaluating the law again; it reports ``converged=False`` when the
    iteration cap is reached, when backtracking fails to reduce the residual, when a
    residual is not finite, or when every trial point is singular. ``residual`` is ‖R‖∞ at the
    last iterate where the law was evaluated (the one before the final sub-tolerance step),
    ``alteration`` the last step ‖λδ‖∞ and ``ratio`` the ratio of the last two steps.

Backtracking.
    A step whose trial point has a larger residual (2-norm of R, or of the task-space
    residual) than the current iterate — or a singular Jacobian, or a non-finite value — is
    halved, up to :data:`MAX_HALVINGS` times; each trial costs one kinematics pass. Steps at or
    below the tolerance are not checked (the residual is then at round-off level and its
    "growth" is noise).

Initial guess.
    ``guess="current"`` (default) starts from θ[k]. Newton's first step from there is the
    linearly implicit (Rosenbrock) Euler step θ[k] ⊕ (I + T_sϑα)⁻¹T_s(...), whose gain is
    automatically clipped: it stays bounded for every α, so the iteration starts on the
    branch of inverse kinematics the arm is on. ``guess="predictor"`` starts from Algorithm 1's
    step-1 point (eq. 13 into 11), an explicit step with the full gain α that overshoots by
    about T_sϑα·e when the error e is not small; it is kept for measurement. Both cost one
    extra kinematics pass per step (the integrator's pass at θ[k] is not handed to solvers).

Residual space.
    ``residual="joint"`` (default) is R above. ``residual="task"`` multiplies through by J(z),
    R_t = J(z)·R(z) = J(z)((z ⊖ θ[k]) - T_s(1-ϑ)Δθ[k]) - T_sϑ t(z, k+1), whose derivative
    needs no derivative of J# (its Newton matrix is J·dR/dδ + [(∂_iJ) R]_i). It is defined
    only for a square J: for a redundant arm J·R = 0 loses the null-space rows of the implicit
    equation. At very large α the two behave alike on the paper scenario (see the note); the
    joint residual is the default because it works for every arm.

Evaluations.
    ``StepRecord.evaluations`` counts kinematics passes (each gives f and J) plus kinematic-
    Hessian passes (each also recomputes the joint Jacobians), one each, including the
    integrator's pass at θ[k].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.integrators.base import ImplicitProblem, ImplicitSolver, StepRecord
from clik_pin.integrators.iteration import IterationRule
from clik_pin.integrators.space import PinocchioSpace

#: Step tolerance when the rule gives none (``"paper"`` or a fixed count): ‖δ‖∞ [rad].
DEFAULT_TOL = 1e-12  # [rad]
#: Iteration cap when the rule gives none (``"paper"``).
DEFAULT_NEWTON_CAP = 50
#: Most halvings of one step while backtracking.
MAX_HALVINGS = 30
#: Steps below this give no contraction-ratio estimate (round-off level).
ROUND_OFF_STEP = 1e-13  # [rad]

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
    """Damped Newton iteration on R(z) = 0 over the configuration space (see the module)."""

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

    # -- the pieces of one iteration -------------------------------------------------------

    def _state(self, problem: ImplicitProblem, z: NDArray[np.float64]) -> dict[str, Any]:
        """Law and residual at ``z`` (one kinematics pass); raises SingularJacobian."""
        law = problem.law
        kinematics = law.evaluate(z)
        dq = law.velocity(kinematics, problem.k + 1)  # eq. (14)
        base = problem.space.difference(problem.q_k, z) - problem.dt * problem.explicit_part
        r = base - problem.dt * problem.weight * dq
        if self.residual_space == "task":
            merit_vector = kinematics.jacobian @ r
        else:
            merit_vector = r
        return {"z": z, "kin": kinematics, "dq": dq, "base": base, "r": r, "merit": float(np.linalg.norm(merit_vector))}

    def _difference_jacobian(self, problem: ImplicitProblem, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """D_⊖ = ∂(z ⊖ θ[k])/∂z along z ⊕ δ, shape (nv, nv)."""
        space = problem.space
        if isinstance(space, PinocchioSpace) and space.model.nq != space.model.nv:
            return np.asarray(pin.dDifference(space.model, problem.q_k, z, pin.ARG1))
        return np.eye(space.nv)

    def _step(self, problem: ImplicitProblem, state: dict[str, Any]) -> tuple[NDArray[np.float64], int]:
        """Newton step δ at ``state`` and the Hessian passes it used."""
        law, c = problem.law, problem.dt * problem.weight
        kinematics, dq, r = state["kin"], state["dq"], state["r"]
        nv = r.size
        if not self.exact:
            # dR/dδ ≈ I + cα P; its inverse is N + P/(1 + cα) (P, N = I - P projectors).
            if law.alpha <= 0:
                return -r, 0
            projector = -law.velocity_jacobian(kinematics, dq, problem.k + 1, exact=False) / law.alpha
            relax = 1.0 / (1.0 + c * law.alpha)
            return -(r - (1.0 - relax) * (projector @ r)), 0
        d_jacobian = law.jacobian_derivatives(kinematics)
        d_velocity = law.velocity_jacobian(kinematics, dq, problem.k + 1, jacobian_derivatives=d_jacobian)
        d_residual = self._difference_jacobian(problem, state["z"]) - c * d_velocity
        if self.residual_space == "joint":
            return -np.linalg.solve(d_residual, r), 1
        jacobian = kinematics.jacobian
        if jacobian.shape[0] != nv:
            raise InvalidArgument(
                f"the task-space residual needs a square task Jacobian, got {jacobian.shape}; use residual='joint'"
            )
        matrix = jacobian @ d_residual + np.einsum("imn,n->mi", d_jacobian, r)  # d(J R)/dδ
        return -np.linalg.solve(matrix, jacobian @ r), 1

    # -- the iteration ---------------------------------------------------------------------

    def solve(self, problem: ImplicitProblem) -> StepRecord:
        """Damped Newton iteration from the chosen initial guess (see the module docstring)."""
        space = problem.space
        evaluations = problem.evaluations
        z0 = problem.q_k if self.guess == "current" else problem.q_guess
        state = self._state(problem, z0)
        evaluations += 1
        converged = False
        iterations = 0
        step_norm = previous = ratio = math.nan
        z_final = z0
        while True:
            if not math.isfinite(state["merit"]):
                break
            if iterations >= self.cap:
                break
            iterations += 1
            try:
                delta, hessians = self._step(problem, state)
            except (np.linalg.LinAlgError, SingularJacobian):
                break
            evaluations += hessians
            norm = float(np.max(np.abs(delta))) if delta.size else 0.0
            if not math.isfinite(norm):
                break
            if norm <= self.tol:  # converged: take the last, sub-tolerance step unevaluated
                z_final = space.integrate(state["z"], delta)
                previous, step_norm = step_norm, norm
                converged = True
                break
            scale, trial = 1.0, None
            for _ in range(MAX_HALVINGS + 1):
                z_trial = space.integrate(state["z"], scale * delta)
                evaluations += 1
                try:
                    candidate = self._state(problem, z_trial)
                except SingularJacobian:
                    candidate = None
                if candidate is not None and candidate["merit"] <= state["merit"]:
                    trial = candidate
                    break
                scale *= 0.5
            if trial is None:  # backtracking failed: report, don't guess
                break
            previous, step_norm = step_norm, scale * norm
            state = trial
            z_final = state["z"]
        if previous > ROUND_OFF_STEP and step_norm > ROUND_OFF_STEP:
            ratio = step_norm / previous
        return StepRecord(
            q=z_final,
            iterations=iterations,
            alteration=step_norm,
            ratio=ratio,
            converged=bool(converged and np.all(np.isfinite(z_final))),
            evaluations=evaluations,
            residual=float(np.max(np.abs(state["r"]))) if state["r"].size else 0.0,
        )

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
    trial point. See the module docstring for the stopping rule, backtracking, initial guess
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
