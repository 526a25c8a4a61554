"""Whether a run followed its path: the status and warnings of a result.

A run is judged after it ends, from its trajectory (so the core and the reference are judged the same way):

Status (one of :data:`STATUSES`), the first of these that holds:
    ``diverged``
        the stop rule ended the run (values became non-finite or exploded), or joints ran away:
        a step moved a joint more than :data:`RUNAWAY_FACTOR` × its speed limit before the run
        came near a singularity;
    ``singular``
        the run stopped at a singular task Jacobian (a stop, not a divergence: the result's
        ``diverged`` is false);
    ``limited``
        it left its path from a start with joints on their limits, while the limits acted (the
        saturation holds those joints: the limits, not a singularity, are the cause);
    ``not-converged``
        some implicit step did not converge (the trajectory from there is not the method's),
        whether or not the path was kept; unless the run left its path near a singularity with
        the gain inside the method's bound (:meth:`Gain.bound`), when the singularity is the cause;
    ``singular``
        it left its path (see below) while the Jacobian's relative measure was below
        :data:`NEAR_SINGULAR` at some step;
    ``limited``
        it left its path while the joint limits scaled the task down (task scale s < 1) or
        clamped a joint (``limits="clamp"``);
    ``missed``
        it left its path for another reason;
    ``ok``
        none of these.

    A run *left its path* when its final error exceeds the tolerance, or when its error,
    once within the tolerance, rose above it again. Every run is judged so, the paper's
    scenarios too: their large errors are the point, so most of them are ``missed``, and only
    ``clik-pin run``'s exit code makes an exception of that (:mod:`clik_pin.cli.run`).

Tolerance (:class:`Tolerance`):
    per task unit, on the norm of the error's axes of that unit: linear axes [m] at most
    1e-3 (a millimetre), angular axes [rad] at most 1e-2 (0.57°); axes of user tasks, whose
    unit is not known, count as linear.

Relative singular measure:
    σ_min/σ_max of the task Jacobian J(θ) (the inverse of its condition number), in [0, 1]:
    below :data:`NEAR_SINGULAR` = 0.01 a task velocity along the weakest direction needs a
    hundred times the joint speed of one along the strongest. Home postures of the tested
    arms are at 0.07-0.13 for a pose task and 0.25-0.45 for a position task.

Warnings (each ``{"step": int | None, "kind": str, "message": str}``, kinds in
:data:`WARNING_KINDS`): α·T_s past the method's bound (``gain``); a near-singular start; the
first step of each near-singular stretch; a start off the path (``missed`` at step 0, which alone
does not change the status); the first step at which a joint moved more than its velocity limit
× T_s (the model's ``velocityLimit``, or :data:`DEFAULT_MAX_SPEED` where the model gives none or
the run kept none), and whether joints ran away; what the joint limits did, a start on them, or
the first step beyond a limit the run did not keep; the implicit steps that did not converge
(``not-converged``: how many, the first, the largest residual); the step a singular stop could not
make and its cause (``stopped``); a target out of reach (``out-of-reach``, with the distances);
the missed path. Advice the run already followed (a damped inverse) is not repeated.

When a run leaves its path near a singularity and under limits at once, ``singular`` wins:
near a singularity every speed bound scales the task, so the scale says less than the measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.backend import task_kinematics
from clik_pin.exceptions import InvalidArgument
from clik_pin.limits import DEFAULT_MAX_SPEED, JointLimits, default_speed_limits  # noqa: F401 - re-exported
from clik_pin.result import STATUSES
from clik_pin.tasks import Task, TaskStack

WARNING_KINDS = (
    "gain", "near-singular-start", "near-singular", "joint-speed", "limit", "not-converged", "stopped",
    "out-of-reach", "missed",
)

#: Below this σ_min/σ_max of the task Jacobian, a configuration counts as near singular.
NEAR_SINGULAR = 1e-2  # [-]
#: A joint step counts as too fast beyond this relative slack over its bound (round-off).
SPEED_SLACK = 1e-9  # [-]
#: A step faster than this many times a joint's speed limit, away from singularities, means divergence.
RUNAWAY_FACTOR = 100.0  # [-]
#: An end posture below this σ_min/σ_max counts as stretched for the out-of-reach check.
STRETCHED = 0.05  # [-]
#: The remaining error counts as straight out from the arm's first joint above this cosine.
RADIAL = 0.9  # [-]
#: At most this many near-singular stretches are reported one by one.
MAX_SINGULAR_WARNINGS = 5
#: A warning names the first step whose value is within this of the run's worst (minimum): two
#: steps that tie up to round-off must not swap between the core and the reference.
WORST_TIE = 1e-12  # [-]

__all__ = ["NEAR_SINGULAR", "STATUSES", "WARNING_KINDS", "Assessment", "Tolerance", "assess"]


@dataclass(frozen=True)
class Tolerance:
    """How far from its path a run may end, per task unit.

    Attributes:
        linear: Largest norm of the linear error axes [m] (and of user-task axes).
        angular: Largest norm of the angular error axes [rad].
    """

    linear: float = 1e-3
    angular: float = 1e-2

    def __post_init__(self) -> None:
        for name in ("linear", "angular"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0 and math.isfinite(value)):
                raise InvalidArgument(f"the {name} tolerance must be a positive number, got {value!r}")

    @classmethod
    def parse(cls, value: Tolerance | float | tuple[float, float] | list[float] | None) -> Tolerance:
        """A tolerance from one number (both units), a (linear [m], angular [rad]) pair, or ``None`` (defaults).

        Raises:
            InvalidArgument: For anything else.
        """
        if value is None:
            return cls()
        if isinstance(value, Tolerance):
            return value
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return cls(float(value), float(value))
        if isinstance(value, (tuple, list)) and len(value) in (1, 2):
            numbers = [float(item) for item in value]
            return cls(numbers[0], numbers[-1])
        raise InvalidArgument(f"tolerance must be a number or a (linear [m], angular [rad]) pair, got {value!r}")

    def describe(self) -> dict[str, float]:
        """JSON-ready form."""
        return {"linear": self.linear, "angular": self.angular}


def axis_units(task: Task) -> tuple[str, ...]:
    """The unit of each error axis of ``task``: ``"m"``, ``"rad"`` or ``""`` (unknown, user tasks).

    The task says (:attr:`clik_pin.tasks.Task.axis_units`, the kept rows for a mask); a task
    that does not know them (``None``) gets ``""`` on every axis.
    """
    units = task.axis_units
    return tuple(units) if units is not None else ("",) * task.dim


def row_norms(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """‖row‖₂ of each row of ``values`` (K, d), shape (K,): ``np.linalg.norm(values, axis=1)``, bit for bit.

    For d < 8 numpy sums each row's squares in order, which a sum over the columns repeats at a
    third of the cost (its reduction along a short axis is slow); from 8 columns numpy sums pairwise.
    """
    columns = values.shape[1]
    if not 0 < columns < 8:
        return np.linalg.norm(values, axis=1)
    squares = values[:, 0] * values[:, 0]
    for j in range(1, columns):
        squares += values[:, j] * values[:, j]
    return np.sqrt(squares)


def off_path(error: NDArray[np.float64], units: tuple[str, ...], tolerance: Tolerance) -> NDArray[np.bool_]:
    """Which rows of ``error`` (shape (K+1, dim)) are outside the tolerance, shape (K+1,)."""
    angular = np.array([unit == "rad" for unit in units], dtype=bool)
    if not angular.any():  # one unit (a position task's): the rows' norms as they are
        with np.errstate(invalid="ignore"):
            return ~(row_norms(error) <= tolerance.linear)
    outside = np.zeros(error.shape[0], dtype=bool)
    with np.errstate(invalid="ignore"):
        if np.any(~angular):
            outside |= ~(row_norms(error[:, ~angular]) <= tolerance.linear)
        if np.any(angular):
            outside |= ~(row_norms(error[:, angular]) <= tolerance.angular)
    return outside


def relative_singular_measures(task: Task, q: NDArray[np.float64], data: pin.Data | None = None) -> NDArray[np.float64]:
    """σ_min/σ_max of the task Jacobian at each row of ``q`` (shape (K+1, nq)), shape (K+1,).

    One kinematics pass per row; the singular values of all Jacobians in one batched call.
    Rows with non-finite values give NaN.
    """
    data = task.model.createData() if data is None else data
    rows = q.shape[0]
    jacobians = np.zeros((rows, task.dim, task.model.nv))
    finite = np.all(np.isfinite(q), axis=1)
    for k in np.flatnonzero(finite):
        jacobians[k] = task.kinematics(data, q[k])[1]
    measures = np.full(rows, math.nan)
    if finite.any():
        values = np.linalg.svd(jacobians[finite], compute_uv=False)
        largest = values[:, 0]
        with np.errstate(invalid="ignore", divide="ignore"):
            measures[finite] = np.where(largest > 0, values[:, -1] / largest, 0.0)
    return measures


def speed_limits(model: pin.Model) -> NDArray[np.float64]:
    """The model's ``velocityLimit``, with :data:`DEFAULT_MAX_SPEED` where it gives none, shape (nv,)."""
    return default_speed_limits(model)


