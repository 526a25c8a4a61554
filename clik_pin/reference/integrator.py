r"""The integrator and the implicit solvers, plainly: the update law (11), Algorithm 1 and Newton.

The reference of ``src/clik_core/integrator.hpp``, ``solvers.hpp`` and ``implicit_solvers.hpp``.
:class:`Integrator` is Algorithm 1's step 1 for every method (eqs. 12-13 into the update law 11);
:func:`solve` hands an implicit step to the solver its configuration names
(:class:`clik_pin.integrators.FixedPoint`, :class:`~clik_pin.integrators.Newton`,
:class:`~clik_pin.integrators.QuasiNewton`: what to do, not how): :func:`fixed_point` is Algorithm 1's
steps 2-4 (eqs. 14-15), :func:`newton` the Newton and quasi-Newton solves of the implicit equation.

An integrator sees only a velocity law (:class:`VelocityLaw`, e.g.
:class:`clik_pin.reference.law.ClikLaw`), the sample period ``dt`` and a configuration space
(⊕, ⊖, :mod:`clik_pin.integrators.space`); never Pinocchio directly, so analytic laws on a
:class:`~clik_pin.integrators.space.VectorSpace` plug in for tests.

Newton on the implicit equation
-------------------------------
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

- Newton uses the full law derivative, eq. (26) generalised to wide J and to each task's own
  error Jacobian (:meth:`clik_pin.reference.law.ClikLaw.velocity_jacobian`), with ∂J/∂θ_i from
  Pinocchio's kinematic Hessian. Converges quadratically.
- Quasi-Newton drops eq. (26)'s Hessian term, ∂Δθ/∂θ ≈ -αP (P = J#J, = I for square J), so
  dR/dδ ≈ I + T_sϑα·P (taking D_⊖ ≈ I), inverted in closed form. This is a fixed-point
  iteration relaxed by 1/(1 + T_sϑα) in the row space of J; its contraction factor is about
  T_sϑ‖J#(∂J)Δθ‖/(1 + T_sϑα), which does not grow with α (using P instead of I keeps the
  null-space directions of a redundant arm, whose true derivative is 0, from being relaxed to a
  standstill). No Hessian passes.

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
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.integrators import FixedPoint, ImplicitSolver, Method, Newton, QuasiNewton, StepRecord
from clik_pin.integrators.iteration import CONVERGED_ALTERATION, IterationRule
from clik_pin.integrators.space import ConfigurationSpace, PinocchioSpace
from clik_pin.validation import positive

#: Alterations below this are at round-off level and give no contraction estimate
#: (``ROUND_OFF_ALTERATION`` of solvers.hpp; Newton's steps use the same floor).
ROUND_OFF_ALTERATION = 1e-13  # [rad]
#: Most halvings of one Newton step while backtracking.
MAX_HALVINGS = 30


class Stepping(Protocol):
    """Anything that steps θ[k] → θ[k+1] like :meth:`Integrator.step`."""

    def step(self, q_k: NDArray[np.float64], k: int, kinematics: Any = None) -> StepRecord:
        """θ[k+1] from θ[k] (``kinematics``: a pass at θ[k] already made, or ``None``)."""
        ...


class VelocityLaw(Protocol):
    """What the integrator and the implicit solvers read of a CLIK law (see :class:`clik_pin.reference.law.ClikLaw`).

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


@dataclass
class ImplicitProblem:
    """The implicit equation of one step, for :func:`solve`.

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


class Integrator:
    """One integration method applied to a velocity law.

    :meth:`step` is Algorithm 1's step 1 for every method: Δθ[k] from eq. (12) and, for
    ϑ > 0, the first guess Δθ[k+1] from eq. (13) (both at θ[k], one kinematics pass),
    put into the update law (11). Explicit methods stop there (EE, ET); implicit methods
    hand the guess to their solver (:func:`solve`: Algorithm 1 steps 2-4, or Newton).

    Args:
        method: The method (weight ϑ, implicit or not).
        law: The velocity law.
        space: The configuration space.
        dt: Sample period T_s > 0 [s].
        solver: The implicit solver's configuration; required for implicit methods.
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
        return solve(self.solver, problem)


def solve(solver: ImplicitSolver, problem: ImplicitProblem) -> StepRecord:
    """θ[k+1] of the implicit step, found as ``solver`` says, and the record of how it was found.

    Raises:
        SingularJacobian: From Algorithm 1 at a singular iterate (Newton backtracks instead).
        InvalidArgument: If the paper's rule (eq. 52) at the law's α is too large; for a
            solver this module does not know.
    """
    if isinstance(solver, FixedPoint):
        return fixed_point(solver.rule, problem)
    if isinstance(solver, Newton | QuasiNewton):
        return newton(solver, problem)
    raise InvalidArgument(f"the reference has no solve for a {type(solver).__name__}; use one of clik_pin.SOLVERS")


