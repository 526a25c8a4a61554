"""A faster minimum-norm inverse for 3×3 Jacobians (same math, closed form), for big sweeps.

:class:`~clik_pin.inverse.MinimumNorm` spends most of a sweep's time in NumPy's small-matrix
calls (``det`` for the singularity check and ``solve``), about 15 µs per kinematics pass
on this machine. For a square 3×3 task Jacobian (the paper's arm and any 3-joint position
task) both have closed forms: the Hadamard ratio is |det J| / ∏‖J_i‖ (for a square J,
sqrt(det(JJᵀ)) = |det J|), and J⁻¹t is Cramer's rule with the same determinant. This class
computes those with Python floats. It accepts and rejects the same Jacobians as
:class:`MinimumNorm` (same threshold, same exception) and its Δθ agrees to round-off;
other shapes fall back to :class:`MinimumNorm`.

Only the *round-off* differs, which does not matter where a method is stable but is
amplified where it is not: beyond a method's onset the trajectories (and the plotted error
maxima) of the two inverses differ chaotically, as two runs with any perturbation would.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import SingularJacobian
from clik_pin.inverse import MinimumNorm


class Cramer3(MinimumNorm):
    """:class:`MinimumNorm` with a closed-form path for 3×3 Jacobians (see module docstring)."""

    name = "minimum-norm"

    def apply(self, jacobian: NDArray[np.float64], task_vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δθ = J⁻¹t by Cramer's rule for a 3×3 J; :meth:`MinimumNorm.apply` otherwise."""
        if jacobian.shape != (3, 3):
            return super().apply(jacobian, task_vector)
        (a, b, c), (d, e, f), (g, h, i) = jacobian.tolist()
        t0, t1, t2 = task_vector.tolist()
        minor_a, minor_b, minor_c = e * i - f * h, f * g - d * i, d * h - e * g
        det = a * minor_a + b * minor_b + c * minor_c
        scale = math.sqrt((a * a + b * b + c * c) * (d * d + e * e + f * f) * (g * g + h * h + i * i))
        measure = abs(det) / scale if scale > 0.0 else 0.0
        if measure < self.threshold:  # as MinimumNorm (a NaN J gives NaN, caught by the stop rule)
            raise SingularJacobian(None, measure)
        return np.array(
            (
                (minor_a * t0 + (c * h - b * i) * t1 + (b * f - c * e) * t2) / det,
                (minor_b * t0 + (a * i - c * g) * t1 + (c * d - a * f) * t2) / det,
                (minor_c * t0 + (b * g - a * h) * t1 + (a * e - b * d) * t2) / det,
            )
        )

    def describe(self) -> dict[str, object]:
        """JSON-ready description."""
        return {"inverse": self.name, "threshold": self.threshold, "implementation": "cramer-3x3"}


#: Inverse implementations a sweep can use, by name.
SWEEP_INVERSES = {"minimum-norm": MinimumNorm, "cramer3": Cramer3}
