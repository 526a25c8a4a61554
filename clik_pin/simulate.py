"""Run CLIK along a whole path: the loop over k = 0..N-1 and the stop rules."""

from __future__ import annotations

import datetime
import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from clik_pin import defaults
from clik_pin._version import __version__
from clik_pin.backend import choose as choose_backend
from clik_pin.backend import simulate_core
from clik_pin.exceptions import ClikError, InvalidArgument, SingularJacobian
from clik_pin.integrators import IterationRule, StepRecord
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.inverse import GeneralizedInverse
from clik_pin.law import ClikLaw
from clik_pin.limits import LimitLog
from clik_pin.paths import DesiredPath, geodesic
from clik_pin.poses import task_value
from clik_pin.result import Result
from clik_pin.robot import Robot, load_robot
from clik_pin.status import Tolerance
from clik_pin.stepping import LimitRecorder, LimitsSpec, Stepping, judge, make_stepper
from clik_pin.stops import NON_FINITE, StopRule
from clik_pin.tasks import Task, make_task
from clik_pin.validation import as_vector

ON_SINGULAR = ("raise", "stop")

Scalar = TypeVar("Scalar", bound=np.generic)


def simulate(
    law: ClikLaw,
    integrator: Stepping,
    q0: npt.ArrayLike,
    *,
    on_singular: str = "raise",
    stop_rule: StopRule | None = None,
    params: dict[str, object] | None = None,
    meta: dict[str, object] | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
    limit_log: LimitLog | None = None,
) -> Result:
    """Integrate from θ[0] = ``q0`` over the law's path, k = 0..N−1.

    Args:
        law: The CLIK law (task, path, gain, inverse).
        integrator: The method and solver, built on the same law (an
            :class:`~clik_pin.integrators.Integrator`, or anything with its ``step``).
        q0: θ[0], shape (nq,).
        on_singular: ``"raise"`` (default) re-raises :class:`SingularJacobian` naming the
            step; ``"stop"`` ends the run there and marks it (for sweeps).
        stop_rule: Divergence limits; :class:`StopRule` defaults.
        params: Parameters to store in the result.
        meta: Provenance to store in the result.
        callback: Called as ``callback(k, record)`` after each step θ[k] → θ[k+1].
        limit_log: The log of a limited space, filled during the run; its summary goes into
            ``meta["limits"]``.

    Returns:
        The result; if the run diverged, it holds θ[0..K] up to the last good step.

    Raises:
        SingularJacobian: With ``on_singular="raise"``.
        InvalidArgument: For a bad ``q0`` or ``on_singular``.
    """
    if on_singular not in ON_SINGULAR:
        raise InvalidArgument(f"on_singular must be one of {ON_SINGULAR}, got {on_singular!r}")
    model = law.task.model
    q = as_vector(q0, "q0", model.nq)
    rule = stop_rule or StopRule()
    n_steps = law.n_steps
    path = law.path

    qs = np.empty((n_steps + 1, model.nq))
    xs = np.empty((n_steps + 1, law.task.value_size))
    errors = np.empty((n_steps + 1, law.task.dim))
    iterations = np.zeros(n_steps, dtype=np.int64)
    evaluations = np.zeros(n_steps, dtype=np.int64)
    alteration = np.full(n_steps, math.nan)
    ratio = np.full(n_steps, math.nan)
    residual = np.full(n_steps, math.nan)
    converged = np.ones(n_steps, dtype=bool)

    # One kinematics pass per state: the pass at θ[k] gives the recorded x[k] and e[k] and is the
    # integrator's pass at θ[k] for step k (so each step costs no extra pass to record its result).
    kinematics = None

    def record_state(k: int, q_k: npt.NDArray[np.float64]) -> str:
        nonlocal kinematics
        kinematics = law.evaluate(q_k)
        errors[k] = law.task.error(path.x_d[k], kinematics.x)
        qs[k], xs[k] = q_k, kinematics.x
        return rule.check(q_k, errors[k])

    stop_reason = record_state(0, q)
    stop_step: int | None = 0 if stop_reason else None
    kept = 1  # rows of θ[k] recorded and kept
    for k in range(n_steps):
        if stop_reason:
            break
        try:
            step = integrator.step(qs[k], k, kinematics)
        except SingularJacobian as error:
            if on_singular == "raise":
                raise
            stop_reason, stop_step = str(error), k
            break
        iterations[k], evaluations[k] = step.iterations, step.evaluations
        alteration[k], ratio[k], residual[k], converged[k] = step.alteration, step.ratio, step.residual, step.converged
        if callback is not None:
            callback(k, step)
        if not np.all(np.isfinite(step.q)):
            stop_reason, stop_step = NON_FINITE, k + 1
            break
        stop_reason = record_state(k + 1, step.q)
        kept = k + 2
        if stop_reason:
            stop_step = k + 1
            if not (np.all(np.isfinite(qs[k + 1])) and np.all(np.isfinite(errors[k + 1]))):
                kept = k + 1
    return Result(
        t=path.times[:kept],
        q=_first_rows(qs, kept),
        x=_first_rows(xs, kept),
        x_desired=np.array(path.x_d[:kept]),
        error=_first_rows(errors, kept),
        iterations=_first_rows(iterations, kept - 1),
        alteration=_first_rows(alteration, kept - 1),
        ratio=_first_rows(ratio, kept - 1),
        converged=_first_rows(converged, kept - 1),
        evaluations=_first_rows(evaluations, kept - 1),
        residual=_first_rows(residual, kept - 1),
        diverged=bool(stop_reason),
        stop_step=stop_step,
        stop_reason=stop_reason,
        params=dict(params or {}),
        meta={**(meta or {}), **({"limits": limit_log.summary()} if limit_log is not None else {})},
    )