def fixed_point(rule: IterationRule, problem: ImplicitProblem) -> StepRecord:
    """Algorithm 1 as written, steps 2-4: repeat eq. (14) and eq. (15) from the guess of step 1.

    Each iteration evaluates Δθ̃[k+1] = J#(θ̃[k+1])·t(θ̃[k+1], k+1) (eq. 14) and updates
    θ̃[k+1] = θ[k] ⊕ T_s ψ(Δθ[k], Δθ̃[k+1]) (eq. 15). It stops after the rule's count, or
    when the alteration ‖θ̃⁽ᵐ⁾ ⊖ θ̃⁽ᵐ⁻¹⁾‖∞ is at most the rule's tolerance (step 4).
    The map is a contraction, and the iteration converges, when the bound of Theorem 1
    (eq. 17) holds; its factor is about T_s·ϑ·α (eq. 32).

    Args:
        rule: The iteration rule (M = ⌊5(1+α)⌋ of eq. 52 for the paper's).
        problem: The implicit equation of the step; θ̃[k+1] starts at ``problem.q_guess``.

    Returns:
        θ[k+1] = the last θ̃[k+1], shape (nq,), with the iteration count, the last alteration
        ‖θ̃⁽ᵐ⁾ ⊖ θ̃⁽ᵐ⁻¹⁾‖∞ [rad], the ratio of the last two (an estimate of q in eq. 18), whether
        it converged and the kinematics passes used.

    Raises:
        SingularJacobian: If J(θ̃[k+1]) is singular at an iterate (from eq. 14).
        InvalidArgument: If the paper's rule (eq. 52) at the law's α is too large.
    """
    max_iterations, tol = rule.budget(problem.law.alpha)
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


def newton(solver: Newton | QuasiNewton, problem: ImplicitProblem) -> StepRecord:
    """Damped Newton iteration on R(z) = 0 from the solver's initial guess (see the module docstring).

    ``solver.exact`` chooses Newton (eq. 26 whole) or quasi-Newton (without its Hessian term);
    ``solver.cap`` and ``solver.tol`` bound it, ``solver.guess`` and ``solver.residual_space``
    are the choices of the module docstring.
    """
    space = problem.space
    evaluations = problem.evaluations
    z0 = problem.q_k if solver.guess == "current" else problem.q_guess
    state = _newton_state(solver, problem, z0)
    evaluations += 1
    converged = False
    iterations = 0
    step_norm = previous = ratio = math.nan
    z_final = z0
    while True:
        if not math.isfinite(state["merit"]):
            break
        if iterations >= solver.cap:
            break
        iterations += 1
        try:
            delta, hessians = _newton_step(solver, problem, state)
        except (np.linalg.LinAlgError, SingularJacobian):
            break
        evaluations += hessians
        norm = float(np.max(np.abs(delta))) if delta.size else 0.0
        if not math.isfinite(norm):
            break
        if norm <= solver.tol:  # converged: take the last, sub-tolerance step unevaluated
            z_final = space.integrate(state["z"], delta)
            previous, step_norm = step_norm, norm
            converged = True
            break
        scale, trial = 1.0, None
        for _ in range(MAX_HALVINGS + 1):
            z_trial = space.integrate(state["z"], scale * delta)
            evaluations += 1
            try:
                candidate = _newton_state(solver, problem, z_trial)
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
    if previous > ROUND_OFF_ALTERATION and step_norm > ROUND_OFF_ALTERATION:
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


def _newton_state(solver: Newton | QuasiNewton, problem: ImplicitProblem, z: NDArray[np.float64]) -> dict[str, Any]:
    """Law and residual R(z) at ``z`` (one kinematics pass); raises SingularJacobian."""
    law = problem.law
    kinematics = law.evaluate(z)
    dq = law.velocity(kinematics, problem.k + 1)  # eq. (14)
    base = problem.space.difference(problem.q_k, z) - problem.dt * problem.explicit_part
    r = base - problem.dt * problem.weight * dq
    merit_vector = kinematics.jacobian @ r if solver.residual_space == "task" else r
    return {"z": z, "kin": kinematics, "dq": dq, "base": base, "r": r, "merit": float(np.linalg.norm(merit_vector))}


def _difference_jacobian(problem: ImplicitProblem, z: NDArray[np.float64]) -> NDArray[np.float64]:
    """D_⊖ = ∂(z ⊖ θ[k])/∂z along z ⊕ δ, shape (nv, nv)."""
    space = problem.space
    if isinstance(space, PinocchioSpace) and space.model.nq != space.model.nv:
        return np.asarray(pin.dDifference(space.model, problem.q_k, z, pin.ARG1))
    return np.eye(space.nv)


def _newton_step(
    solver: Newton | QuasiNewton, problem: ImplicitProblem, state: dict[str, Any]
) -> tuple[NDArray[np.float64], int]:
    """Newton step δ at ``state`` and the Hessian passes it used."""
    law, c = problem.law, problem.dt * problem.weight
    kinematics, dq, r = state["kin"], state["dq"], state["r"]
    nv = r.size
    if not solver.exact:
        # dR/dδ ≈ I + cα P; its inverse is N + P/(1 + cα) (P, N = I - P projectors).
        if law.alpha <= 0:
            return -r, 0
        projector = -law.velocity_jacobian(kinematics, dq, problem.k + 1, exact=False) / law.alpha
        relax = 1.0 / (1.0 + c * law.alpha)
        return -(r - (1.0 - relax) * (projector @ r)), 0
    d_jacobian = law.jacobian_derivatives(kinematics)
    d_velocity = law.velocity_jacobian(kinematics, dq, problem.k + 1, jacobian_derivatives=d_jacobian)
    d_residual = _difference_jacobian(problem, state["z"]) - c * d_velocity
    if solver.residual_space == "joint":
        return -np.linalg.solve(d_residual, r), 1
    jacobian = kinematics.jacobian
    if jacobian.shape[0] != nv:
        raise InvalidArgument(
            f"the task-space residual needs a square task Jacobian, got {jacobian.shape}; use residual='joint'"
        )
    matrix = jacobian @ d_residual + np.einsum("imn,n->mi", d_jacobian, r)  # d(J R)/dδ
    return -np.linalg.solve(matrix, jacobian @ r), 1