def joint_names(model: pin.Model) -> tuple[str, ...]:
    """The joint name of each tangent coordinate, length nv."""
    names = [""] * model.nv
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        for offset in range(joint.nv):
            names[joint.idx_v + offset] = model.names[joint_id]
    return tuple(names)


@dataclass(frozen=True)
class Assessment:
    """The verdict on a run.

    Attributes:
        status: One of :data:`STATUSES`.
        warnings: The warnings, in step order (``None`` steps last).
        final_error: ‖e[K]‖₂ [task unit].
        max_error: max_k ‖e[k]‖₂ [task unit].
    """

    status: str
    warnings: tuple[dict[str, object], ...]
    final_error: float
    max_error: float


@dataclass(frozen=True)
class Gain:
    """What the verdict needs of a run's method to name a gain past its bound.

    Attributes:
        alpha: α [1/s].
        method: The method's name (``"ee"``, ``"et"``, ``"ie"``, ``"it"``, ``"theta"``).
        weight: ϑ.
        implicit: Whether Δθ[k+1] is solved for.
        solver: The implicit solver's name (``"fixed-point"``, ``"newton"``, ...).
    """

    alpha: float
    method: str
    weight: float
    implicit: bool
    solver: str = "fixed-point"

    def bound(self, dt: float) -> tuple[float, str] | None:
        """The largest α·T_s the method keeps (stability or contraction) and why, or ``None`` (no bound).

        On the linearised error dynamics ė = −α·e (the law's own at a regular posture):
        explicit Euler and the explicit trapezoid (Heun) are stable for α·T_s < 2; an implicit
        method's fixed-point iteration (Algorithm 1) contracts for α·T_s·ϑ < 1 (the leading term
        of Theorem 1's bound, 1/(T_s·ϑ)), so IE needs α·T_s < 1 and IT α·T_s < 2; Newton solves
        the step at any gain, and the ϑ-method is then stable for ϑ ≥ ½ at every α·T_s and
        for α·T_s < 2/(1 − 2ϑ) below.
        """
        del dt  # the bound is on the product α·T_s
        if not self.implicit or self.weight == 0.0:  # ϑ = 0: Δθ[k+1] has no weight, explicit Euler's step
            return 2.0, "the explicit method's stability bound α·T_s < 2"
        if self.solver == "fixed-point":
            return 1.0 / self.weight, f"the fixed-point iteration's contraction bound α·T_s·ϑ < 1 (ϑ = {self.weight:g})"
        if self.weight >= 0.5:
            return None
        why = f"the ϑ-method's stability bound α·T_s < 2/(1 − 2ϑ) (ϑ = {self.weight:g})"
        return 2.0 / (1.0 - 2.0 * self.weight), why

    def past_bound(self, dt: float) -> str:
        """A sentence naming α·T_s against the method's bound when it is past it, else ``""``."""
        bound = self.bound(dt)
        if bound is None or self.alpha * dt < bound[0]:
            return ""
        limit, why = bound
        fix = "--alpha, --dt" if self.solver != "fixed-point" or not self.implicit else "--alpha, --dt, --solver newton"
        return (
            f"α·T_s = {self.alpha:g}·{dt:g} s = {self.alpha * dt:.3g} is past {limit:.3g}, {why} of {self.method}: "
            f"take α < {limit / dt:.3g} 1/s at T_s = {dt:g} s, or a smaller T_s ({fix})"
        )


