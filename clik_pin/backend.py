"""The compiled core (``clik_pin._core``), the one engine of every run and control cycle.

This module converts a run's Python description (task, law, inverse, method, solver, limits)
into the core's configuration, hands the model over, and turns the core's records back into a
:class:`~clik_pin.result.Result`. The core is built when clik_pin is installed (``pip install
-e .``, a C++17 compiler); without it clik_pin does not import.

The core runs: the built-in tasks (position, orientation, pose, planar-position, planar-pose,
and a mask on any of them), the inverses minimum-norm, damped, singularity-robust and
task-priority over any of them with a posture, joint-centring or user objective, every method,
the fixed-point solver with every iteration rule, Newton (minimum-norm inverse; not on planar
tasks nor on a masked orientation or pose) and quasi-Newton, joint position and velocity
limits, both saturated as constraints of the step (SNS, ``limits="saturate"``, the default on a
model with limits; :mod:`clik_pin.saturation`) and clamped after each ⊕ (``limits="clamp"``).

What the user writes in Python runs on the core too, called back for what only it knows:
tasks of the user's (:class:`~clik_pin.tasks.UserTask` and :class:`~clik_pin.tasks.Task`
subclasses, including subclasses of the built-in tasks) for f and J, and on a Lie group of their
own for e = x_d ⊖ x and x ⊕ v; generalized inverses of the user's
(:class:`~clik_pin.inverse.GeneralizedInverse` subclasses) for ``apply(J, t)`` and, when they
override it, ``apply_at(J, t, q)``; null-space objectives for ``velocity(q)``; and a run's
per-step ``callback``. Everything else (the law, the integrators, the solvers, the limits and
the loop) is the core's own. Newton and Theorem 1 call back a user task's ``jacobian_derivatives``
(and, on its own group, ``error_jacobian``) when it gives them. Not run: solvers or laws of the
user's (:func:`check_covered` names them).

The plain-NumPy reference the tests hold the core against is :mod:`clik_pin.reference`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from clik_pin.compiled import core, core_model
from clik_pin.core_task import core_task, gives_derivatives
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import FixedPoint, IterationRule, Newton, QuasiNewton, get_method
from clik_pin.integrators.base import ImplicitSolver, StepRecord
from clik_pin.integrators.methods import Method
from clik_pin.inverse import (
    GeneralizedInverse,
    MinimumNorm,
    StackInverse,
    TaskPriority,
    core_law_inverse,
    is_external_inverse,
)
from clik_pin.law_spec import NO_EXACT_DERIVATIVE, LawSpec
from clik_pin.limits import JointClamp, LimitLog
from clik_pin.poses import ROTATION_TOLERANCE
from clik_pin.result import RunRecord
from clik_pin.saturation import VelocityBounds
from clik_pin.stops import StopRule, core_stop_reason
from clik_pin.tasks import MaskedTask, Task, TaskStack


def uncovered(law: LawSpec, solver: ImplicitSolver | None) -> str:
    """What of this combination the core does not run, or ``""`` if it runs all of it."""
    if type(law) is not LawSpec:
        return f"the law is a {type(law).__name__}, not a LawSpec (the core runs the law of eqs. 8-9)"
    task = law.task
    inner = task.task if type(task) is MaskedTask else task
    if solver is not None and type(solver) not in (FixedPoint, Newton, QuasiNewton):
        return f"the solver is a {type(solver).__name__}; the core runs FixedPoint, Newton and QuasiNewton"
    if type(task) is TaskStack:
        if is_external_inverse(_stack_primary(law.inverse)):
            return "a stack's first level takes a built-in inverse (minimum-norm, damped, singularity-robust)"
    if type(solver) is Newton:  # in the order the reference's eq. (26) meets them
        stacked = law.inverse.primary if type(law.inverse) is StackInverse else law.inverse
        if not _is_minimum_norm(stacked):
            return (f"the exact law derivative needs the minimum-norm inverse, not {law.inverse.name!r}; "
                    "use the quasi-newton solver or the minimum-norm inverse")
        masked_groups = [m for m in task.members if type(m.task) is MaskedTask and not m.task.vector_error] \
            if type(task) is TaskStack else []
        if masked_groups:
            return (f"the error Jacobian of a masked {masked_groups[0].task.kind} task needs the full inner Jacobian; "
                    f"{NO_EXACT_DERIVATIVE}")
        if type(task) is MaskedTask and not inner.vector_error:
            return (f"the error Jacobian of a masked {inner.kind} task needs the full inner Jacobian; "
                    f"{NO_EXACT_DERIVATIVE}")
        if not gives_derivatives(task):
            if type(task) is TaskStack:
                missing = next(m for m in task.members if not gives_derivatives(m.task))
                return (f"the stack's task {missing.name!r} ({missing.task.kind}) does not provide Jacobian "
                        f"derivatives; {NO_EXACT_DERIVATIVE}")
            return f"the {inner.kind} task does not provide Jacobian derivatives; {NO_EXACT_DERIVATIVE}"
    return ""


def check_covered(law: LawSpec, solver: ImplicitSolver | None) -> None:
    """Raise what :func:`uncovered` finds.

    Raises:
        InvalidArgument: Naming what the core does not run and the way out.
    """
    reason = uncovered(law, solver)
    if reason:
        raise InvalidArgument(reason)


def _is_minimum_norm(inverse: GeneralizedInverse) -> bool:
    return type(inverse) is MinimumNorm


def _stack_primary(inverse: GeneralizedInverse) -> GeneralizedInverse:
    """The first level's inverse of a stack's combination (under a TaskPriority's objective)."""
    if type(inverse) is TaskPriority:
        inverse = inverse.primary
    return inverse.primary if type(inverse) is StackInverse else inverse


# ----------------------------------------------------------------------------------- conversion

def core_config(
    law: LawSpec,
    method: Method,
    solver: ImplicitSolver | None,
    clamp: JointClamp | None,
    dt: float,
    bounds: VelocityBounds | None = None,
) -> dict[str, Any]:
    """The keyword arguments of ``_core.Solver(model, **config)`` for a covered run (see :func:`uncovered`).

    One bound object per concept: the task (:func:`core_task`), J# (:func:`core_law_inverse`),
    the method's row of the weight table (``_core.Method``), the implicit solver
    (:func:`core_solver`) and the joint limits (:func:`core_limits`), with α, T_s and the
    tolerance of a rotation given as a matrix. ``bounds`` are the limits the steps keep as
    constraints (SNS, :mod:`clik_pin.reference.saturated`); ``None`` for none (``clamp`` may clamp
    instead).
    """
    return {
        "task": core_task(law.task),
        "inverse": core_law_inverse(law.inverse),
        "alpha": float(law.alpha),
        "method": core.Method(float(method.weight), bool(method.implicit)),
        "dt": float(dt),
        "solver": core_solver(solver),
        "limits": core_limits(clamp, bounds),
        "rotation_tolerance": ROTATION_TOLERANCE,
    }


def core_limits(clamp: JointClamp | None, bounds: VelocityBounds | None) -> Any:
    """The core's object for the joint limits a run keeps, or ``None`` for none.

    ``_core.SaturationLimits`` of the limits the steps keep as constraints (SNS, ``bounds``), or
    ``_core.ClampLimits`` of a :class:`~clik_pin.limits.JointClamp`, which clamps.
    """
    if bounds is not None and clamp is not None:
        raise InvalidArgument("the joint limits are either clamped or saturated, not both")
    if bounds is not None:
        return core.SaturationLimits(
            [int(i) for i in bounds.q_index], [int(i) for i in bounds.v_index], np.asarray(bounds.lower, dtype=float),
            np.asarray(bounds.upper, dtype=float), np.asarray(bounds.max_speed, dtype=float))
    if clamp is not None:
        max_step = np.zeros(0) if clamp.max_step is None else np.asarray(clamp.max_step, dtype=float)
        lower, upper = (np.asarray(bound, dtype=float) for bound in (clamp.limits.lower, clamp.limits.upper))
        return core.ClampLimits(lower, upper, max_step)
    return None


def task_kinematics(task: Task, q: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """f(q), shape (value_size,), and J(q), shape (dim, nv), of ``task`` on its model, by the core.

    The run's own numbers (:func:`core_task`): what a run starts from (a path's first value, the
    arm's reach) is what its steps compute.
    """
    x, jacobian = core_task(task).kinematics(core_model(task.model), np.asarray(q, dtype=float))
    return np.asarray(x), np.asarray(jacobian)


def core_rule(rule: IterationRule) -> Any:
    """The core's ``_core.IterationRule`` of a plain :class:`~clik_pin.integrators.IterationRule`."""
    if rule.paper:
        return core.IterationRule.from_paper()
    if rule.count is not None:
        return core.IterationRule.fixed(int(rule.count))
    assert rule.tol is not None  # the third form: IterationRule.tolerance
    return core.IterationRule.tolerance(float(rule.tol), int(rule.cap))


def core_solver(solver: ImplicitSolver | None) -> Any:
    """The core's object for an implicit solver, or ``None`` for none.

    ``_core.FixedPoint``, ``_core.Newton`` or ``_core.QuasiNewton`` with its rule (and guess and
    residual space); ``None`` stands for Algorithm 1 under eq. (52), which an explicit method
    never calls.
    """
    if solver is None:
        return None
    rule = core_rule(getattr(solver, "rule", None) or IterationRule.from_paper())
    if type(solver) is Newton:
        return core.Newton(rule, solver.guess, solver.residual_space)
    if type(solver) is QuasiNewton:
        return core.QuasiNewton(rule, solver.guess)
    assert type(solver) is FixedPoint
    return core.FixedPoint(rule)


def make_solver(
    law: LawSpec,
    method: Method,
    solver: ImplicitSolver | None,
    clamp: JointClamp | None,
    dt: float,
    bounds: VelocityBounds | None = None,
    model: Any = None,
) -> Any:
    """A ``clik_pin._core.Solver`` for a covered combination (see :func:`core_config`).

    ``model`` is the task model's :func:`core_model` if the caller already has it (one hand-over).
    """
    assert core is not None
    handed_over = core_model(law.task.model) if model is None else model
    return core.Solver(handed_over, **core_config(law, method, solver, clamp, dt, bounds))


# ----------------------------------------------------------------------------------- Theorem 1


def run_bound_records(law: LawSpec, q: npt.NDArray[np.float64]) -> dict[str, Any]:
    """Theorem 1's quantities along ``q`` (K+1, nq), from the core (``theorem1.hpp``).

    The entries of :class:`clik_pin.study.theorem1.RunBound` the run gives: ``eta``, ``nu``,
    ``dtheta_next``, ``derivative_radius`` and ``derivative_norm``.

    Raises:
        NotImplementedError: For a task without Jacobian derivatives (the planar tasks, a user's).
        InvalidArgument: For what the core does not run (:func:`uncovered`).
    """
    check_covered(law, None)
    if not gives_derivatives(law.task):
        raise NotImplementedError(f"the {law.task.kind} task does not provide Jacobian derivatives (Theorem 1's ν)")
    path = law.path
    solver = make_solver(law, get_method("ee"), None, None, path.dt)
    return dict(solver.run_bound(np.ascontiguousarray(q, dtype=float), path.x_d, path.dx_d))


# ----------------------------------------------------------------------------------- a whole run


def run_records(
    law: LawSpec,
    method: Method,
    solver: ImplicitSolver | None,
    clamp: JointClamp | None,
    dt: float,
    q0: npt.NDArray[np.float64],
    stop_rule: StopRule,
    bounds: VelocityBounds | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
) -> dict[str, Any]:
    """The core's records of one whole run (see :func:`simulate_core`)."""
    core_solver = make_solver(law, method, solver, clamp, dt, bounds)
    path = law.path
    observer = None
    if callback is not None:
        def observer(k: int, q: Any, iterations: int, alteration: float, ratio: float, converged: bool,
                     evaluations: int, residual: float) -> None:
            callback(k, StepRecord(q, iterations, alteration, ratio, converged, evaluations, residual))
    return dict(core_solver.run(q0, path.x_d, path.dx_d, stop_rule.max_error, stop_rule.max_configuration, observer))


def fill_limit_log(log: LimitLog, records: dict[str, Any]) -> None:
    """Replay what the limits did, step by step, into ``log``."""
    clamped, scale = records["clamped"], records["scale"]
    for k in range(int(records["recorded_steps"])):
        log.note(k, np.flatnonzero(clamped[k]), float(scale[k]))


def simulate_core(
    law: LawSpec,
    method: Method,
    solver: ImplicitSolver | None,
    clamp: JointClamp | None,
    q0: npt.NDArray[np.float64],
    *,
    on_singular: str,
    stop_rule: StopRule,
    params: dict[str, object],
    meta: dict[str, object],
    limit_log: LimitLog | None = None,
    step_records: dict[str, Any] | None = None,
    bounds: VelocityBounds | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
) -> RunRecord:
    """A whole run on the compiled core, the loop over k = 0..N-1 with its stop rules.

    Returns the run's records; :func:`clik_pin.stepping.judge` makes them its :class:`Result`.
    ``callback(k, record)``, if given, is called by the core after each step.

    ``bounds`` saturates the joint limits in every step (SNS, as
    :class:`~clik_pin.reference.saturated.SaturatingIntegrator` does). ``step_records``, if given, receives
    the records the :class:`~clik_pin.result.Result` does not hold: ``"singular_measure"``,
    σ_min/σ_max of the task Jacobian at each kept θ[k], shape (K+1,), from the core's kinematics
    pass (what :func:`clik_pin.status.relative_singular_measures` computes again on the Python
    path); with ``clamp`` the per-step ``"clamped"`` (K, nq) and ``"scale"`` (K,), and with
    ``bounds`` the per-step ``"saturated"`` (K, nv) and task ``"scale"`` (K,), and a prioritized
    stack's ``"level_scale"`` (K, L) (for :class:`clik_pin.stepping.LimitRecorder`).

    Raises:
        SingularJacobian: With ``on_singular="raise"``.
    """
    path = law.path
    records = run_records(law, method, solver, clamp, path.dt, q0, stop_rule, bounds, callback)
    reason = core_stop_reason(records, stop_rule, on_singular)
    if limit_log is not None:
        fill_limit_log(limit_log, records)
    kept = int(records["kept"])
    stop_step = int(records["stop_step"])
    done = kept - 1
    if step_records is not None:
        step_records["singular_measure"] = np.asarray(records["singular_measure"])[:kept]
        for name in ("clamped", "saturated"):
            if np.asarray(records[name]).size:
                step_records[name] = np.asarray(records[name])[:done]
                step_records["scale"] = np.asarray(records["scale"])[:done]
        if np.asarray(records["level_scale"]).size:
            step_records["level_scale"] = np.asarray(records["level_scale"])[:done]
    return RunRecord(
        t=path.times[:kept],
        q=_head(records["q"], kept),
        x=_head(records["x"], kept),
        x_desired=np.array(path.x_d[:kept]),
        error=_head(records["error"], kept),
        iterations=_head(records["iterations"].astype(np.int64), done),
        alteration=_head(records["alteration"], done),
        ratio=_head(records["ratio"], done),
        converged=_head(records["converged"].astype(bool), done),
        evaluations=_head(records["evaluations"].astype(np.int64), done),
        residual=_head(records["residual"], done),
        diverged=bool(reason),
        stop_step=stop_step if stop_step >= 0 else None,
        stop_reason=reason,
        params=dict(params),
        meta={**meta, **({"limits": limit_log.summary()} if limit_log is not None else {})},
    )


def _head(array: Any, rows: int) -> Any:
    """The first ``rows`` rows of a record: the array itself when complete, else a compact copy."""
    return array if rows == array.shape[0] else array[:rows].copy()
