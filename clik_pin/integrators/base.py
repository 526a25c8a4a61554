"""What every implicit solver's configuration is, and what one step reports.

The compiled core steps every run (``src/clik_core/integrator.hpp``, ``solvers.hpp``); the plain
integrator and solvers, Algorithm 1 and Newton written as the paper's equations, are the
reference's (:mod:`clik_pin.reference.integrator`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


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


class ImplicitSolver:
    """The configuration of a solver of the implicit step (Algorithm 1, or a Newton method).

    What to do, not how: the core builds its solver from it (:func:`clik_pin.backend.core_config`),
    the reference solves with it (:func:`clik_pin.reference.integrator.solve`).
    """

    name: str

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"solver": self.name}