def _first_rows(array: npt.NDArray[Scalar], rows: int) -> npt.NDArray[Scalar]:
    """The first ``rows`` rows: the array itself when complete, else a compact copy.

    No copy of a complete run's arrays, which would double its peak memory.
    """
    return array if rows == array.shape[0] else array[:rows].copy()


def run(
    robot: str | pin.Model | pin.RobotWrapper | Robot | None = None,
    frame: str | int | None = None,
    path: DesiredPath | pin.SE3 | pin.Quaternion | npt.ArrayLike | None = None,
    q0: npt.ArrayLike | None = None,
    *,
    method: str = defaults.METHOD,
    alpha: float = defaults.ALPHA,
    theta: float | None = None,
    task: str | Task | None = None,
    solver: str | ImplicitSolver = "fixed-point",
    iterations: str | int | IterationRule | None = None,
    inverse: GeneralizedInverse | None = None,
    on_singular: str = "raise",
    stop_rule: StopRule | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
    limits: LimitsSpec = None,
    velocity_limits: npt.ArrayLike | str | None = None,
    tolerance: Tolerance | float | tuple[float, float] | None = None,
    warn: bool = True,
    extra_params: dict[str, object] | None = None,
    backend: str = "auto",
    free_base: bool = False,
) -> Result:
    """Run CLIK with one method over a whole path, and judge whether it followed it.

    Give ``path`` with ``robot``, ``frame`` and ``q0`` (the paper's named scenarios run through
    :func:`clik_pin.paper.run_scenario`, which keeps the paper's own settings). The defaults
    are those of :class:`~clik_pin.controller.ClikController` and ``clik-pin run``
    (:mod:`clik_pin.defaults`): a pose task, the implicit trapezoid, α = 5, the implicit step
    iterated to 1e-10, the arm's home posture, joint limits saturated.

    Args:
        robot: Robot spec (see :func:`clik_pin.robot.load_robot`: a name, a URDF path, a
            ``pin.Model``, a ``pin.RobotWrapper``) or a loaded :class:`Robot`; ``"elbow3r"`` by default.
        frame: Task frame name or index; the known arm's end effector by default.
        path: Desired path (poses in it come from ``pin.SE3`` through
            :func:`clik_pin.paths.geodesic`, :func:`~clik_pin.paths.from_samples`, ...), or
            a target: a ``pin.SE3`` / 4×4 matrix (pose), a ``pin.Quaternion`` / 3×3 matrix
            (orientation) or a task value, reached along the geodesic from θ[0]'s frame over
            :data:`clik_pin.defaults.TARGET_STEPS` steps of :data:`~clik_pin.defaults.DT`
            (quintic, as ``clik-pin run --offset``).
        q0: θ[0], shape (nq,); the known arm's home posture (by name or URDF hash), else
            ``pin.neutral``.
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        alpha: Feedback gain α ≥ 0 [1/s].
        theta: ϑ ∈ [0, 1] for ``method="theta"``.
        task: Task kind or a :class:`~clik_pin.tasks.Task` (whose model must match the
            robot's); by default the kind the path is for (pose for 7-wide values, position
            for 3-wide, see :func:`clik_pin.defaults.task_kind_for`).
        solver: Implicit solver name (``"fixed-point"`` = Algorithm 1) or instance.
        iterations: Iteration rule of the implicit solver: ``"tol:1e-10,cap:50"`` by default,
            ``"paper"`` (M = ⌊5(1+α)⌋, eq. 52), a count, or ``"tol:X[,cap:N]"``.
        inverse: Generalized inverse; minimum-norm by default.
        on_singular: ``"raise"`` or ``"stop"`` (see :func:`simulate`).
        stop_rule: Divergence limits.
        callback: Called after each step (e.g. by a live viewer).
        limits: ``"saturate"`` (SNS, the default where the model has finite limits),
            ``"clamp"``, ``"off"``/``False``, or a :class:`~clik_pin.limits.JointLimits` to
            saturate on (see :mod:`clik_pin.stepping`).
        velocity_limits: ``None`` (the model's, when saturating), ``"model"``, ``"off"``, or
            |θ̇| bounds, shape (nv,) [rad/s].
        tolerance: How far from its path the run may end (:class:`~clik_pin.status.Tolerance`:
            1e-3 m and 1e-2 rad by default; one number for both, or a (linear, angular) pair).
        warn: Whether to issue the result's warnings as :class:`~clik_pin.exceptions.ClikWarning`.
        extra_params: More entries for ``result.params`` (they win over the run's own).
        backend: ``"auto"`` (the compiled core when it covers the run), ``"core"`` or
            ``"python"`` (see :mod:`clik_pin.backend`); ``result.meta["backend"]`` says which ran.
            Both keep the joint limits the same way and record them per step.
        free_base: Let a floating base (a free-flyer or planar root joint: humanoids,
            quadrupeds, mobile bases) move like a joint; by default it is held, bit for bit
            (see :mod:`clik_pin.stepping`). ``result.params["base"]`` says which.

    Returns:
        The result with all parameters, its ``status`` and ``warnings`` (see
        :mod:`clik_pin.status`), and per step the joints held at a limit and the task scale.

    Raises:
        ClikError: For bad input (its subclasses name the problem) or a singular Jacobian.
    """
    if path is None:
        raise InvalidArgument(
            "no desired path: pass path=DesiredPath(...) (e.g. straight_line), "
            "or run a named scenario with clik_pin.paper.run_scenario('paper', ...)"
        )
    loaded = load_robot("elbow3r" if robot is None else robot)
    if isinstance(task, Task):
        if task.model.nq != loaded.model.nq or task.model.nv != loaded.model.nv:
            raise InvalidArgument(
                f"the task's model (nq={task.model.nq}) is not the robot's (nq={loaded.model.nq}); "
                "build the task on robot.model or pass that robot"
            )
        task_obj = task
    else:
        frame = defaults.default_frame_of(loaded) if frame is None else frame
        if frame is None:
            raise InvalidArgument(
                f"give the task frame of robot {loaded.name!r}: run(robot, frame_name, path, ...) "
                "(list the frames with `clik-pin robots`)"
            )
        width = path.x_d.shape[1] if isinstance(path, DesiredPath) else _target_width(path)
        kind = defaults.task_kind_for(width) if task is None else task
        task_obj = make_task(kind, loaded.model, frame)
    posture = None
    if q0 is None:
        posture = defaults.start_posture(loaded)
        q0 = posture.q
    else:
        q0 = as_vector(q0, "q0", loaded.model.nq)
    if not isinstance(path, DesiredPath):  # a target: the geodesic to it from where θ[0] puts the frame
        start = task_obj.value(loaded.model.createData(), q0)
        target = task_value(path, task_obj.value_size, "the target")
        path = geodesic(start, target, defaults.TARGET_STEPS, defaults.DT, ops=task_obj)
    stepper = make_stepper(
        task_obj, path, alpha=alpha, method=method, theta=theta, solver=solver,
        iterations=defaults.ITERATIONS if iterations is None else iterations, inverse=inverse,
        limits=limits, velocity_limits=velocity_limits, free_base=free_base,
    )
    if stepper.joint_limits is not None:
        stepper.joint_limits.check(q0)
    implicit_solver = stepper.solver if stepper.method.implicit else None
    chosen, backend_note = choose_backend(backend, stepper.law, implicit_solver, stepper.integrator.space, callback)
    recorder = LimitRecorder(stepper, path.n_steps, callback)
    law, method_obj, solver_obj = stepper.law, stepper.method, stepper.solver
    params: dict[str, object] = {
        "robot": loaded.source,
        "frame": task_obj.frame,
        "task": task_obj.kind,
        "method": method_obj.name,
        "theta": method_obj.weight if method_obj.name == "theta" else None,
        "weight": method_obj.weight,
        "implicit": method_obj.implicit,
        "alpha": law.alpha,
        "dt": path.dt,
        "n_steps": path.n_steps,
        "scenario": None,
        "q0": q0.tolist(),
        **({"start_posture": posture.describe(), "start_posture_origin": posture.origin} if posture else {}),
        **solver_obj.describe(),
        **law.inverse.describe(),
        **stepper.describe(),
        **(extra_params or {}),
    }
    meta: dict[str, object] = {
        "clik_pin_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "robot": loaded.describe(),
    }
    meta["backend"] = chosen
    if backend_note:
        meta["backend_note"] = backend_note
    if chosen == "core":
        if on_singular not in ON_SINGULAR:
            raise InvalidArgument(f"on_singular must be one of {ON_SINGULAR}, got {on_singular!r}")
        step_records: dict[str, Any] = {}
        result = simulate_core(
            law, method_obj, implicit_solver, stepper.integrator.space, q0,
            on_singular=on_singular, stop_rule=stop_rule or StopRule(), params=params, meta=meta,
            limit_log=recorder.log, step_records=step_records, bounds=stepper.bounds,
        )
        recorder.fill_from_core(step_records)
        return judge(result, stepper, recorder, tolerance=tolerance, warn=warn,
                     measures=step_records["singular_measure"])
    result = simulate(
        law, stepper, q0, on_singular=on_singular, stop_rule=stop_rule, params=params, meta=meta, callback=recorder,
        limit_log=recorder.log,
    )
    return judge(result, stepper, recorder, tolerance=tolerance, warn=warn)


