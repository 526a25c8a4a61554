r"""Joint limits: position limits kept by clamping after each ⊕, optional velocity limits.

Mechanism (documented choice: *clamp after the step*). :class:`JointClamp` describes a
configuration space whose ⊕ is replaced by

.. math::
    θ ⊕_{lim} v = \mathrm{clamp}(θ ⊕ (s·v),\ θ_{min},\ θ_{max}),
    \qquad s = \min\big(1,\ \min_i \frac{\dot θ_{max,i}\,T_s}{|v_i|}\big),

i.e. the tangent step v = T_s·ψ is first scaled uniformly (keeping its direction, hence the
task direction) so that no joint moves faster than its velocity limit, then the bounded
coordinates are clipped into [θ_min, θ_max]. Every integrator builds θ[k+1] only through ⊕
(the update law 11, and each fixed-point iterate of eq. 15), so explicit and implicit methods
alike never leave the limits: the implicit iteration then converges to the fixed point of the
clamped map. Only scalar joints (revolute, prismatic; ``nq = nv = 1``) with finite limits are
clamped; continuous joints and free-flyer or planar bases have no position limits.

Clamping means the path is not followed while a joint sits on a bound; the core records what
each ⊕ did so a run can report it (:class:`LimitLog`, :func:`clik_pin.simulate.run`). The core
clamps; the plain ⊕ is :class:`clik_pin.reference.clamp.LimitedSpace`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.validation import as_vector, positive

#: Limits at or beyond this magnitude count as "no limit" (URDF continuous joints, pin defaults).
UNBOUNDED = 1e10  # [rad or m]
#: Speed limit of a joint whose model gives none (a URDF velocity of 0, inf or huge): one turn a second.
DEFAULT_MAX_SPEED = 2.0 * np.pi  # [rad/s or m/s]
#: Root joint types that make a floating base (held by default, see :func:`floating_base`).
FLOATING_BASE_TYPES = {"JointModelFreeFlyer": "free-flyer", "JointModelPlanar": "planar"}


def model_speed_limits(model: pin.Model) -> NDArray[np.float64]:
    """``model.velocityLimit`` with ``inf`` where it gives none (0, negative or huge), shape (nv,)."""
    speeds = np.asarray(model.velocityLimit, dtype=float).copy()
    speeds[~(speeds > 0) | (speeds >= UNBOUNDED)] = np.inf
    return speeds


def default_speed_limits(model: pin.Model) -> NDArray[np.float64]:
    """``model.velocityLimit`` with :data:`DEFAULT_MAX_SPEED` where it gives none, shape (nv,) [rad/s or m/s].

    The speed limits a run keeps by default: a joint without one (a continuous joint whose
    URDF says 0 or nothing) would otherwise have no bound on its step.
    """
    speeds = model_speed_limits(model)
    speeds[np.isinf(speeds)] = DEFAULT_MAX_SPEED
    return speeds


@dataclass(frozen=True)
class FloatingBase:
    """The floating base of a model: a root joint that is not fixed to the world.

    Attributes:
        joint: Its name (e.g. ``"root_joint"``).
        kind: ``"free-flyer"`` or ``"planar"`` (:data:`FLOATING_BASE_TYPES`).
        q_index: Its configuration coordinates, shape (nq_base,).
        v_index: Its tangent coordinates, shape (nv_base,).
    """

    joint: str
    kind: str
    q_index: NDArray[np.int64]
    v_index: NDArray[np.int64]

    def describe(self, held: bool) -> dict[str, object]:
        """JSON-ready: the joint, its kind and whether the run held it."""
        return {"joint": self.joint, "kind": self.kind, "held": bool(held)}


def floating_base(model: pin.Model) -> FloatingBase | None:
    """The model's floating base (a free-flyer or planar joint whose parent is the world), or ``None``.

    Humanoids, quadrupeds and mobile bases loaded with a root joint have one; an arm bolted to
    the world (its first joint revolute) has none.
    """
    for joint_id in range(1, model.njoints):
        if model.parents[joint_id] != 0:
            continue
        joint = model.joints[joint_id]
        kind = FLOATING_BASE_TYPES.get(joint.shortname())
        if kind is not None:
            return FloatingBase(
                joint=str(model.names[joint_id]), kind=kind,
                q_index=np.arange(joint.idx_q, joint.idx_q + joint.nq, dtype=np.int64),
                v_index=np.arange(joint.idx_v, joint.idx_v + joint.nv, dtype=np.int64),
            )
    return None


@dataclass(frozen=True)
class JointLimits:
    """Position limits of the scalar joints of a model, per configuration coordinate.

    Attributes:
        lower: θ_min, shape (nq,) (−inf where unbounded) [rad or m].
        upper: θ_max, shape (nq,) (+inf where unbounded) [rad or m].
        bounded: Which coordinates are clamped, shape (nq,).
        names: Name of the joint of each coordinate, length nq.
    """

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    bounded: NDArray[np.bool_]
    names: tuple[str, ...] = field(default=())

    @classmethod
    def from_model(cls, model: pin.Model) -> JointLimits:
        """The limits in ``model.lowerPositionLimit`` / ``upperPositionLimit`` of its scalar joints."""
        lower = np.full(model.nq, -np.inf)
        upper = np.full(model.nq, np.inf)
        names = [""] * model.nq
        for joint_id in range(1, model.njoints):
            joint = model.joints[joint_id]
            for offset in range(joint.nq):
                names[joint.idx_q + offset] = model.names[joint_id]
            if joint.nq != 1 or joint.nv != 1:
                continue
            lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
            if abs(lo) < UNBOUNDED and abs(hi) < UNBOUNDED and lo < hi:
                lower[joint.idx_q], upper[joint.idx_q] = lo, hi
        return cls(lower=lower, upper=upper, bounded=np.isfinite(lower) & np.isfinite(upper), names=tuple(names))

    def clamp(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """``q`` with its bounded coordinates clipped into the limits."""
        return np.clip(q, self.lower, self.upper)

    def violation(self, q: NDArray[np.float64]) -> float:
        """How far ``q`` is outside the limits, max over coordinates (0 inside) [rad or m]."""
        return float(np.max(np.maximum(np.maximum(self.lower - q, q - self.upper), 0.0), initial=0.0))

    def check(self, q: NDArray[np.float64], name: str = "q0") -> None:
        """Raise if ``q`` is outside the limits.

        Raises:
            InvalidArgument: Naming the first joint outside its limits.
        """
        outside = np.flatnonzero((q < self.lower) | (q > self.upper))
        if outside.size:
            i = int(outside[0])
            raise InvalidArgument(
                f"{name} is outside the joint limits: joint {self.names[i]!r} = {q[i]:.4g} not in "
                f"[{self.lower[i]:.4g}, {self.upper[i]:.4g}]; start inside the limits or run without them"
            )


@dataclass(frozen=True)
class JointClamp:
    """Joint limits kept by clamping θ after each ⊕, with the step's velocity scaled to a speed limit.

    What ``limits="clamp"`` keeps (:mod:`clik_pin.stepping`): each step θ[k] ⊕ T_s·ψ is first scaled
    by the largest s ≤ 1 that keeps |s·T_s·ψ_i| ≤ ``max_step[i]``, then clipped into ``limits``. The
    core clamps (``_core.ClampLimits``); the reference's ⊕ is
    :class:`clik_pin.reference.clamp.LimitedSpace`.

    Attributes:
        limits: Position limits.
        max_step: The largest |Δθ_i| of one step, speed limit × T_s, shape (nv,) [rad or m]; ``None``
            for no speed limit.
    """

    limits: JointLimits
    max_step: NDArray[np.float64] | None = None

    @classmethod
    def of(
        cls, limits: JointLimits, nv: int, *, velocity_limits: npt.ArrayLike | None = None, dt: float | None = None
    ) -> JointClamp:
        """The clamp of ``limits`` with speed limits |θ̇_i| ≤ ``velocity_limits`` [rad/s or m/s] at T_s = ``dt``.

        Raises:
            InvalidArgument: For speed limits without ``dt``, of the wrong shape, or not positive.
        """
        if velocity_limits is None:
            return cls(limits)
        if dt is None:
            raise InvalidArgument("velocity limits need the sample period dt to bound the step")
        speeds = as_vector(velocity_limits, "velocity_limits", nv)
        if np.any(speeds <= 0):
            raise InvalidArgument("velocity limits must be positive [rad/s]; drop a joint's limit with inf")
        return cls(limits, speeds * positive(dt, "dt", " [s]"))


@dataclass
class LimitLog:
    """What the limits did during a run, step by step (filled by :meth:`record`)."""

    names: tuple[str, ...]
    clamped_steps: list[int] = field(default_factory=list)
    scaled_steps: list[int] = field(default_factory=list)
    joints: set[str] = field(default_factory=set)
    min_scale: float = 1.0

    def note(self, k: int, clamped: NDArray[np.int64], scale: float) -> None:
        """Note that step k clipped the configuration coordinates ``clamped`` and scaled its velocity by ``scale``."""
        if clamped.size:
            self.clamped_steps.append(k)
            self.joints.update(self.names[i] for i in clamped)
        if scale < 1.0:
            self.scaled_steps.append(k)
            self.min_scale = min(self.min_scale, scale)

    def summary(self) -> dict[str, object]:
        """JSON-ready report, with a one-line ``message`` when the limits changed the motion."""
        report: dict[str, object] = {
            "mechanism": "clamp after each step (⊕), velocity scaling of the step",
            "active": bool(self.clamped_steps or self.scaled_steps),
            "clamped_steps": len(self.clamped_steps),
            "first_clamped_step": self.clamped_steps[0] if self.clamped_steps else None,
            "clamped_joints": sorted(self.joints),
            "velocity_scaled_steps": len(self.scaled_steps),
            "min_velocity_scale": self.min_scale,
        }
        parts = []
        if self.clamped_steps:
            parts.append(
                f"joint position limits held {', '.join(sorted(self.joints))} at {len(self.clamped_steps)} steps "
                f"(first k={self.clamped_steps[0]})"
            )
        if self.scaled_steps:
            parts.append(
                f"velocity limits slowed {len(self.scaled_steps)} steps (first k={self.scaled_steps[0]}, "
                f"down to {self.min_scale:.3g}×)"
            )
        report["message"] = "; ".join(parts) + ": the path was not followed exactly there" if parts else ""
        return report
