"""Study points on any arm: a problem (robot, task, path, start) and a method at one gain, as one CSV row.

A :class:`Problem` says everything a run needs except the method: the robot (a URDF path, an
example-robot-data name or the bundled arm), the task frame and kind, the path (to a target
pose, by a world offset, or a straight line as in the paper's eq. 50), N, T_s, θ[0], the inverse
and the limits. It is a small frozen value, cheap to send to a worker; :func:`build_problem`
turns it into the loaded robot, task and path, once per process and problem (a cache), so a
worker loads each robot once however many points it runs.

A :class:`StudyPoint` adds the method, ϑ, α, solver, iteration rule and backend.
:func:`evaluate_study_point` runs it and summarises the run in one row of :data:`SCHEMA`: the
point's parameters, max and final |error| per task axis, iterations, convergence, Theorem 1's
quantities along the run and a ``verdict``. A point that fails by itself (bad configuration,
singular start, a task the solver refuses, or any other exception of its run) is a row with
verdict ``"error"`` and the message, not a lost chunk.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import ClikError, InvalidArgument
from clik_pin.integrators import IterationRule, get_method
from clik_pin.study.sweep import Schema, number_key

BACKENDS = ("auto", "core", "python")  # interim: the study layer drops backend

#: Solver and iteration fields of explicit methods, which use neither.
NOT_USED = "-"
#: Task axes with their own error columns (the largest built-in task, a pose, has 6).
MAX_AXES = 6
#: The backend a point asks for when it does not care (see ``clik_pin.run``'s ``backend``).
AUTO = "auto"

Row = dict[str, Any]


@dataclass(frozen=True)
class Problem:
    """A robot, task, path and start configuration: what every point of a study shares.

    Exactly one path: ``target_pose`` (to a world pose), ``offset`` (+ ``rotate_deg``, a world
    displacement of the start), or ``line`` (start, displacement and eq. 51's reading, the
    paper's straight line).

    Attributes:
        robot: Robot spec for :func:`clik_pin.robot.load_robot`.
        frame: Task frame; the arm's end effector for known arms.
        task: Task kind (a key of :data:`clik_pin.tasks.TASKS`).
        mask: Axes to track (one 0/1 per task axis), or ``None`` for all.
        offset: World offset of the target from the start (dx, dy, dz) [m].
        rotate_deg: With ``offset``: roll-pitch-yaw about world axes [deg].
        target_pose: World pose (x, y, z [m], rx, ry, rz [deg]).
        line: ``(start, displacement, velocity_per_step)`` of :func:`clik_pin.paths.straight_line`.
        steps: N.
        dt: T_s [s].
        scaling: Time scaling of target paths (:data:`clik_pin.paths.SCALINGS`).
        q0: θ[0], or ``None`` for the arm's home (else neutral) configuration.
        inverse: Name of the generalized inverse (:data:`clik_pin.inverse.INVERSE_NAMES`).
        damping: Its damping, if any.
        limits: The joint limits: ``False`` (off), ``True`` (the model's, saturated) or ``"clamp"``
            (any ``limits`` of :func:`clik_pin.run`).
    """

    robot: str = "elbow3r"
    frame: str | None = None
    task: str = "pose"
    mask: tuple[int, ...] | None = None
    offset: tuple[float, ...] | None = None
    rotate_deg: tuple[float, ...] | None = None
    target_pose: tuple[float, ...] | None = None
    line: tuple[tuple[float, ...], tuple[float, ...], bool] | None = None
    steps: int = 300
    dt: float = 0.01
    scaling: str = "quintic"
    q0: tuple[float, ...] | None = None
    inverse: str = "minimum-norm"
    damping: float | None = None
    limits: bool | str = False

    def __post_init__(self) -> None:
        given = [name for name in ("offset", "target_pose", "line") if getattr(self, name) is not None]
        if len(given) != 1:
            raise InvalidArgument(
                "give the path as exactly one of --offset (with --rotate-deg), --target-pose or a scenario, "
                f"got {', '.join(given) or 'none'}"
            )

    @property
    def key(self) -> str:
        """A short identity of the problem (12 hex digits of the SHA-1 of its fields)."""
        text = json.dumps(asdict(self), sort_keys=True, default=list)
        return hashlib.sha1(text.encode()).hexdigest()[:12]

    def path_text(self) -> str:
        """The path in one line, for tables and CSVs."""
        if self.target_pose is not None:
            return "to pose " + " ".join(f"{value:g}" for value in self.target_pose)
        if self.offset is not None:
            text = "offset " + " ".join(f"{value:g}" for value in self.offset)
            return text + (" rotate " + " ".join(f"{v:g}" for v in self.rotate_deg) if self.rotate_deg else "")
        assert self.line is not None
        start, displacement, per_step = self.line
        kind = "per-step" if per_step else "velocity"
        return f"line from {' '.join(f'{v:g}' for v in start)} by {' '.join(f'{v:g}' for v in displacement)} ({kind})"


@dataclass(frozen=True)
class Built:
    """A problem loaded in this process (see :func:`build_problem`)."""

    robot: Any
    task: Any
    path: Any
    q0: NDArray[np.float64]


@functools.lru_cache(maxsize=16)
def build_problem(problem: Problem) -> Built:
    """The loaded robot, task, path and θ[0] of ``problem``: built once per process and problem.

    Raises:
        ClikError: For a robot, frame, task, path or θ[0] that cannot be used (the message says why).
    """
    from clik_pin.defaults import default_frame_of, start_configuration
    from clik_pin.paths import geodesic, offset_target, pose_target, straight_line
    from clik_pin.robot import load_robot
    from clik_pin.tasks import make_task
    from clik_pin.validation import as_vector, check_run_size

    robot = load_robot(problem.robot)
    frame = problem.frame or default_frame_of(robot)  # known arms by name or by their URDF's hash
    if frame is None:
        raise InvalidArgument(
            f"give --frame for robot {robot.name!r} (list them with `clik-pin robots {problem.robot}`)"
        )
    task = make_task(problem.task, robot.model, frame, mask=problem.mask)
    if problem.q0 is None:
        q0 = start_configuration(robot)
    elif len(problem.q0) != robot.model.nq:
        raise InvalidArgument(f"--q0 needs {robot.model.nq} values (nq of {robot.name}), got {len(problem.q0)}")
    else:
        q0 = as_vector(problem.q0, "--q0", robot.model.nq)
    check_run_size(problem.steps, robot.model.nq, task.value_size + task.dim)
    if problem.line is not None:
        start, displacement, per_step = problem.line
        path = straight_line(start, displacement, problem.steps, problem.dt, velocity_per_step=per_step)
    else:
        kind = getattr(task, "task", task).kind
        x0 = task.value(robot.model.createData(), q0)
        if problem.target_pose is not None:
            target = pose_target(kind, problem.target_pose)
        else:
            target = offset_target(kind, x0, problem.offset or (0.0, 0.0, 0.0), problem.rotate_deg or (0.0, 0.0, 0.0))
        path = geodesic(x0, target, problem.steps, problem.dt, ops=task, scaling=problem.scaling)
    return Built(robot=robot, task=task, path=path, q0=q0)


@dataclass(frozen=True)
class StudyPoint:
    """One run of a study: a problem and a method at one gain.

    Attributes:
        problem: The robot, task, path and start.
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        alpha: α ≥ 0 [1/s].
        theta: ϑ for ``method="theta"``, else ``None``.
        solver: Implicit solver (``"-"`` for explicit methods).
        iterations: Iteration rule (``"-"`` for explicit methods).
        backend: ``"auto"``, ``"core"`` or ``"python"``, passed to ``clik_pin.run`` (``"auto"``:
            the compiled core where it covers the run, see :mod:`clik_pin.backend`).
    """

    problem: Problem
    method: str
    alpha: float
    theta: float | None = None
    solver: str = "fixed-point"
    iterations: str = "paper"
    backend: str = AUTO

    @property
    def label(self) -> str:
        """``"it"``, ``"theta=0.65"`` ...: the method as tables name it."""
        return get_method(self.method, self.theta).label

    @property
    def key(self) -> tuple[str, ...]:
        """The point's identity in a CSV (:data:`KEY_COLUMNS`)."""
        return SCHEMA.key(self.fields())

    def fields(self) -> Row:
        """The point's own columns."""
        return {
            "problem": self.problem.key,
            "method": self.method,
            "label": self.label,
            "theta": self.theta,
            "alpha": self.alpha,
            "solver": self.solver,
            "iterations": self.iterations,
            "dt": self.problem.dt,
            "backend": self.backend,
        }

    def work_key(self) -> tuple[object, ...]:
        """Points with equal work keys run the same trajectory (ϑ = 1 is IE, ϑ = ½ is IT)."""
        method = get_method(self.method, self.theta)
        return (self.problem, method.weight, method.implicit, number_key(self.alpha), self.solver, self.iterations,
                self.backend)

    def cost(self) -> float:
        """Kinematics passes per step, roughly (for scheduling)."""
        if not get_method(self.method, self.theta).implicit:
            return float(self.problem.steps)
        return float(self.problem.steps) * (1.0 + IterationRule.parse(self.iterations).budget(self.alpha)[0])

    def own_fields(self) -> Row:
        """Method, ϑ and label: what differs between points that share one run."""
        return {"method": self.method, "theta": self.theta, "label": self.label}


#: Columns of a study row and their types (see :func:`evaluate_study_point`).
COLUMN_TYPES: dict[str, type] = {
    "problem": str,  # Problem.key: robot, task, path and start
    "robot": str,
    "frame": str,
    "task": str,
    "path": str,  # Problem.path_text()
    "steps": int,  # N
    "dt": float,  # T_s [s]
    "inverse": str,
    "method": str,
    "label": str,
    "theta": float,
    "weight": float,  # ϑ of the update law
    "implicit": bool,
    "alpha": float,  # α [1/s]
    "solver": str,
    "iterations": str,
    "backend": str,  # the backend asked for (auto | core | python)
    "backend_used": str,  # the backend that ran (the run's meta["backend"]; python before the compiled core)
    "max_iterations": int,  # iteration budget M of a step, 0 if explicit
    "verdict": str,  # ok | not-converged | diverged | singular | error (or the run's status)
    "max_error_norm": float,  # max_k ‖e[k]‖₂ [task unit]
    "final_error_norm": float,  # ‖e[K]‖₂
    **{f"max_error_{axis}": float for axis in range(MAX_AXES)},  # max_k |e_axis[k]|, empty past dim
    **{f"final_error_{axis}": float for axis in range(MAX_AXES)},  # |e_axis[K]|
    "steps_done": int,  # K
    "diverged": bool,
    "stop_reason": str,
    "converged_steps": int,
    "mean_iterations": float,
    "max_ratio": float,  # largest measured ratio of successive alterations
    "evaluations": int,
    "spectral_radius": float,  # max_k ρ(∂φ/∂θ[k+1]) (Theorem 1 module), NaN if not measured
    "lipschitz": float,
    "theorem1_bound": float,  # 1/(T_s ϑ) − nνη‖Δθ‖∞ along the run [1/s]
    "theorem1_holds": bool,
    "seconds": float,
}
#: The columns that identify a point.
KEY_COLUMNS = ("problem", "method", "theta", "alpha", "solver", "iterations", "dt", "backend")
SCHEMA = Schema(COLUMN_TYPES, KEY_COLUMNS)


def grid(
    problems: list[Problem] | tuple[Problem, ...],
    methods: list[str] | tuple[str, ...],
    alphas: list[float] | tuple[float, ...],
    *,
    thetas: tuple[float, ...] | list[float] = (),
    solvers: tuple[str, ...] | list[str] = ("fixed-point",),
    iterations: tuple[str, ...] | list[str] = ("paper",),
    backend: str = AUTO,
) -> list[StudyPoint]:
    """Every point of problems × methods (ϑ expanded) × solvers × rules × α, without duplicates.

    Raises:
        InvalidArgument: For an empty grid, ``"theta"`` without ϑ values, or a bad name or ϑ.
    """
    if not problems or not methods or not alphas:
        raise InvalidArgument("the grid is empty: give at least one problem, method and α")
    if backend not in BACKENDS:
        raise InvalidArgument(f"unknown backend {backend!r}; use one of {', '.join(BACKENDS)}")
    rules = [IterationRule.parse(rule).label for rule in iterations]
    points: list[StudyPoint] = []
    seen: set[tuple[str, ...]] = set()
    for problem in problems:
        for method in methods:
            if method == "theta" and not thetas:
                raise InvalidArgument("method 'theta' needs ϑ values: pass --thetas 0.35 0.65")
            for theta in [float(t) for t in thetas] if method == "theta" else [None]:
                implicit = get_method(method, theta).implicit
                for solver in solvers if implicit else [NOT_USED]:
                    for rule in rules if implicit else [NOT_USED]:
                        for alpha in alphas:
                            point = StudyPoint(problem, method, float(alpha), theta, solver, rule, backend)
                            if point.key not in seen:
                                seen.add(point.key)
                                points.append(point)
    return points


def evaluate_study_point(point: StudyPoint, bound: bool = True) -> Row:
    """Run one point and summarise it as a row of :data:`SCHEMA` (module docstring).

    Args:
        point: What to run.
        bound: Also evaluate Theorem 1's quantities and the exact contraction along the run
            (about N kinematic Hessians; NaN where the task or inverse has no exact derivative).
    """
    from clik_pin.inverse import make_inverse
    from clik_pin.law import ClikLaw
    from clik_pin.simulate import run
    from clik_pin.study.theorem1 import run_bound

    method = get_method(point.method, point.theta)
    problem = point.problem
    row: Row = {
        **point.fields(),
        "robot": problem.robot,
        "frame": problem.frame or "",
        "task": problem.task if problem.mask is None else f"{problem.task} mask {''.join(map(str, problem.mask))}",
        "path": problem.path_text(),
        "steps": problem.steps,
        "inverse": problem.inverse,
        "weight": method.weight,
        "implicit": method.implicit,
        "max_iterations": IterationRule.parse(point.iterations).budget(point.alpha)[0] if method.implicit else 0,
        "theorem1_holds": None,
    }
    row.update({name: math.nan for name, kind in COLUMN_TYPES.items() if kind is float and name not in row})
    started = time.perf_counter()
    try:
        built = build_problem(problem)
        inverse = make_inverse(problem.inverse, problem.damping)
        result = run(
            built.robot,
            built.task.frame,
            built.path,
            built.q0,
            task=built.task,
            method=point.method,
            theta=point.theta,
            alpha=point.alpha,
            solver=point.solver if method.implicit else "fixed-point",
            iterations=point.iterations if method.implicit else "paper",
            inverse=inverse,
            limits=problem.limits,
            on_singular="stop",
            warn=False,  # a study records verdicts in its rows, not as warnings
        )
    except Exception as error:  # noqa: BLE001 - a point that fails is a row, never a lost chunk
        reason = str(error) if isinstance(error, ClikError) else f"{type(error).__name__}: {error}"
        row.update(verdict="error", stop_reason=reason, diverged=True, steps_done=0, converged_steps=0,
                   evaluations=0, seconds=time.perf_counter() - started)
        return row
    errors = np.abs(result.error)
    ratios = result.ratio[np.isfinite(result.ratio)]
    row.update(
        frame=built.task.frame,
        verdict=str(result.status),  # clik_pin.status: ok, missed, diverged, singular, limited
        backend_used="core",
        max_error_norm=result.max_error_norm,
        final_error_norm=float(np.linalg.norm(result.error[-1])),
        steps_done=result.n_steps,
        diverged=result.diverged,
        stop_reason=result.stop_reason,
        converged_steps=int(np.sum(result.converged)),
        mean_iterations=float(np.mean(result.iterations)) if result.iterations.size else 0.0,
        max_ratio=float(np.max(ratios)) if ratios.size else math.nan,
        evaluations=int(np.sum(result.evaluations)),
    )
    for axis in range(min(errors.shape[1], MAX_AXES)):
        row[f"max_error_{axis}"] = float(np.max(errors[:, axis]))
        row[f"final_error_{axis}"] = float(errors[-1, axis])
    if bound and method.implicit:
        try:
            quantities = run_bound(result, ClikLaw(built.task, built.path, point.alpha, inverse=inverse))
        except (NotImplementedError, ClikError):
            quantities = None  # the task has no Jacobian derivatives: not measured
        if quantities is not None:
            row.update(
                theorem1_bound=quantities.bound(method.weight),
                theorem1_holds=quantities.holds(method.weight),
                spectral_radius=quantities.spectral_radius(method.weight),
                lipschitz=quantities.lipschitz(method.weight),
            )
    row["seconds"] = time.perf_counter() - started
    return row


def check_points(points: list[StudyPoint] | tuple[StudyPoint, ...]) -> None:
    """Make, before any run, the checks ``clik-pin run`` makes, for every point of a study.

    Each problem is built (robot, frame, task, θ[0], path: :func:`build_problem`, which also
    checks that N steps fit in memory), each method setting gets its step built once
    (method, ϑ, solver, iteration rule, inverse, limits, θ[0] inside the limits) and every α is
    checked with its iteration budget. So a study refuses bad input with the message and exit
    code of ``run`` instead of writing a CSV of ``error`` rows.

    Raises:
        ClikError: The first problem found (an :class:`InvalidArgument` for bad input).
    """
    from clik_pin.inverse import make_inverse
    from clik_pin.stepping import make_stepper
    from clik_pin.validation import non_negative

    settings: set[tuple[object, ...]] = set()
    for point in points:
        non_negative(point.alpha, "alpha", " [1/s]")
        method = get_method(point.method, point.theta)
        if method.implicit:
            IterationRule.parse(point.iterations).budget(point.alpha)
        if point.backend not in BACKENDS:
            raise InvalidArgument(f"unknown backend {point.backend!r}; use one of {', '.join(BACKENDS)}")
        setting = (point.problem, point.method, point.theta, point.solver, point.iterations)
        if setting in settings:
            continue
        settings.add(setting)
        problem = point.problem
        built = build_problem(problem)
        stepper = make_stepper(
            built.task, built.path, alpha=point.alpha, method=point.method, theta=point.theta,
            solver=point.solver if method.implicit else "fixed-point",
            iterations=point.iterations if method.implicit else "paper",
            inverse=make_inverse(problem.inverse, problem.damping), limits=problem.limits,
        )
        if stepper.joint_limits is not None:
            stepper.joint_limits.check(built.q0)
        if problem.limits is False:  # the inverse refuses a task it cannot serve at the first step (a tall J)
            _check_inverse(built, make_inverse(problem.inverse, problem.damping))


def _check_inverse(built: Built, inverse: Any) -> None:
    """Apply ``inverse`` once at θ[0], as the first step will: its usage errors now, a singular start later."""
    from clik_pin.exceptions import SingularJacobian

    _, jacobian = built.task.kinematics(built.robot.model.createData(), built.q0)
    try:
        inverse.apply(jacobian, np.zeros(jacobian.shape[0]))
    except SingularJacobian:
        pass  # a run outcome (status singular), not bad input