def _target_width(target: Any) -> int:
    """The stored value width of a target given to :func:`run` (7 pose, 4 orientation, else its length)."""
    if isinstance(target, pin.SE3) or np.shape(target) == (4, 4) or (isinstance(target, tuple) and len(target) == 2):
        return 7
    if isinstance(target, pin.Quaternion) or np.shape(target) == (3, 3):
        return 4
    return int(np.size(target))


def run_batch(
    runs: Sequence[Mapping[str, Any]], workers: int | None = None, *, errors: str = "raise"
) -> list[Any]:
    """Several whole runs in one call, ``clik_pin.run(**run)`` each, on a pool of threads.

    The core releases the GIL for the whole loop of a run, so runs on the core overlap on
    ``workers`` threads (the Python parts of each run, building its objects and its result, do
    not). Runs the core does not cover take the Python path and gain nothing from the threads.

    Args:
        runs: Keyword arguments of :func:`clik_pin.run`, one mapping per run.
        workers: Threads; ``os.cpu_count()`` by default, 1 runs them in this thread.
        errors: ``"raise"``: the first run's error is raised; ``"return"``: a run that fails
            gives its :class:`~clik_pin.exceptions.ClikError` in its place and the others run
            on (a study records failed points instead of losing the batch).

    Returns:
        The results, in the order of ``runs`` (with ``errors="return"``, a
        :class:`~clik_pin.exceptions.ClikError` for each run that raised one).

    Raises:
        ClikError: With ``errors="raise"``, the first error of a run, as :func:`clik_pin.run` raises it.
        InvalidArgument: For a bad ``workers`` or ``errors``.
    """
    if errors not in ("raise", "return"):
        raise InvalidArgument(f"errors must be 'raise' or 'return', got {errors!r}")
    count = workers if workers is not None else (os.cpu_count() or 1)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidArgument(f"workers must be an integer >= 1, got {count!r}")

    def one(arguments: Mapping[str, Any]) -> Any:
        if errors == "raise":
            return run(**dict(arguments))
        try:
            return run(**dict(arguments))
        except ClikError as error:
            return error

    if count == 1 or len(runs) <= 1:
        return [one(arguments) for arguments in runs]
    with ThreadPoolExecutor(max_workers=min(count, len(runs))) as pool:
        return list(pool.map(one, runs))
