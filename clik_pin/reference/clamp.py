"""Joint limits kept by clamping, plainly: a configuration space whose ⊕ scales the step and clips θ.

The reference of ``limits="clamp"`` (:class:`clik_pin.limits.JointClamp` describes it; the core's
is ``ClampLimits`` in ``src/clik_core/config.hpp``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from clik_pin.integrators.space import ConfigurationSpace
from clik_pin.limits import JointClamp


class LimitedSpace:
    """A configuration space whose ⊕ respects a :class:`~clik_pin.limits.JointClamp`.

    Args:
        space: The underlying space (e.g. :class:`~clik_pin.integrators.PinocchioSpace`).
        clamp: The position limits and the largest step of each coordinate.

    Attributes:
        last_clamped: Coordinates clipped by the last :meth:`integrate` (indices into q).
        last_scale: The velocity scaling s of the last :meth:`integrate` (1 when none).
    """

    def __init__(self, space: ConfigurationSpace, clamp: JointClamp) -> None:
        self.space = space
        self.clamp = clamp
        self.nq, self.nv = space.nq, space.nv
        self.last_clamped: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self.last_scale = 1.0

    def integrate(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """clamp(q ⊕ s·v): velocity-scaled to the largest s ≤ 1 with |s·v_i| ≤ max_step_i, then clipped."""
        scale = 1.0
        max_step = self.clamp.max_step
        if max_step is not None:
            magnitude = np.abs(v)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratios = np.where(magnitude > max_step, max_step / magnitude, 1.0)
            scale = float(np.min(ratios, initial=1.0))
        moved = self.space.integrate(q, scale * v if scale < 1.0 else v)
        clamped = self.clamp.limits.clamp(moved)
        self.last_clamped = np.flatnonzero(clamped != moved)
        self.last_scale = scale
        return clamped

    def difference(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> NDArray[np.float64]:
        """The underlying q1 ⊖ q0."""
        return self.space.difference(q0, q1)
