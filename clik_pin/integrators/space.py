"""Configuration spaces: the ⊕ and ⊖ the integrators use, kept apart from Pinocchio."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


class ConfigurationSpace(Protocol):
    """What an integrator needs of the configuration space.

    Attributes:
        nq: Size of a configuration vector.
        nv: Size of a velocity (tangent) vector.
    """

    nq: int
    nv: int

    def integrate(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Q ⊕ v: move from ``q`` (nq,) along the tangent vector ``v`` (nv,)."""
        ...

    def difference(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> NDArray[np.float64]:
        """q1 ⊖ q0: the tangent vector (nv,) that moves ``q0`` to ``q1``."""
        ...


class VectorSpace:
    """ℝⁿ with plain addition, for analytic test laws."""

    def __init__(self, n: int) -> None:
        self.nq = self.nv = int(n)

    def integrate(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Q + v."""
        return q + v

    def difference(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> NDArray[np.float64]:
        """q1 − q0."""
        return q1 - q0


class PinocchioSpace:
    """The configuration space of a Pinocchio model (``pin.integrate`` / ``pin.difference``).

    For models with only revolute and prismatic joints this is ℝⁿ and eq. (11) holds as
    written; continuous joints, free-flyer and planar bases work through the Lie group.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.nq = int(model.nq)
        self.nv = int(model.nv)

    def integrate(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """``pin.integrate(model, q, v)``."""
        return pin.integrate(self.model, q, v)

    def difference(self, q0: NDArray[np.float64], q1: NDArray[np.float64]) -> NDArray[np.float64]:
        """``pin.difference(model, q0, q1)``."""
        return pin.difference(self.model, q0, q1)
