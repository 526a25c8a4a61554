"""A run's step description, stepped plainly: the reference law and integrator of a :class:`~clik_pin.stepping.Stepper`.

:func:`clik_pin.stepping.make_stepper` describes what a run or a controller steps (law, method,
solver, limits), and the core steps it. :class:`ReferenceStepper` builds the reference's law
(:class:`clik_pin.reference.law.ClikLaw`) and integrator (:class:`~clik_pin.reference.integrator.Integrator`,
under the SNS limits a :class:`~clik_pin.reference.saturated.SaturatingIntegrator`) of the same
description, and records what the limits did in each step as the core does
(:class:`clik_pin.stepping.LimitRecorder`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clik_pin.integrators import PinocchioSpace, StepRecord
from clik_pin.reference.clamp import LimitedSpace
from clik_pin.reference.integrator import Integrator
from clik_pin.reference.law import ClikLaw
from clik_pin.reference.saturated import SaturatedLaw, SaturatingIntegrator
from clik_pin.stepping import LimitRecorder, Stepper


class ReferenceStepper:
    """θ[k] → θ[k+1] of a :class:`~clik_pin.stepping.Stepper`'s description, on the reference numerics.

    Args:
        stepper: The description (a run's ``prepare_run(...).stepper``, a controller's ``stepper``).

    Attributes:
        stepper: The description.
        law: The reference law of ``stepper.law`` (its ``path`` may be replaced between steps).
        space: The configuration space the steps move on: the model's, clamped
            (:class:`~clik_pin.reference.clamp.LimitedSpace`) when the description clamps.
        integrator: The plain integrator on :attr:`law`, saturating when the description keeps
            limits as constraints (``stepper.bounds``).
    """

    def __init__(self, stepper: Stepper) -> None:
        self.stepper = stepper
        self.law = ClikLaw.of(stepper.law, stepper.data)
        dt = stepper.law.path.dt
        model_space = PinocchioSpace(stepper.law.task.model)
        self.space: PinocchioSpace | LimitedSpace = (
            model_space if stepper.clamp is None else LimitedSpace(model_space, stepper.clamp))
        self.integrator: Integrator | SaturatingIntegrator
        if stepper.bounds is None:
            self.integrator = Integrator(stepper.method, self.law, self.space, dt, solver=stepper.solver)
        else:
            saturated = SaturatedLaw(self.law, stepper.bounds, dt)
            self.integrator = SaturatingIntegrator(
                Integrator(stepper.method, saturated, self.space, dt, solver=stepper.solver), saturated
            )

    def step(self, q_k: NDArray[np.float64], k: int, kinematics: Any = None) -> StepRecord:
        """θ[k+1] from θ[k] (:meth:`Integrator.step`; ``kinematics`` at θ[k] if already made)."""
        return self.integrator.step(q_k, k, kinematics)

    def last_limits(self) -> tuple[NDArray[np.bool_] | None, float]:
        """Joints held at a bound and task scale of the last step; ``(None, 1.0)`` without limits.

        With ``mode="clamp"`` the joints are those clipped after ⊕ and the scale is the
        velocity scaling of the step.
        """
        if isinstance(self.integrator, SaturatingIntegrator):
            return self.integrator.last_saturated, self.integrator.last_scale
        space = self.space
        if isinstance(space, LimitedSpace):
            held = np.zeros(self.stepper.law.task.model.nv, dtype=bool)
            held[self.stepper.v_of_q[space.last_clamped]] = True
            return held, space.last_scale
        return None, 1.0

    def recording(self, recorder: LimitRecorder) -> Callable[[int, StepRecord], None]:
        """A run callback that records each step's limits into ``recorder``, then calls its callback."""

        def record(k: int, step: StepRecord) -> None:
            held, scale = self.last_limits()
            if held is not None:
                recorder.saturated[k] = held
                recorder.task_scale[k] = scale
            if recorder.level_scale.shape[1] and isinstance(self.integrator, SaturatingIntegrator):
                recorder.level_scale[k] = self.integrator.last_level_scale
            space = self.space
            if recorder.log is not None and isinstance(space, LimitedSpace):
                recorder.log.note(k, space.last_clamped, space.last_scale)  # the ⊕ that made θ[k+1]
            if recorder.callback is not None:
                recorder.callback(k, step)

        return record
