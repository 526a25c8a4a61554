r"""Joint limits as constraints of the step: the velocity box each step keeps.

A step θ[k+1] = θ[k] ⊕ T_s·ψ (update law 11) keeps every bounded joint inside its limits and
below its speed limit when each velocity the law hands to the update lies in the box

.. math::
    \dot θ_{min,i} = \max\big(-\dot θ_{max,i},\ (θ_{min,i} - θ_i[k]) / T_s\big), \qquad
    \dot θ_{max,i} = \min\big(\dot θ_{max,i},\ (θ_{max,i} - θ_i[k]) / T_s\big),

fixed for the whole step: ψ = (1−ϑ)Δθ[k] + ϑΔθ[k+1] is a convex combination of two velocities
in the box, so it is in the box too, for every method, at every fixed-point iterate (eq. 15)
and at every Newton iterate whose velocity the law evaluates.

:class:`VelocityBounds` is that box's description, which the core keeps
(``src/clik_core/saturation.hpp``); how a velocity is found inside it, the SNS scheme of
Flacco, De Luca and Khatib 2015, is the core's and, written plainly, the reference's
(:mod:`clik_pin.reference.sns`).

Only scalar joints (revolute, prismatic: ``nq = nv = 1``) have position limits; velocity limits
apply to every tangent coordinate, so nq ≠ nv models (free-flyer bases, continuous joints) work.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.limits import JointLimits


class VelocityBounds:
    """The position and speed limits of a model, per tangent coordinate.

    Args:
        model: The Pinocchio model.
        max_speed: |θ̇_i| ≤ this, shape (nv,) [rad/s or m/s]; ``None`` for no speed limit; 0 holds
            the coordinate (a held floating base, :mod:`clik_pin.stepping`).
        position: Whether to keep the position limits (``False``: speed limits only).
        limits: The position limits; by default the model's (its scalar joints with finite
            ``lowerPositionLimit`` / ``upperPositionLimit``, :meth:`JointLimits.from_model`).

    Attributes:
        q_index: Configuration index of each position-bounded coordinate, shape (b,).
        v_index: Its tangent index, shape (b,).
        lower: θ_min of each of them, shape (b,).
        upper: θ_max of each of them, shape (b,).
        max_speed: Speed limit per tangent coordinate (inf where none), shape (nv,).
        names: Joint name of each tangent coordinate, length nv.
    """

    def __init__(
        self,
        model: pin.Model,
        max_speed: NDArray[np.float64] | None = None,
        *,
        position: bool = True,
        limits: JointLimits | None = None,
    ) -> None:
        limits = JointLimits.from_model(model) if limits is None else limits
        if limits.lower.shape != (model.nq,):
            raise InvalidArgument(f"joint limits need {model.nq} entries (nq), got {limits.lower.shape[0]}")
        q_index, v_index, lower, upper = [], [], [], []
        names = [""] * model.nv
        for joint_id in range(1, model.njoints):
            joint = model.joints[joint_id]
            for offset in range(joint.nv):
                names[joint.idx_v + offset] = model.names[joint_id]
            if not position or joint.nq != 1 or joint.nv != 1 or not limits.bounded[joint.idx_q]:
                continue
            lo, hi = float(limits.lower[joint.idx_q]), float(limits.upper[joint.idx_q])
            if lo <= hi:
                q_index.append(joint.idx_q)
                v_index.append(joint.idx_v)
                lower.append(lo)
                upper.append(hi)
        self.nv = int(model.nv)
        self.q_index = np.array(q_index, dtype=np.int64)
        self.v_index = np.array(v_index, dtype=np.int64)
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.names = tuple(names)
        if max_speed is None:
            self.max_speed = np.full(self.nv, np.inf)
        else:
            self.max_speed = np.asarray(max_speed, dtype=float).reshape(-1)
            if self.max_speed.shape != (self.nv,) or np.any(~(self.max_speed >= 0)):
                raise InvalidArgument(
                    f"velocity limits need {self.nv} values >= 0 [rad/s] (inf for none, 0 to hold a coordinate), "
                    f"got {self.max_speed}"
                )

    @property
    def any(self) -> bool:
        """Whether there is anything to keep (a position bound or a finite speed limit)."""
        return bool(self.q_index.size or np.any(np.isfinite(self.max_speed)))

    def box(self, q_k: NDArray[np.float64], dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The velocity box of a step from θ[k] (module docstring), each shape (nv,) [rad/s].

        A coordinate already at (or, by round-off, past) a bound gets a zero-width side there.
        """
        lower, upper = -self.max_speed.copy(), self.max_speed.copy()
        if self.q_index.size:
            q = q_k[self.q_index]
            lower[self.v_index] = np.maximum(lower[self.v_index], np.minimum((self.lower - q) / dt, 0.0))
            upper[self.v_index] = np.minimum(upper[self.v_index], np.maximum((self.upper - q) / dt, 0.0))
        return lower, upper

    def clip(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """``q`` with its bounded coordinates clipped into the limits (a copy)."""
        q = np.array(q, dtype=float)
        if self.q_index.size:
            q[self.q_index] = np.clip(q[self.q_index], self.lower, self.upper)
        return q

    def violation(self, q: NDArray[np.float64]) -> float:
        """How far ``q`` is outside the position limits, max over coordinates (0 inside) [rad or m]."""
        if not self.q_index.size:
            return 0.0
        values = q[self.q_index]
        return float(np.max(np.maximum(np.maximum(self.lower - values, values - self.upper), 0.0)))