def assess(
    task: Task,
    q: NDArray[np.float64],
    error: NDArray[np.float64],
    dt: float,
    *,
    stopped: str = "",
    stopped_singular: bool = False,
    stop_step: int | None = None,
    tolerance: Tolerance | None = None,
    max_speed: NDArray[np.float64] | None = None,
    saturated: NDArray[np.bool_] | None = None,
    task_scale: NDArray[np.float64] | None = None,
    level_scale: NDArray[np.float64] | None = None,
    measures: NDArray[np.float64] | None = None,
    unkept_limits: JointLimits | None = None,
    limits_moved_path: bool = False,
    converged: NDArray[np.bool_] | None = None,
    residual: NDArray[np.float64] | None = None,
    gain: Gain | None = None,
    inverse: str = "minimum-norm",
    kept_limits: JointLimits | None = None,
    target: NDArray[np.float64] | None = None,
    reach_from: int | None = 0,
) -> Assessment:
    """Status and warnings of a run (see the module docstring for the rules).

    Args:
        task: The run's task (its model gives joint names and speed limits).
        q: θ[0..K], shape (K+1, nq).
        error: e[0..K], shape (K+1, dim).
        dt: T_s [s].
        stopped: Why the run stopped early (``""`` if it did not).
        stopped_singular: Whether it stopped at a singular Jacobian.
        stop_step: The step it stopped in (the one from θ[k] that could not be made), if known.
        tolerance: Per-unit tolerance; :class:`Tolerance` defaults.
        max_speed: Speed bound per tangent coordinate, shape (nv,); :func:`speed_limits` by
            default, and where it is ``inf`` (a bound not kept is still warned about).
        saturated: Joints held at a bound per step, shape (K, nv), if limits were kept.
        task_scale: Task scale per step, shape (K,), if limits were kept.
        level_scale: A prioritized stack's scale per level and step, shape (K, L), if kept (the
            warning of a scaled task then names the lowest scale of each level).
        measures: σ_min/σ_max per row of ``q``, if already computed.
        unkept_limits: Position limits the run did not keep: crossing them is warned about.
        limits_moved_path: Whether the limits changed the motion without a task scale (a
            clamp): leaving the path then counts as ``limited``.
        converged: Whether each implicit step converged, shape (K,) (``None``: all did).
        residual: The final residual of each step's implicit equation, shape (K,).
        gain: The method and gain, to name α·T_s past the method's bound.
        inverse: The generalized inverse's name (its advice is not repeated to a run that took it).
        kept_limits: The position limits the run kept (a start on them is said so).
        target: x_d[N], the path's end value, for the out-of-reach check.
        reach_from: Configuration index from which the frame's chain counts for the reach
            check (past a held base), or ``None`` to skip it (a free base reaches anywhere).

    Returns:
        The assessment.
    """
    model = task.model
    tolerance = tolerance or Tolerance()
    names = joint_names(model)
    warnings: list[dict[str, object]] = []
    norms = row_norms(error) if error.size else np.zeros(error.shape[0])
    final_error = float(norms[-1]) if norms.size else math.nan
    max_error = float(np.max(norms)) if norms.size else math.nan
    past_bound = gain.past_bound(dt) if gain is not None else ""
    if past_bound:
        warnings.append(_warning(0, "gain", past_bound))

    measures = relative_singular_measures(task, q) if measures is None else measures
    near = measures < NEAR_SINGULAR
    damped = inverse != "minimum-norm"
    if near.size and near[0]:
        advice = "choose another start posture (q0=..., --q0)"
        if not damped:
            advice += " or a damped inverse (inverse=SingularityRobust(), --inverse singularity-robust)"
        warnings.append(_warning(0, "near-singular-start", (
            f"the task Jacobian at the start posture is near singular (σ_min/σ_max = {measures[0]:.2g} < "
            f"{NEAR_SINGULAR:g}): the arm cannot follow the path from there; {advice}"
        )))
    warnings += _singular_stretches(near, measures)
    speeds = speed_limits(model) if max_speed is None else np.where(np.isinf(max_speed), speed_limits(model), max_speed)
    speed_warnings, runaway = _speed_warnings(model, q, dt, speeds, names, near)
    warnings += speed_warnings
    if saturated is not None and task_scale is not None:
        warnings += _limit_warnings(saturated, task_scale, names, clamped=limits_moved_path, level_scale=level_scale)
    if unkept_limits is not None:
        warnings += _crossed_limits(unkept_limits, q)
    on_limits = _joints_on_limits(q[0], kept_limits) if q.size else []
    limits_acted = saturated is not None and bool(np.any(saturated))
    if on_limits and not stopped_singular and (limits_acted or _any_scaled(task_scale, limits_moved_path)):
        joints = f"{len(on_limits)} joints on their limits" if len(on_limits) > 1 else "a joint on its limit"
        warnings.append(_warning(0, "limit", (
            f"the start has {joints} ({', '.join(on_limits)}): the saturation holds them there while the task "
            "pushes past, and the other joints follow the task alone; start inside the limits (--q0)"
        )))
    unsolved = _convergence_warning(converged, residual, past_bound, gain)
    warnings += unsolved
    if stopped_singular:
        warnings.append(_singular_stop(stopped, stop_step, q, kept_limits, past_bound, damped))

    scaled = _any_scaled(task_scale, limits_moved_path)
    status = _status(
        error, task, tolerance, stopped, stopped_singular, near, scaled, warnings, final_error, max_error,
        runaway=runaway, unsolved=bool(unsolved), past_bound=bool(past_bound),
        start_on_limits=bool(on_limits) and (scaled or limits_acted),
    )
    if status != "ok" and reach_from is not None and target is not None:
        warnings += _out_of_reach(task, q, np.asarray(target, dtype=float), measures, reach_from)
    ordered = sorted(warnings, key=lambda item: (item["step"] is None, item["step"] or 0, item["kind"] == "missed"))
    return Assessment(status, tuple(ordered), final_error, max_error)


