"""The CLIK law and step with joint limits as constraints (SNS, see :mod:`clik_pin.saturation`).

:class:`SaturatedLaw` wraps a :class:`~clik_pin.reference.law.ClikLaw`: every velocity it hands to an
integrator, Δθ[k] of eq. (12) and each Δθ̃[k+1] of eqs. (13)-(14) inside the implicit
iteration or a Newton solve, is saturated into the velocity box of the current step. The box
belongs to θ[k] and is set by :class:`SaturatingIntegrator` before each step, so the update
law (11) keeps the limits for every method (see :mod:`clik_pin.saturation`). Newton solvers get
the derivative of the saturated law (:meth:`SaturatedLaw.velocity_jacobian`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import clik_pin.reference.inverse as plain_inverse
from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.integrators import StepRecord
from clik_pin.inverse import StackInverse, priority_level_sizes
from clik_pin.reference.integrator import Integrator
from clik_pin.reference.law import ClikLaw, Kinematics
from clik_pin.reference.sns import BOX_SLACK, Saturation, box_excess, saturate
from clik_pin.reference.stack_derivative import prioritized_velocity_jacobian
from clik_pin.saturation import VelocityBounds

#: A final θ[k+1] further than this outside the limits (an unconverged Newton step) is a clamp.
CLIP_TOLERANCE = 1e-9  # [rad or m]


class SaturatedLaw:
    """A CLIK law whose velocities stay inside the velocity box of the current step.

    Args:
        law: The unconstrained law (task, path, gain, inverse).
        bounds: The model's position and speed limits.
        dt: T_s [s].

    Attributes:
        law: The wrapped law.
        bounds: The limits.
    """

    def __init__(self, law: ClikLaw, bounds: VelocityBounds, dt: float) -> None:
        self.law = law
        self.bounds = bounds
        self.dt = float(dt)
        nv = bounds.nv
        self.lower = np.full(nv, -np.inf)
        self.upper = np.full(nv, np.inf)
        self._lower_slack, self._upper_slack = self.lower, self.upper
        self._none_held = np.zeros(nv, dtype=bool)
        self._none_held.setflags(write=False)
        self._first: Saturation | None = None
        self._last: tuple[Kinematics, int, Saturation] | None = None
        self._step_k = 0

    @property
    def alpha(self) -> float:
        """α [1/s] (the wrapped law's: declared once, there)."""
        return self.law.alpha

    @alpha.setter
    def alpha(self, value: float) -> None:
        self.law.alpha = value

    def begin_step(self, q_k: NDArray[np.float64], k: int) -> None:
        """Set the velocity box of the step from θ[k] (see :mod:`clik_pin.saturation`)."""
        lower, upper = self.bounds.box(q_k, self.dt)
        self.set_box(lower, upper, k)

    def set_box(self, lower: NDArray[np.float64], upper: NDArray[np.float64], k: int) -> None:
        """Use the velocity box [lower, upper], shape (nv,) each, for step ``k`` (:meth:`begin_step`'s, or a test's)."""
        self.lower, self.upper = lower, upper
        self._lower_slack = self.lower - BOX_SLACK * np.maximum(1.0, np.abs(self.lower))
        self._upper_slack = self.upper + BOX_SLACK * np.maximum(1.0, np.abs(self.upper))
        self._first = None
        self._last = None
        self._step_k = k

    def evaluate(self, q: NDArray[np.float64]) -> Kinematics:
        """One kinematics pass (the wrapped law's)."""
        return self.law.evaluate(q)

    def saturation(self, kinematics: Kinematics, k: int) -> Saturation:
        """The saturated velocity at ``kinematics`` for step ``k``, with its held joints and task scale.

        Raises:
            SingularJacobian: If J(θ) is singular for the law's inverse; names step ``k``.
        """
        if self._last is not None and self._last[0] is kinematics and self._last[1] == k:
            return self._last[2]
        unconstrained = self.law.velocity(kinematics, k)  # the law's own (fast) path; names k if singular
        if (unconstrained >= self._lower_slack).all() and (unconstrained <= self._upper_slack).all():
            # inside the box (the common case): nothing held; round-off is clipped after the step
            result = Saturation(unconstrained, self._none_held, 1.0)
        else:
            inverse = self.law.inverse
            task_vector = self.law.task_vector(kinematics, k)
            try:
                result = saturate(
                    kinematics.jacobian, task_vector, self.lower, self.upper,
                    lambda jacobian, t: plain_inverse.apply(inverse, jacobian, t), velocity=unconstrained,
                    level_sizes=priority_level_sizes(inverse),
                )
            except SingularJacobian as error:
                raise SingularJacobian(k, error.measure) from None
        if k == self._step_k and self._first is None:
            self._first = result
        self._last = (kinematics, k, result)
        return result

    def velocity(self, kinematics: Kinematics, k: int) -> NDArray[np.float64]:
        """Δθ of eq. (9) held inside the step's velocity box, shape (nv,)."""
        return self.saturation(kinematics, k).velocity

    def jacobian_derivatives(self, kinematics: Kinematics) -> NDArray[np.float64]:
        """∂J/∂θ_i (the wrapped law's), shape (nv, dim, nv)."""
        return self.law.jacobian_derivatives(kinematics)

    def velocity_jacobian(
        self,
        kinematics: Kinematics,
        dtheta: NDArray[np.float64],
        k: int,
        *,
        exact: bool = True,
        jacobian_derivatives: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        r"""∂Δθ/∂θ of the saturated law, shape (nv, nv), with the held set and scale s fixed.

        With Δθ = Δθ_S + J_F#(s·t − J_S·Δθ_S) (free columns F, held S) the rows of the held
        joints are 0 and those of the free joints are, as in :meth:`ClikLaw.velocity_jacobian`,

        .. math::
            ∂_{θ_i} Δθ_F = -J_F^\# (∂_{θ_i} J) Δθ + N_F (∂_{θ_i} J_F)^T w + s α J_F^\# E e_i,
            \qquad w = (J_F J_F^T)^{-1} J_F Δθ_F ,

        with E = ∂e/∂θ the task's error Jacobian (:meth:`ClikLaw.exact_error_jacobian`; −J for
        vector tasks, and −J when not ``exact``), which is the law's own derivative when no joint
        is held and s = 1.

        Raises:
            InvalidArgument: With ``exact`` and an inverse other than the minimum-norm one, or a
                task without an exact error Jacobian.
            SingularJacobian: If the reduced Jacobian is singular.
        """
        result = self.saturation(kinematics, k)
        if result.scale == 1.0 and not np.any(result.saturated):
            return self.law.velocity_jacobian(
                kinematics, dtheta, k, exact=exact, jacobian_derivatives=jacobian_derivatives
            )
        jacobian = kinematics.jacobian
        rows, nv = jacobian.shape
        free = np.flatnonzero(~result.saturated)
        derivative = np.zeros((nv, nv))
        if free.size == 0:
            return derivative
        if type(self.law.inverse) is StackInverse and self.law.inverse.prioritized:
            derivative[free] = self._prioritized_velocity_jacobian(
                kinematics, dtheta, k, result, free, exact, jacobian_derivatives
            )
            return derivative
        reduced = jacobian[:, free]
        pinv = plain_inverse.matrix(self.law.inverse, reduced)  # (nf, m)
        if not exact:
            derivative[free] = -result.scale * self.law.alpha * (pinv @ jacobian)
            return derivative
        derivative[free] = result.scale * self.law.alpha * (pinv @ self.law.exact_error_jacobian(kinematics, k))
        d_jacobian = self.law.jacobian_derivatives(kinematics) if jacobian_derivatives is None else jacobian_derivatives
        velocity = np.asarray(dtheta, dtype=float)
        derivative[free] -= pinv @ np.einsum("imn,n->mi", d_jacobian, velocity)  # J_F#(∂_i J)Δθ
        if free.size > rows:  # wide J_F: the null-space term of ∂J_F#
            w = np.linalg.solve(reduced @ reduced.T, reduced @ velocity[free])
            null = np.eye(free.size) - pinv @ reduced
            derivative[free] += null @ np.einsum("imn,m->ni", d_jacobian[:, :, free], w)
        return derivative

    def _prioritized_velocity_jacobian(
        self,
        kinematics: Kinematics,
        dtheta: NDArray[np.float64],
        k: int,
        result: Saturation,
        free: NDArray[np.intp],
        exact: bool,
        jacobian_derivatives: NDArray[np.float64] | None,
    ) -> NDArray[np.float64]:
        r"""The free joints' rows of ∂Δθ/∂θ under a prioritized stack's limits, shape (nf, nv).

        With the held set S, the scale s and the scaled level fixed, Δθ_F = J_F#(D·t − J·Δθ_S)
        (:func:`~clik_pin.reference.sns.saturate`), D = diag of the rows' scales (:func:`_row_scales`),
        and J_F# the stack's prioritized inverse on the free columns: its derivative is that of
        the levels' recursion (:func:`~clik_pin.reference.stack_derivative.prioritized_velocity_jacobian`)
        with ∂_i r = D·α·E e_i − (∂_i J)Δθ_S; −α J_F#·D·J when not ``exact``.
        """
        inverse = self.law.inverse
        assert isinstance(inverse, StackInverse)
        jacobian = kinematics.jacobian
        if result.level < 0 and result.scale == 0.0:  # no joint set follows any level: Δθ = Δθ_S
            return np.zeros((free.size, jacobian.shape[1]))
        row_scales = _row_scales(result, inverse.level_sizes)
        reduced = jacobian[:, free]
        if not exact:
            return -self.law.alpha * (plain_inverse.matrix(inverse, reduced) @ (row_scales[:, None] * jacobian))
        error_jacobian = self.law.exact_error_jacobian(kinematics, k)
        d_jacobian = self.law.jacobian_derivatives(kinematics) if jacobian_derivatives is None else jacobian_derivatives
        held_velocity = np.where(result.saturated, np.asarray(dtheta, dtype=float), 0.0)
        task = row_scales * self.law.task_vector(kinematics, k) - jacobian @ held_velocity
        d_task = row_scales[:, None] * (self.law.alpha * error_jacobian) - np.einsum(
            "imn,n->mi", d_jacobian, held_velocity
        )
        return prioritized_velocity_jacobian(inverse, reduced, task, d_jacobian[:, :, free], d_task)

    def step_limits(self) -> tuple[NDArray[np.bool_], float, NDArray[np.float64]]:
        """Joints held, task scale and scale per priority level of the step just made.

        The union and minima over Δθ[k] and the last Δθ[k+1]; the per-level scales, shape (L,),
        only for a stack with priorities (:meth:`Saturation.level_scales`), shape (0,) otherwise.
        """
        held = np.zeros(self.bounds.nv, dtype=bool)
        scale = 1.0
        levels = len(priority_level_sizes(self.law.inverse))
        level_scale = np.ones(levels)
        for result in (self._first, self._last[2] if self._last is not None else None):
            if result is not None:
                held |= result.limiting
                scale = min(scale, result.scale)
                if levels:
                    level_scale = np.minimum(level_scale, result.level_scales(levels))
        return held, scale, level_scale


class SaturatingIntegrator:
    """An integrator whose steps keep the joint limits: sets the law's box, then steps.

    Args:
        integrator: The integrator, built on a :class:`SaturatedLaw`.
        law: That law.

    Attributes:
        last_saturated: Joints held at a bound in the last step, shape (nv,).
        last_scale: Task scale of the last step.
        last_level_scale: A prioritized stack's scale per level in the last step, shape (L,);
            shape (0,) otherwise.
    """

    def __init__(self, integrator: Integrator, law: SaturatedLaw) -> None:
        if integrator.law is not law:
            raise InvalidArgument("the integrator must be built on the saturated law it is given with")
        self.integrator = integrator
        self.law = law
        self.dt = integrator.dt
        self.space = integrator.space
        self.last_saturated = np.zeros(law.bounds.nv, dtype=bool)
        self.last_scale = 1.0
        self.last_level_scale = np.ones(len(priority_level_sizes(law.law.inverse)))

    def step(self, q_k: NDArray[np.float64], k: int, kinematics: Kinematics | None = None) -> StepRecord:
        """θ[k+1] from θ[k], inside the limits (see :meth:`Integrator.step`).

        A kinematics pass at θ[k] already made (``kinematics``) is handed on.
        """
        self.law.begin_step(q_k, k)
        record = self.integrator.step(q_k, k, kinematics)
        self.last_saturated, self.last_scale, self.last_level_scale = self.law.step_limits()
        # The step's velocity is in the box up to round-off when the implicit equation was solved;
        # an unconverged (e.g. Newton) step may leave it: clip it back, so the limits hold anyway.
        space, dt = self.space, self.dt
        velocity = space.difference(q_k, record.q) / dt
        lower, upper = self.law.lower, self.law.upper
        excess = float(np.max(box_excess(velocity, lower, upper), initial=0.0)) * dt
        if excess > 0.0:
            if excess > CLIP_TOLERANCE:  # a real clip, not round-off: the clipped joints were held
                self.last_saturated = self.last_saturated | (velocity < lower) | (velocity > upper)
            record = record._replace(q=space.integrate(q_k, dt * np.clip(velocity, lower, upper)))
        if self.law.bounds.violation(record.q) > 0.0:
            record = record._replace(q=self.law.bounds.clip(record.q))
        return record


def _row_scales(result: Saturation, level_sizes: tuple[int, ...]) -> NDArray[np.float64]:
    """The scale of each row of t in a saturated step, shape (m,): each level's on its rows.

    The levels' scales are :meth:`~clik_pin.reference.sns.Saturation.level_scales` (1 above the scaled
    level, s on it and 0 below; s for all without one).
    """
    return np.repeat(result.level_scales(len(level_sizes)), level_sizes)

