r"""Theorem 1 along a run: the gain bound of eqs. (17), (38), (42), (46) and the exact contraction.

Theorem 1 says Algorithm 1 converges (φ of eq. 10 is a contraction in the ∞-norm) when

.. math::
    α < \frac{1}{T_s ‖∂_{Δθ[k+1]}ψ‖_∞} - n ν η ‖Δθ[k+1]‖_∞ ,

with ‖∂ψ‖∞ = ϑ for the weighted-average law (eq. 45; 1 for implicit Euler, eq. 37; ½ for the
trapezoid, eq. 41), so the bound is 1/(T_s ϑ) − nνη‖Δθ[k+1]‖∞ (eq. 46, and 38, 42). Here it is
evaluated *along a run*: every quantity is taken at the configurations the run visited,

- η = max_k ‖J#(θ[k])‖∞ over k = 0..K (eq. 16's premise),
- ν = max_k max_i ‖∂_{θ_i} J(θ[k])‖∞ over k = 0..K (eq. 16), from the task's
  :meth:`~clik_pin.tasks.Task.jacobian_derivatives` (Pinocchio's frame kinematic Hessian, not
  finite differences),
- ‖Δθ[k+1]‖∞ = max_k ‖J#(θ[k+1])·t(θ[k+1], k+1)‖∞ over k = 0..K−1 (the implicit difference at
  the step's result), and n = the number of joints (nv).

The same quantities give the exact derivative of the fixed-point map at θ[k+1] (eqs. 20, 26),

.. math::
    ∂_θ φ = T_s ϑ\, D, \qquad D = ∂Δθ/∂θ \text{ at } θ[k+1],

the law's own derivative (:meth:`clik_pin.reference.law.ClikLaw.velocity_jacobian`; for a square J and a
vector task D_{·,i} = −J#(∂_{θ_i}J)Δθ − α e_i, eq. 26), whose spectral radius decides whether the
iteration is locally a contraction, and whose ∞-norm is what eq. (27) bounds. It is exact for the
minimum-norm inverse only; with another inverse ρ and the norm are NaN (not measured).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from clik_pin.backend import run_bound_records
from clik_pin.law_spec import LawSpec
from clik_pin.result import Result, RunRecord


@dataclass(frozen=True)
class RunBound:
    """Theorem 1's quantities along one run, and the exact contraction factors.

    Attributes:
        eta: η = max_k ‖J#(θ[k])‖∞ [rad/m]; inf if J was singular somewhere.
        nu: ν = max_k max_i ‖∂_{θ_i}J(θ[k])‖∞ [m/rad²].
        dtheta_next: max_k ‖Δθ[k+1]‖∞ [rad/s]; inf if J was singular somewhere.
        n: Number of joints (nv).
        alpha: The run's gain α [1/s].
        dt: T_s [s].
        derivative_radius: ρ(D_k) per step k = 0..K−1, D = ∂_θ Δθ at θ[k+1] (eq. 26) [1/s].
        derivative_norm: ‖D_k‖∞ per step [1/s].
    """

    eta: float
    nu: float
    dtheta_next: float
    n: int
    alpha: float
    dt: float
    derivative_radius: NDArray[np.float64]
    derivative_norm: NDArray[np.float64]

    def bound(self, weight: float) -> float:
        """The right-hand side of eq. (17)/(46): 1/(T_s ϑ) − nνη‖Δθ[k+1]‖∞ [1/s].

        Args:
            weight: ϑ = ‖∂ψ/∂Δθ[k+1]‖∞ (1 for IE, ½ for IT); 0 gives +inf (no iteration).
        """
        if weight <= 0.0:
            return math.inf
        coupling = self.n * self.nu * self.eta * self.dtheta_next
        return 1.0 / (self.dt * weight) - coupling if math.isfinite(coupling) else -math.inf

    def holds(self, weight: float) -> bool:
        """Whether α < the bound of eq. (17) for this run."""
        return self.alpha < self.bound(weight)

    def spectral_radius(self, weight: float) -> float:
        """max_k ρ(∂_θφ) = T_s ϑ max_k ρ(D_k): ≥ 1 means the iteration is no contraction."""
        return _scaled_max(self.derivative_radius, self.dt * weight)

    def lipschitz(self, weight: float) -> float:
        """max_k ‖∂_θφ‖∞ = T_s ϑ max_k ‖D_k‖∞, the quantity eq. (27) bounds."""
        return _scaled_max(self.derivative_norm, self.dt * weight)


def _scaled_max(values: NDArray[np.float64], scale: float) -> float:
    """scale·max(values): inf for a run without steps or with a singular one, NaN if not measured."""
    if values.size == 0 or np.any(np.isinf(values)):
        return math.inf
    if np.any(np.isnan(values)):
        return math.nan
    return float(scale * np.max(values))


def inf_norm(matrix: NDArray[np.float64]) -> float:
    """The induced matrix ∞-norm: the largest absolute row sum, over the last axis.

    The paper's proof (eq. 28) calls the ∞-norm the maximal absolute *column* sum, which is
    the induced 1-norm; η and ν here use the standard ∞-norm (row sums) the theorem states.
    """
    return float(np.max(np.sum(np.abs(matrix), axis=-1)))


def run_bound(result: Result | RunRecord, law: LawSpec) -> RunBound:
    """Evaluate Theorem 1's η, ν, ‖Δθ[k+1]‖∞ and the exact map derivative along ``result``.

    Computed by the compiled core (``theorem1.hpp``; :func:`clik_pin.reference.run_bound` is the
    readable version the tests hold it against).

    Args:
        result: A run, or its records (θ[0..K] in ``result.q``).
        law: The law of the run (its task, path, gain α and inverse): Δθ[k+1] is
            ``law.velocity(law.evaluate(θ[k+1]), k+1)``.

    Returns:
        The quantities; a singular Jacobian on the run makes η and ‖Δθ‖ infinite.

    Raises:
        NotImplementedError: If the task has no Jacobian derivatives.
    """
    compiled = run_bound_records(law, result.q)
    return RunBound(**compiled, n=int(law.task.model.nv), alpha=float(law.alpha), dt=float(law.path.dt))