def _status(
    error: NDArray[np.float64],
    task: Task,
    tolerance: Tolerance,
    stopped: str,
    stopped_singular: bool,
    near: NDArray[np.bool_],
    scaled: bool,
    warnings: list[dict[str, object]],
    final_error: float,
    max_error: float,
    *,
    runaway: bool = False,
    unsolved: bool = False,
    past_bound: bool = False,
    start_on_limits: bool = False,
) -> str:
    """The status (module docstring), appending the ``missed`` warning when the path was left."""
    if runaway or (stopped and not stopped_singular):
        return "diverged"
    if stopped_singular:
        return "singular"
    if not error.size:
        return "not-converged" if unsolved else "ok"
    outside = off_path(error, axis_units(task), tolerance)
    if outside[0]:
        warnings.append(_warning(0, "missed", (
            f"the run starts off its path: ‖e[0]‖ = {float(np.linalg.norm(error[0])):.3g} (tolerance "
            f"{tolerance.linear:g} m / {tolerance.angular:g} rad); give a q0 on the path (q0=..., --q0) unless "
            "converging onto it is meant"
        )))
    inside = np.flatnonzero(~outside)
    left_at: int | None = None
    if outside[-1]:
        left_at = len(outside) - 1
    elif inside.size:
        rose = np.flatnonzero(outside[inside[0]:])
        left_at = int(inside[0] + rose[0]) if rose.size else None
    if left_at is None:
        return "not-converged" if unsolved else "ok"
    bound = f"{tolerance.linear:g} m / {tolerance.angular:g} rad"
    if outside[-1]:
        message = (f"the run ended off its path: final ‖e‖ = {final_error:.3g} (max {max_error:.3g}), tolerance "
                   f"{bound}{tasks_off_path(error[-1], task, tolerance)}")
        warnings.append(_warning(len(outside) - 1, "missed", message))
    else:
        norms = row_norms(error)
        message = (
            f"the run left its path at k={left_at} (‖e‖ up to {float(np.max(norms[left_at:])):.3g}, tolerance "
            f"{bound}) and ended at ‖e‖ = {final_error:.3g}{tasks_off_path(error[left_at], task, tolerance)}"
        )
        warnings.append(_warning(left_at, "missed", message))
    if start_on_limits and not past_bound:  # the limits held the start: they, not a singularity, are the cause
        return "limited"
    if unsolved and (past_bound or not np.any(near)):
        return "not-converged"
    if np.any(near):
        return "singular"
    if scaled:
        return "limited"
    return "missed"


