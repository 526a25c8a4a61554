"""One CLIK step machine for runs and controllers: law, limits and integrator built in one place.

:func:`make_stepper` is what :func:`clik_pin.run` and :class:`clik_pin.ClikController` both
use, so the two take the same options with the same defaults (:mod:`clik_pin.defaults`) and a
controller loop over a path reproduces a run on it.

Joint limits (``limits``):
    ``"saturate"`` keeps them as constraints of each step (SNS, :mod:`clik_pin.saturation`);
    ``"clamp"`` clips θ after each ⊕ (:class:`clik_pin.limits.JointClamp`; the frame leaves
    the path while a joint sits on a bound); ``"off"`` ignores them. ``None`` or ``True`` means
    ``"saturate"`` when the model has finite position limits, else ``"off"``; ``False`` means
    ``"off"``; a :class:`~clik_pin.limits.JointLimits` saturates on those limits.
Velocity limits (``velocity_limits``):
    ``None`` (default) keeps the model's speed limits when the limits are saturated, and none
    otherwise; ``"model"`` keeps them; ``"off"`` keeps no speed limit; an array of
    shape (nv,) keeps those bounds [rad/s or m/s] (``inf`` for none). The model's speed limits
    are ``model.velocityLimit``, with :data:`~clik_pin.limits.DEFAULT_MAX_SPEED` (2π rad/s)
    for a joint it gives none (a continuous joint whose URDF says 0 or inf): every joint of a
    limited run has a bounded step, so a step the implicit solver did not converge (a Newton
    step can jump far) is clipped back into a box of at most that speed × T_s. A step faster
    than a speed limit, kept or not, is warned about (:mod:`clik_pin.status`). SNS needs the
    speed limits: without them, a task that the joints left free can only follow through a
    near-singular reduced Jacobian gets unbounded speeds instead of a scaled task.
Floating bases (``free_base``):
    A model whose root joint is a free-flyer or planar joint (humanoids, quadrupeds, mobile
    bases: :func:`~clik_pin.limits.floating_base`) has its base held by default: the base's
    tangent coordinates get a zero-width velocity box, which the SNS saturation keeps (also
    with ``limits="off"``: the box then bounds nothing else), so the base's configuration
    stays bit for bit and the task is followed by the joints. ``free_base=True`` lets the base
    move like a joint, within :data:`~clik_pin.limits.DEFAULT_MAX_SPEED` when limits are kept.
    ``limits="clamp"`` cannot hold a base (its velocity scaling would stop every joint) and is
    refused on a held base.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import ClikWarning, InvalidArgument, SingularJacobian
from clik_pin.integrators import StepRecord, get_method, make_solver
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.integrators.iteration import IterationRule
from clik_pin.integrators.methods import Method
from clik_pin.inverse import GeneralizedInverse, priority_level_sizes
from clik_pin.law_spec import LawSpec
from clik_pin.limits import FloatingBase, JointClamp, JointLimits, LimitLog, default_speed_limits, floating_base
from clik_pin.paths import DesiredPath
from clik_pin.result import Result, RunRecord
from clik_pin.saturation import VelocityBounds
from clik_pin.status import Gain, Tolerance, assess
from clik_pin.tasks import Task
from clik_pin.validation import as_vector

LIMIT_MODES = ("saturate", "clamp", "off")

LimitsSpec = bool | str | JointLimits | None


def limit_mode(limits: LimitsSpec, model_limits: JointLimits) -> str:
    """The mode of a ``limits`` option for a model whose own limits are ``model_limits`` (see the module docstring).

    Raises:
        InvalidArgument: For an unknown mode.
    """
    if limits is None or limits is True:
        return "saturate" if bool(np.any(model_limits.bounded)) else "off"
    if limits is False:
        return "off"
    if isinstance(limits, JointLimits):
        return "saturate"
    if isinstance(limits, str) and limits in LIMIT_MODES:
        return limits
    raise InvalidArgument(f"limits must be one of {LIMIT_MODES}, True/False/None or a JointLimits, got {limits!r}")


def speed_bounds(
    model: pin.Model, velocity_limits: npt.ArrayLike | str | None, mode: str
) -> NDArray[np.float64] | None:
    """The kept speed limits, shape (nv,) [rad/s or m/s], or ``None`` (see the module docstring).

    Raises:
        InvalidArgument: For another string or an array of the wrong shape.
    """
    if velocity_limits is None:
        return default_speed_limits(model) if mode == "saturate" else None
    if isinstance(velocity_limits, str):
        if velocity_limits == "off":
            return None
        if velocity_limits != "model":
            raise InvalidArgument(
                f"velocity_limits must be 'model', 'off' or an array of shape (nv,), got {velocity_limits!r}"
            )
        return default_speed_limits(model)
    speeds = as_vector(velocity_limits, "velocity_limits", model.nv)
    if np.any(~(speeds > 0)):
        raise InvalidArgument("velocity limits must be positive [rad/s]; drop a joint's limit with inf")
    return speeds


@dataclass
class Stepper:
    """A law, a method, a solver and the limits they keep: what a run's or a controller's core is built from.

    The compiled core steps it (:mod:`clik_pin.backend` reads these fields); the reference steps
    the same description plainly (:class:`clik_pin.reference.stepper.ReferenceStepper`).

    Attributes:
        law: The CLIK law's description (unconstrained; the limits wrap it): task, path, α, inverse.
        method: The integration method.
        solver: The implicit solver.
        mode: ``"saturate"``, ``"clamp"`` or ``"off"``.
        joint_limits: The position limits kept (``None`` with ``mode="off"``).
        max_speed: The speed limits kept, shape (nv,), or ``None`` (0 on a held base).
        model_limits: The model's own position limits (:meth:`JointLimits.from_model`), kept or not.
        clamp: The limits the steps keep by clamping θ after each ⊕ (:class:`JointClamp`): ``None``
            unless ``mode="clamp"``.
        bounds: The limits the steps keep as constraints (SNS): ``None`` unless ``mode="saturate"``
            or a base is held.
        base: The model's floating base, or ``None`` (see the module docstring).
        base_held: Whether the steps hold :attr:`base` (always ``False`` without one).
    """

    law: LawSpec
    method: Method
    solver: ImplicitSolver
    mode: str
    joint_limits: JointLimits | None
    max_speed: NDArray[np.float64] | None
    model_limits: JointLimits
    clamp: JointClamp | None
    bounds: VelocityBounds | None = None
    base: FloatingBase | None = None
    base_held: bool = False
    data: pin.Data | None = None  # the pin.Data the reference's law works in (None: its own)

    @functools.cached_property
    def v_of_q(self) -> NDArray[np.int64]:
        """Tangent index of each configuration index of a scalar joint (−1 elsewhere)."""
        model = self.law.task.model
        index = np.full(model.nq, -1, dtype=np.int64)
        for joint in list(model.joints)[1:]:
            if joint.nq == 1 and joint.nv == 1:
                index[joint.idx_q] = joint.idx_v
        return index

    def describe(self) -> dict[str, object]:
        """JSON-ready description of the limits."""
        return {
            "limits": self.mode,
            "velocity_limits": None if self.max_speed is None else self.max_speed.tolist(),
            "base": None if self.base is None else self.base.describe(self.base_held),
        }

    def held_coordinates(self) -> NDArray[np.bool_]:
        """The tangent coordinates the steps hold by choice (a held base), not by a limit, shape (nv,)."""
        held = np.zeros(self.law.task.model.nv, dtype=bool)
        if self.base is not None and self.base_held:
            held[self.base.v_index] = True
        return held


def make_stepper(
    task: Task,
    path: DesiredPath,
    *,
    alpha: float,
    method: str,
    theta: float | None = None,
    solver: str | ImplicitSolver = "fixed-point",
    iterations: str | int | IterationRule = "paper",
    inverse: GeneralizedInverse | None = None,
    limits: LimitsSpec = None,
    velocity_limits: npt.ArrayLike | str | None = None,
    data: pin.Data | None = None,
    free_base: bool = False,
) -> Stepper:
    """The law of ``task`` along ``path`` and the integrator of ``method``, keeping the limits.

    Args: as :func:`clik_pin.run` (``limits``, ``velocity_limits`` and ``free_base`` in the
    module docstring).

    Raises:
        InvalidArgument: For bad options, or ``limits="clamp"`` on a held floating base.
    """
    model = task.model
    model_limits = JointLimits.from_model(model)  # once: the mode, the limits kept, the crossing warning
    mode = limit_mode(limits, model_limits)
    speeds_given = velocity_limits is not None and not (isinstance(velocity_limits, str) and velocity_limits == "off")
    if mode == "off" and limits is None and speeds_given:
        mode = "saturate"  # speed limits only, on a model without position limits
    max_speed = speed_bounds(model, velocity_limits, mode)
    if mode == "off" and max_speed is not None:
        raise InvalidArgument("velocity_limits need the limits on; pass limits='saturate' (or 'clamp')")
    if not isinstance(free_base, (bool, np.bool_)):
        raise InvalidArgument(f"free_base must be True or False, got {free_base!r}")
    base = floating_base(model)
    hold = base is not None and not free_base
    if base is not None and hold and mode == "clamp":
        raise InvalidArgument(
            f"limits='clamp' cannot hold the floating base {base.joint!r} ({base.kind}): its velocity scaling "
            "would stop every joint; use limits='saturate' (the default), or free_base=True (--free-base) to let "
            "the base move"
        )
    method_obj = get_method(method, theta)
    law = LawSpec.make(task, path, alpha, inverse)
    solver_obj = solver if isinstance(solver, ImplicitSolver) else make_solver(solver, iterations)
    rule = getattr(solver_obj, "rule", None)
    if method_obj.implicit and rule is not None:  # checked before the core casts M = floor(5(1+α)) to an int
        rule.budget(float(alpha))
    joint_limits = limits if isinstance(limits, JointLimits) else model_limits
    if hold:
        assert base is not None
        max_speed = np.full(model.nv, np.inf) if max_speed is None else np.array(max_speed, dtype=float)
        max_speed[base.v_index] = 0.0
    bounds = None
    clamp = None
    if mode == "saturate" or hold:
        bounds = VelocityBounds(model, max_speed, limits=joint_limits, position=mode == "saturate")
    elif mode == "clamp":
        clamp = JointClamp.of(joint_limits, model.nv, velocity_limits=max_speed, dt=path.dt)
    kept_speed = None if mode == "off" else max_speed  # with limits off, the box holds only the base
    return Stepper(law, method_obj, solver_obj, mode, None if mode == "off" else joint_limits, kept_speed,
                   model_limits, clamp, bounds, base=base, base_held=hold, data=data)


class LimitRecorder:
    """Per step of a run, the joints held at a limit and the task scale.

    Filled from the core's per-step records (:meth:`fill_from_core`), or step by step by the
    reference (:meth:`clik_pin.reference.stepper.ReferenceStepper.recording`).

    Args:
        stepper: The run's stepper.
        n_steps: N.
        callback: The run's callback, called as ``callback(k, record)`` after each step (e.g. a
            progress bar).

    Attributes:
        saturated: Shape (N, nv).
        task_scale: Shape (N,).
        level_scale: A prioritized stack's scale per level under the SNS limits, shape (N, L);
            shape (N, 0) otherwise.
    """

    def __init__(
        self, stepper: Stepper, n_steps: int, callback: Callable[[int, StepRecord], None] | None = None
    ) -> None:
        self.stepper = stepper
        self.saturated = np.zeros((n_steps, stepper.law.task.model.nv), dtype=bool)
        self.task_scale = np.ones(n_steps)
        levels = len(priority_level_sizes(stepper.law.inverse)) if stepper.bounds is not None else 0
        self.level_scale = np.ones((n_steps, levels))
        self.callback = callback
        #: The clamp's summary log (``result.meta["limits"]``), with ``mode="clamp"``.
        clamping = stepper.mode == "clamp" and stepper.joint_limits is not None
        self.log = LimitLog(names=stepper.joint_limits.names) if clamping and stepper.joint_limits else None

    def fill_from_core(self, records: dict[str, Any]) -> None:
        """The per-step records of a run on the compiled core.

        Those of a saturated run (``saturated`` (K, nv), ``scale`` (K,)) or a clamped one
        (``clamped`` (K, nq), ``scale`` (K,)); nothing without limits.
        """
        scale = np.asarray(records.get("scale", np.zeros(0)), dtype=float)
        if "saturated" in records:
            held = np.asarray(records["saturated"], dtype=bool)
            steps = min(held.shape[0], self.saturated.shape[0])
            self.saturated[:steps] = held[:steps]
            self.task_scale[:steps] = scale[:steps]
            level_scale = np.asarray(records.get("level_scale", np.zeros((0, 0))), dtype=float)
            if self.level_scale.shape[1] and level_scale.size:
                self.level_scale[:steps] = level_scale[:steps]
            return
        clamped = np.asarray(records.get("clamped", np.zeros((0, 0))), dtype=bool)
        if not clamped.size:  # a run without limits
            return
        v_of_q = self.stepper.v_of_q
        for k in range(min(clamped.shape[0], self.saturated.shape[0])):
            columns = v_of_q[np.flatnonzero(clamped[k])]
            self.saturated[k, columns[columns >= 0]] = True
            self.task_scale[k] = scale[k]


def judge(
    result: Result | RunRecord,
    stepper: Stepper,
    recorder: LimitRecorder | None,
    *,
    tolerance: Tolerance | float | tuple[float, float] | None = None,
    warn: bool = True,
    measures: NDArray[np.float64] | None = None,
) -> Result:
    """The run's one :class:`~clik_pin.result.Result`: its records with status, warnings and limit records.

    The verdict is :mod:`clik_pin.status`'s, from the trajectory.

    Args:
        result: The run's records (an engine's :class:`~clik_pin.result.RunRecord`, or a result).
        stepper: The stepper that made it.
        recorder: The limit records of the run (``None`` if not recorded).
        tolerance: Per-unit tolerance (see :class:`~clik_pin.status.Tolerance`).
        warn: Whether to issue each warning as a :class:`~clik_pin.exceptions.ClikWarning` too.
        measures: σ_min/σ_max of the task Jacobian at each row of ``result.q``, if the run
            recorded them (the compiled core does); computed from ``result.q`` otherwise.
    """
    task = stepper.law.task
    steps = result.n_steps
    tolerance_obj = Tolerance.parse(tolerance)
    limited = stepper.mode != "off" and recorder is not None
    saturated = recorder.saturated[:steps].copy() if limited and recorder is not None else None
    if saturated is not None:
        saturated[:, stepper.held_coordinates()] = False  # a held base is a choice, not a limit
    task_scale = recorder.task_scale[:steps].copy() if limited and recorder is not None else None
    level_scale = recorder.level_scale[:steps].copy() if limited and recorder is not None else None
    singular_stop = bool(result.stop_reason) and result.stop_reason.startswith(SingularJacobian.MESSAGE_START)
    solver_name = str(getattr(stepper.solver, "name", "fixed-point"))
    gain = Gain(float(stepper.law.alpha), stepper.method.name, float(stepper.method.weight),
                bool(stepper.method.implicit), solver_name)
    base = stepper.base
    verdict = assess(
        task, result.q, result.error, stepper.law.path.dt,
        stopped=result.stop_reason,
        stopped_singular=singular_stop,
        stop_step=result.stop_step,
        tolerance=tolerance_obj,
        max_speed=stepper.max_speed, saturated=saturated, task_scale=task_scale, level_scale=level_scale,
        unkept_limits=_unkept_limits(stepper),
        limits_moved_path=stepper.mode == "clamp" and saturated is not None and bool(saturated.any()),
        measures=measures,
        converged=result.converged if stepper.method.implicit else None,
        residual=result.residual,
        gain=gain,
        inverse=str(stepper.law.inverse.describe().get("inverse", "")),
        kept_limits=stepper.joint_limits,
        target=np.asarray(stepper.law.path.x_d[-1]),
        reach_from=None if base is not None and not stepper.base_held else (
            0 if base is None else int(base.q_index[-1]) + 1),
    )
    if warn:
        issue_warnings(verdict.warnings, stacklevel=4)  # judge -> run -> the caller of run
    nv = task.model.nv
    return Result(
        **{name: getattr(result, name) for name in RunRecord._fields if name not in ("params", "diverged")},
        params={**result.params, "tolerance": tolerance_obj.describe()},
        diverged=result.diverged and not singular_stop,  # a singular stop is singular, not a divergence
        status=verdict.status,
        warnings=verdict.warnings,
        saturated=saturated if saturated is not None else np.zeros((steps, nv), dtype=bool),
        task_scale=task_scale if task_scale is not None else np.ones(steps),
        level_scale=level_scale,
    )


def issue_warnings(items: tuple[dict[str, object], ...], stacklevel: int = 2) -> None:
    """Issue a result's warnings (``Result.warnings``) as :class:`~clik_pin.exceptions.ClikWarning`.

    Args:
        items: The warnings, ``{"step", "kind", "message"}`` each.
        stacklevel: As :func:`warnings.warn`, from this function's frame: 2 names its caller, 3 the caller's caller.
    """
    for item in items:
        step = "" if item["step"] is None else f" (k={item['step']})"
        warnings.warn(f"{item['kind']}{step}: {item['message']}", ClikWarning, stacklevel=stacklevel)


def _unkept_limits(stepper: Stepper) -> JointLimits | None:
    """The model's position limits when the run did not keep them (for the crossing warning)."""
    if stepper.mode != "off":
        return None
    limits = stepper.model_limits
    return limits if bool(np.any(limits.bounded)) else None