def tasks_off_path(error: NDArray[np.float64], task: Task, tolerance: Tolerance) -> str:
    """Which tasks of a stack are outside the tolerance in one error row (shape (dim,)), in their units.

    E.g. ``"; off their path: left_hand 0.0021 m, grasp 0.013 rad"``; ``""`` for a single task or
    when every task of the stack is inside (then only their combination is outside).
    """
    if not isinstance(task, TaskStack):
        return ""
    parts = []
    for member in task.members:
        units = axis_units(member.task)
        rows = error[member.rows]
        angular = np.array([unit == "rad" for unit in units], dtype=bool)
        for mask, bound, unit in ((~angular, tolerance.linear, "m"), (angular, tolerance.angular, "rad")):
            if np.any(mask):
                norm = float(np.linalg.norm(rows[mask]))
                if not norm <= bound:
                    parts.append(f"{member.name} {norm:.3g} {unit}")
    return "; off their path: " + ", ".join(parts) if parts else ""


def _any_scaled(task_scale: NDArray[np.float64] | None, clamped: bool) -> bool:
    """Whether the limits changed the motion's task: a task scale below 1 at some step, or a clamp."""
    return clamped or (task_scale is not None and task_scale.size > 0 and float(np.min(task_scale)) < 1.0)


def _warning(step: int | None, kind: str, message: str) -> dict[str, object]:
    return {"step": step, "kind": kind, "message": message}


def _singular_stretches(near: NDArray[np.bool_], measures: NDArray[np.float64]) -> list[dict[str, object]]:
    """One warning per stretch of near-singular steps after the start."""
    if not near.any():
        return []
    flags = near.astype(np.int8)
    starts = np.flatnonzero(np.diff(np.r_[0, flags]) == 1)
    ends = np.flatnonzero(np.diff(np.r_[flags, 0]) == -1)
    warnings = []
    for count, (start, end) in enumerate(zip(starts, ends, strict=True)):
        if start == 0:
            continue  # the start posture has its own warning
        if count >= MAX_SINGULAR_WARNINGS:
            rest = f"... and {len(starts) - count} more near-singular stretches"
            warnings.append(_warning(int(start), "near-singular", rest))
            break
        worst = int(start + _first_near_minimum(measures[start:end + 1]))
        warnings.append(_warning(int(start), "near-singular", (
            f"the task Jacobian is near singular from k={start} to k={end} (σ_min/σ_max down to "
            f"{measures[worst]:.2g} at k={worst}, threshold {NEAR_SINGULAR:g}): joint speeds grow without bound there"
        )))
    return warnings


def _first_near_minimum(values: NDArray[np.float64]) -> int:
    """Index of the first value within :data:`WORST_TIE` of the minimum (NaNs ignored; one value at least)."""
    smallest = np.nanmin(values)
    return int(np.flatnonzero(values <= smallest + WORST_TIE * max(1.0, abs(smallest)))[0])


def joint_steps(model: pin.Model, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """θ[k+1] ⊖ θ[k] for each step of a trajectory ``q`` (K+1, nq), shape (K, nv).

    One subtraction for a model of scalar joints only (revolute, prismatic: ⊖ is θ₁ − θ₀ there,
    as ``pin.difference`` computes it); ``pin.difference`` step by step otherwise.
    """
    if all(joint.nq == 1 and joint.nv == 1 for joint in list(model.joints)[1:]):
        return np.diff(q, axis=0)
    return np.array([pin.difference(model, q[k], q[k + 1]) for k in range(q.shape[0] - 1)]).reshape(-1, model.nv)


def _speed_warnings(
    model: pin.Model,
    q: NDArray[np.float64],
    dt: float,
    max_speed: NDArray[np.float64],
    names: tuple[str, ...],
    near: NDArray[np.bool_] | None = None,
) -> tuple[list[dict[str, object]], bool]:
    """The warning at the first step where a joint moved more than its speed limit × T_s, and whether speeds ran away.

    Speeds run away when a step moves a joint more than :data:`RUNAWAY_FACTOR` × its limit
    before the run came near a singularity (after one, speeds grow by the singularity, and
    the status says ``singular``). A limit of 0 (a held base) allows no motion at all.
    """
    if q.shape[0] < 2:
        return [], False
    steps = np.abs(joint_steps(model, q))
    allowed = max_speed * dt
    with np.errstate(invalid="ignore"):
        within = steps <= allowed * (1.0 + SPEED_SLACK)  # False for a NaN step: too fast below
        if within.all():  # the usual case: no step too fast
            return [], False
        too_fast = ~within
    rows = np.flatnonzero(np.any(too_fast, axis=1))
    if not rows.size:  # no step too fast, so none ran away (that is RUNAWAY_FACTOR times too fast)
        return [], False
    with np.errstate(invalid="ignore", divide="ignore"):
        ratios = np.where(allowed > 0, steps / allowed, np.where(steps > 0, np.inf, 0.0))
    k = int(rows[0])
    joint = int(np.nanargmax(np.where(too_fast[k], ratios[k], -np.inf)))
    worst = np.unravel_index(int(np.nanargmax(np.where(too_fast, ratios, -np.inf))), ratios.shape)
    wild = np.any(~(ratios <= RUNAWAY_FACTOR), axis=1)
    if wild.any() and near is not None and near.size == q.shape[0]:
        first_wild = int(np.flatnonzero(wild)[0])
        if near[:first_wild + 2].any():  # the speeds grew at (or after) a singularity: singular, not diverged
            wild[:] = False
    message = (
        f"joint {names[joint]!r} moved {steps[k, joint]:.3g} in one step at k={k}, more than its velocity limit "
        f"{max_speed[joint]:.3g}/s × T_s = {allowed[joint]:.3g}; {rows.size} steps too fast, the fastest "
        f"{steps[worst] / dt:.3g}/s ({names[int(worst[1])]!r}, k={int(worst[0])})"
    )
    if wild.any():
        first = int(np.flatnonzero(wild)[0])
        message += (
            f"; from k={first} joints ran away (over {RUNAWAY_FACTOR:g}× their limit, with no singularity before): "
            "the run diverged"
        )
    return [_warning(k, "joint-speed", message)], bool(wild.any())


def _convergence_warning(
    converged: NDArray[np.bool_] | None, residual: NDArray[np.float64] | None, past_bound: str, gain: Gain | None
) -> list[dict[str, object]]:
    """The ``not-converged`` warning: how many implicit steps were not solved, the first, and the largest residual."""
    if converged is None or not converged.size or bool(np.all(converged)):
        return []
    failed = np.flatnonzero(~np.asarray(converged, dtype=bool))
    first = int(failed[0])
    text = f"the implicit step did not converge in {failed.size} of {converged.size} steps (first k={first}"
    if residual is not None and residual.size == converged.size:
        values = np.asarray(residual, dtype=float)[failed]
        if np.any(np.isfinite(values)):
            worst = int(failed[int(np.nanargmax(values))])
            text += f", largest residual {float(np.nanmax(values)):.3g} at k={worst}"
    text += "): those steps are not the method's, so neither is the trajectory from there"
    if past_bound:
        text += f"; {past_bound}"
    elif gain is not None and gain.solver != "fixed-point":
        text += f"; the {gain.solver} solver did not reach its tolerance there: lower α, or iterate more (--iterations)"
    else:
        text += "; iterate more (--iterations tol:1e-10,cap:200), lower α, or use --solver newton"
    return [_warning(first, "not-converged", text)]


def _singular_stop(
    reason: str, step: int | None, q: NDArray[np.float64], kept: JointLimits | None, past_bound: str, damped: bool
) -> dict[str, object]:
    """The warning of a run stopped at a singular Jacobian, naming the step the run could not make and the cause."""
    at = "" if step is None else f" in step k={step} (θ[{step}] → θ[{step + 1}])"
    measure = reason.partition("(")[2].partition(")")[0]
    text = f"the run stopped{at}: the task Jacobian became singular ({measure or reason})"
    on_limits = _joints_on_limits(q[-1] if q.size else q, kept)
    if past_bound:
        text += f"; the cause is the gain: {past_bound}"
    elif on_limits and step is not None and step == 0:
        text += (
            f"; the start has {len(on_limits)} joints on their limits ({', '.join(on_limits)}), which the saturation "
            "holds there, leaving too few joints for the task: start inside the limits (--q0)"
        )
    elif step == 0:
        text += "; the start posture is singular: choose another (q0=..., --q0)"
        text += "" if damped else " or a damped inverse (--inverse singularity-robust)"
    elif not damped:
        text += "; avoid the singular posture or use a damped inverse (--inverse singularity-robust)"
    return _warning(step, "stopped", text)


def _joints_on_limits(q: NDArray[np.float64], kept: JointLimits | None) -> list[str]:
    """Names of the bounded joints of ``q`` that sit on a limit (within round-off)."""
    if kept is None or q.size != kept.lower.size:
        return []
    slack = 1e-9 * np.maximum(1.0, np.abs(kept.upper - kept.lower))
    with np.errstate(invalid="ignore"):
        on = kept.bounded & ((q <= kept.lower + slack) | (q >= kept.upper - slack))
    return [kept.names[i] for i in np.flatnonzero(on)]


def arm_reach(
    model: pin.Model, frame_id: int, q: NDArray[np.float64], after: int = 0, data: pin.Data | None = None
) -> tuple[NDArray[np.float64], float] | None:
    """Where the frame's chain starts and how far from there it can reach at most, or ``None``.

    The chain is the joints from the frame's parent joint back to the world, less those with a
    configuration index below ``after`` (a held base). Its reach is bounded by the sum of the
    lengths of its links (the triangle inequality: rotations keep lengths), each prismatic joint
    adding its largest travel; ``None`` with an unbounded prismatic or a multi-DOF joint in the chain.

    Args:
        model: The robot model.
        frame_id: The task frame.
        q: The configuration the chain's first joint is placed at, shape (nq,).
        after: Configuration index from which joints count (past a held base).
        data: Scratch data of ``model`` for the forward kinematics (a new one by default).

    Returns:
        ``(origin, reach)``: the world position of the chain's first joint at ``q`` [m] and the bound [m].
    """
    frame = model.frames[frame_id]
    parents = model.parents
    joint_id = int(frame.parentJoint)
    chain = []
    while joint_id > 0:
        chain.append(joint_id)
        joint_id = int(parents[joint_id])
    joints = [(j, model.joints[j]) for j in reversed(chain)]
    joints = [(j, joint) for j, joint in joints if joint.idx_q >= after]
    if not joints:
        return None
    reach = float(np.linalg.norm(frame.placement.translation))
    for index, (joint_id, joint) in enumerate(joints):
        if joint.nv != 1 or joint.nq not in (1, 2):  # scalar joints only (nq = 2: continuous revolute)
            return None
        if joint.shortname().startswith("JointModelP"):  # prismatic: its travel adds to the reach
            lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
            if not (abs(lo) < 1e10 and abs(hi) < 1e10):
                return None
            reach += max(abs(lo), abs(hi))
        if index > 0:
            reach += float(np.linalg.norm(model.jointPlacements[joint_id].translation))
    data = model.createData() if data is None else data
    pin.forwardKinematics(model, data, q)
    return np.array(data.oMi[joints[0][0]].translation), reach


def _out_of_reach(
    task: Task, q: NDArray[np.float64], target: NDArray[np.float64], measures: NDArray[np.float64], after: int
) -> list[dict[str, object]]:
    """An ``out-of-reach`` warning when the path's end lies beyond the arm's reach.

    For the tasks whose value starts with the frame's world position (:attr:`Task.world_position`:
    position and pose, unmasked).

    Said when the target is farther from the chain's first joint than the sum of its link
    lengths (:func:`arm_reach`: out of reach for certain), or when the run ended stretched (near
    singular) with the target beyond the frame, straight out from that joint (the arm reached
    as far as it could that way).
    """
    if not task.world_position or not q.size or target.size < 3:
        return []
    data = task.model.createData()
    bound = arm_reach(task.model, int(task.frame_id), q[0], after, data)
    if bound is None:
        return []
    origin, reach = bound
    goal = np.asarray(target[:3], dtype=float)
    end = task_kinematics(task, q[-1])[0][:3]
    distance = float(np.linalg.norm(goal - origin))
    short = float(np.linalg.norm(goal - end))
    joint = task.model.names[int(task.model.frames[int(task.frame_id)].parentJoint)]
    if distance > reach:
        return [_warning(q.shape[0] - 1, "out-of-reach", (
            f"the target is out of reach: {distance - reach:.3g} m beyond the arm's longest reach ({distance:.3g} m "
            f"from its first joint, whose chain to {joint!r} is {reach:.3g} m long at most); the frame ended "
            f"{short:.3g} m from it: move the target closer (--offset, --target-pose)"
        ))]
    outward = end - origin
    radial = float(np.dot(goal - end, outward) / (np.linalg.norm(outward) * short)) if short > 0 else 0.0
    stretched = bool(measures.size) and bool(measures[-1] < STRETCHED)
    if stretched and radial > RADIAL and distance > float(np.linalg.norm(outward)):
        return [_warning(q.shape[0] - 1, "out-of-reach", (
            f"the target looks out of reach: the arm ended stretched (σ_min/σ_max = {measures[-1]:.2g}) {short:.3g} m "
            f"short of it, straight out from its first joint ({distance:.3g} m away): move the target closer "
            "(--offset, --target-pose)"
        ))]
    return []


def _limit_warnings(
    saturated: NDArray[np.bool_], task_scale: NDArray[np.float64], names: tuple[str, ...], *, clamped: bool = False,
    level_scale: NDArray[np.float64] | None = None,
) -> list[dict[str, object]]:
    """What the joint limits did: joints held at a bound (or clipped), and steps with the task scaled down."""
    warnings = []
    held_steps = np.flatnonzero(np.any(saturated, axis=1)) if saturated.size else np.zeros(0, dtype=np.int64)
    if held_steps.size:
        joints = ", ".join(sorted({names[i] for i in np.flatnonzero(np.any(saturated, axis=0))}))
        first = int(held_steps[0])
        if clamped:
            text = (
                f"the clamp clipped {joints} to a limit after {held_steps.size} steps (first k={first}): the frame "
                "leaves the path while a joint sits on a bound (limits='saturate', the default, re-solves the task "
                "with the other joints)"
            )
        else:
            text = (
                f"joint limits held {joints} at a bound in {held_steps.size} steps (first k={first}); "
                "the other joints kept the task where they could"
            )
        warnings.append(_warning(first, "limit", text))
    scaled = np.flatnonzero(task_scale < 1.0)
    if scaled.size:
        worst = int(scaled[_first_near_minimum(task_scale[scaled])])
        warnings.append(_warning(int(scaled[0]), "limit", (
            f"no joint set could follow the task inside the limits in {scaled.size} steps (first k={int(scaled[0])}): "
            f"the task velocity was scaled, down to {max(float(task_scale[worst]), 0.0) + 0.0:.3g} at k={worst}"
            + _level_scales_text(level_scale)
        )))
    return warnings


def _level_scales_text(level_scale: NDArray[np.float64] | None) -> str:
    """``"; lowest scale per priority level: 1: 1, 2: 0.41"`` for a prioritized stack, else ``""``."""
    if level_scale is None or level_scale.ndim != 2 or level_scale.shape[1] < 2 or not level_scale.shape[0]:
        return ""
    lowest = np.min(level_scale, axis=0)
    return "; lowest scale per priority level: " + ", ".join(
        f"{level + 1}: {max(float(value), 0.0) + 0.0:.3g}" for level, value in enumerate(lowest)
    )


def _crossed_limits(limits: JointLimits, q: NDArray[np.float64]) -> list[dict[str, object]]:
    """One warning at the first step where θ left position limits the run did not keep."""
    with np.errstate(invalid="ignore"):
        if np.all(q >= limits.lower) and np.all(q <= limits.upper):
            return []  # the usual case (a NaN fails these, and counts as no crossing below)
        outside = (q < limits.lower) | (q > limits.upper)
    rows = np.flatnonzero(np.any(outside, axis=1))
    if not rows.size:
        return []
    k = int(rows[0])
    excess = np.maximum(limits.lower - q, q - limits.upper)
    worst = np.unravel_index(int(np.nanargmax(excess)), excess.shape)
    i = int(worst[1])
    bound = limits.upper[i] if q[worst] > limits.upper[i] else limits.lower[i]
    return [_warning(k, "limit", (
        f"the run kept no joint limits and left them at k={k}: {limits.names[i]!r} reached {q[worst]:.4g} "
        f"against its limit {bound:.4g} (k={int(worst[0])}); run with the limits on (limits='saturate', "
        "drop --no-limits)"
    ))]
