"""Study points on any arm: a problem (robot, task, path, start) and a method at one gain, as one CSV row.

A :class:`Problem` says everything a run needs except the method: the robot (a URDF path, an
example-robot-data name or the bundled arm), the task frame and kind, the path (to a target
pose, by a world offset, or a straight line as in the paper's eq. 50), N, T_s, θ[0], the inverse
and the limits. It is a small frozen value, cheap to send to a worker; :func:`build_problem`
turns it into the loaded robot, task and path, once per process and problem (a cache), so a
worker loads each robot once however many points it runs.

A :class:`StudyPoint` adds the method, ϑ, α, solver and iteration rule.
:func:`evaluate_point` runs it and summarises the run in one row of :data:`SCHEMA`: the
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
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from clik_pin.backend import task_kinematics
from clik_pin.exceptions import ClikError, InvalidArgument
from clik_pin.integrators import IterationRule, get_method
from clik_pin.study.sweep import Schema, number_key

#: Solver and iteration fields of explicit methods, which use neither.
NOT_USED = "-"
#: Task axes with their own error columns (the largest built-in task, a pose, has 6).
MAX_AXES = 6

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
        tasks: A task stack's TOML text (``--tasks FILE``, docs/task-files.md), the path then
            being each task's to its target; the text itself, so that a remote worker needs no file.
        tasks_source: The task file's name, for messages and tables.
        free_base: Let a floating base move (``--free-base``, or the task file's ``free_base``).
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
    tasks: str | None = None
    tasks_source: str | None = None
    free_base: bool = False

    def __post_init__(self) -> None:
        given = [name for name in ("offset", "target_pose", "line", "tasks") if getattr(self, name) is not None]
        if len(given) != 1:
            raise InvalidArgument(
                "give the path as exactly one of --offset (with --rotate-deg), --target-pose, --tasks or a scenario, "
                f"got {', '.join(given) or 'none'}"
            )

    @functools.cached_property
    def key(self) -> str:
        """A short identity of the problem (12 hex digits of the SHA-1 of its fields), computed once.

        The fields a task file added (``tasks``, ``tasks_source``, ``free_base``) enter only when
        set, so a single-task problem keeps the key it had before them (its CSVs resume).
        """
        fields = asdict(self)
        for name, unset in (("tasks", None), ("tasks_source", None), ("free_base", False)):
            if fields[name] == unset:
                del fields[name]
        text = json.dumps(fields, sort_keys=True, default=list)
        return hashlib.sha1(text.encode()).hexdigest()[:12]

    def path_text(self) -> str:
        """The path in one line, for tables and CSVs."""
        if self.tasks is not None:
            return f"tasks {self.tasks_source or '<text>'}"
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
    from clik_pin.tasks import MaskedTask, make_task
    from clik_pin.validation import as_vector, check_run_size

    if problem.tasks is not None:
        return _build_stack_problem(problem)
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
        kind = (task.task if isinstance(task, MaskedTask) else task).kind
        x0 = task_kinematics(task, q0)[0]
        if problem.target_pose is not None:
            target = pose_target(kind, problem.target_pose)
        else:
            target = offset_target(kind, x0, problem.offset or (0.0, 0.0, 0.0), problem.rotate_deg or (0.0, 0.0, 0.0))
        path = geodesic(x0, target, problem.steps, problem.dt, ops=task, scaling=problem.scaling)
    return Built(robot=robot, task=task, path=path, q0=q0)


def _build_stack_problem(problem: Problem) -> Built:
    """:func:`build_problem` of a task file: its stack on the robot, each task to its target from θ[0]."""
    from clik_pin.defaults import start_configuration
    from clik_pin.paths import geodesic
    from clik_pin.robot import load_robot
    from clik_pin.stacking import build_stack, stack_target
    from clik_pin.taskfile import parse_task_text
    from clik_pin.validation import as_vector, check_run_size

    assert problem.tasks is not None
    task_file = parse_task_text(problem.tasks, problem.tasks_source or "<tasks>")
    robot = load_robot(problem.robot)
    task_file.check(robot.model)
    stack = build_stack(task_file.tasks, robot.model)
    if problem.q0 is not None:
        q0 = as_vector(problem.q0, "--q0", robot.model.nq)
    elif task_file.q0 is not None:  # its length checked against the model by task_file.check
        q0 = np.array(task_file.q0, dtype=float)
    else:
        q0 = start_configuration(robot)
    check_run_size(problem.steps, robot.model.nq, stack.value_size + stack.dim)
    start = task_kinematics(stack, q0)[0]
    path = geodesic(start, stack_target(stack, task_file.tasks, start), problem.steps, problem.dt, ops=stack,
                    scaling=problem.scaling)
    return Built(robot=robot, task=stack, path=path, q0=q0)


@dataclass(frozen=True)
class RowLayout:
    """What the rows of one kind of sweep hold: data that :func:`evaluate_point` reads.

    The evaluator computes one summary of each run (the point's own fields, the run's error,
    iterations, verdict, Theorem 1's quantities, and the layout's extra summaries) and writes
    into the row the columns of ``schema``, each from the summary entry of its name (or of its
    name in ``sources``). Theorem 1's quantities of an explicit method (η, ν, ‖Δθ‖∞) are computed
    only when the schema has columns for them.

    Attributes:
        schema: The row's columns.
        sources: Column → summary entry, where the column has another name (the reproduction's
            ``steps`` is the summary's ``steps_done``).
        failures: ``"row"``: a run that raises is a row with verdict ``error`` and the message;
            ``"raise"``: the error propagates (the reproduction's fixed scenarios must run).
        summaries: Extra ``summary(point, result, built) -> Row`` entries (the reproduction's
            error decomposition); module-level functions, so that a layout pickles.
    """

    schema: Schema
    sources: tuple[tuple[str, str], ...] = ()
    failures: str = "row"
    summaries: tuple[Callable[[Any, Any, Built], Row], ...] = ()

    @property
    def verdict(self) -> bool:
        """Whether the rows hold the run's verdict (a ``verdict`` column): only then is a run judged."""
        return "verdict" in self.schema.column_types

    def row(self, summary: Row) -> Row:
        """The row of ``summary``: the schema's columns, in order."""
        sources = dict(self.sources)
        return {name: summary.get(sources.get(name, name)) for name in self.schema.columns}


#: Columns of a study row and their types (see :func:`evaluate_point`).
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
KEY_COLUMNS = ("problem", "method", "theta", "alpha", "solver", "iterations", "dt")
#: Columns of study files written while a point chose its engine (``--backend``, before the compiled
#: core became the only one): read and dropped, so those files still load and resume.
RETIRED_COLUMNS = ("backend", "backend_used")
SCHEMA = Schema(COLUMN_TYPES, KEY_COLUMNS, retired=RETIRED_COLUMNS)
#: The layout of a study row.
LAYOUT = RowLayout(SCHEMA)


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
    """

    problem: Problem
    method: str
    alpha: float
    theta: float | None = None
    solver: str = "fixed-point"
    iterations: str = "paper"

    #: The rows of study points (:data:`LAYOUT`).
    layout: ClassVar[RowLayout] = LAYOUT

    @property
    def label(self) -> str:
        """``"it"``, ``"theta=0.65"`` ...: the method as tables name it."""
        return get_method(self.method, self.theta).label

    @functools.cached_property
    def key(self) -> tuple[str, ...]:
        """The point's identity in a CSV (:data:`KEY_COLUMNS`), computed once (the sweep engine asks often)."""
        return SCHEMA.key(self.fields())

    def fields(self) -> Row:
        """The point's own columns: its method and gain, and its problem as text."""
        problem = self.problem
        return {
            "problem": problem.key,
            "robot": problem.robot,
            "frame": problem.frame or "",
            "task": problem.task if problem.mask is None else f"{problem.task} mask {''.join(map(str, problem.mask))}",
            "path": problem.path_text(),
            "steps": problem.steps,
            "dt": problem.dt,
            "inverse": problem.inverse,
            "method": self.method,
            "label": self.label,
            "theta": self.theta,
            "alpha": self.alpha,
            "solver": self.solver,
            "iterations": self.iterations,
        }

    def work_key(self) -> tuple[object, ...]:
        """Points with equal work keys run the same trajectory (ϑ = 1 is IE, ϑ = ½ is IT)."""
        method = get_method(self.method, self.theta)
        return (self.problem, method.weight, method.implicit, number_key(self.alpha), self.solver, self.iterations)

    def cost(self) -> float:
        """Kinematics passes per step, roughly (for scheduling)."""
        if not get_method(self.method, self.theta).implicit:
            return float(self.problem.steps)
        return float(self.problem.steps) * (1.0 + IterationRule.parse(self.iterations).budget(self.alpha)[0])

    def own_fields(self) -> Row:
        """Method, ϑ and label: what differs between points that share one run."""
        return {"method": self.method, "theta": self.theta, "label": self.label}


def grid(
    problems: list[Problem] | tuple[Problem, ...],
    methods: list[str] | tuple[str, ...],
    alphas: list[float] | tuple[float, ...],
    *,
    thetas: tuple[float, ...] | list[float] = (),
    solvers: tuple[str, ...] | list[str] = ("fixed-point",),
    iterations: tuple[str, ...] | list[str] = ("paper",),
) -> list[StudyPoint]:
    """Every point of problems × methods (ϑ expanded) × solvers × rules × α, without duplicates.

    Raises:
        InvalidArgument: For an empty grid, ``"theta"`` without ϑ values, or a bad name or ϑ.
    """
    if not problems or not methods or not alphas:
        raise InvalidArgument("the grid is empty: give at least one problem, method and α")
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
                            point = StudyPoint(problem, method, float(alpha), theta, solver, rule)
                            if point.key not in seen:
                                seen.add(point.key)
                                points.append(point)
    return points


class RunPoint(Protocol):
    """What :func:`evaluate_point` needs of a point (a :class:`StudyPoint`, the reproduction's ``SweepPoint``)."""

    layout: ClassVar[RowLayout]

    @property
    def problem(self) -> Problem:
        """The robot, task, path, start, inverse and limits of the run."""
        ...

    @property
    def method(self) -> str:
        """The method's name."""
        ...

    @property
    def theta(self) -> float | None:
        """ϑ of ``method="theta"``."""
        ...

    @property
    def alpha(self) -> float:
        """α [1/s]."""
        ...

    @property
    def solver(self) -> str:
        """The implicit solver (``"-"`` for explicit methods)."""
        ...

    @property
    def iterations(self) -> str:
        """The iteration rule (``"-"`` for explicit methods)."""
        ...

    def fields(self) -> Row:
        """The point's own columns."""
        ...


#: Theorem 1's columns that an explicit method has too (the others need the implicit weight ϑ).
EXPLICIT_BOUND_COLUMNS = ("eta", "nu", "dtheta_next")


@functools.lru_cache(maxsize=16)
def _inverse(name: str, damping: float | None) -> Any:
    """The named inverse (stateless, so one per process and name serves every run)."""
    from clik_pin.inverse import make_inverse

    return make_inverse(name, damping)


def _spec(
    built: Built, inverse: Any, method: str, theta: float | None, alpha: float, solver: str, iterations: str,
    limits: bool | str, free_base: bool,
) -> Any:
    """The :class:`~clik_pin.spec.ClikSpec` of a point on its built problem (explicit methods take no solver)."""
    from clik_pin.spec import ClikSpec

    implicit = get_method(method, theta).implicit
    return ClikSpec(
        task=built.task,
        method=method,
        theta=theta,
        alpha=alpha,
        solver=solver if implicit else "fixed-point",
        iterations=iterations if implicit else "paper",
        inverse=inverse,
        limits=limits,
        free_base=free_base,
    )


#: :func:`_gain_runs`' cache: (problem, method, ϑ, solver, iterations) → GainRuns, oldest first.
_GAIN_RUNS: OrderedDict[tuple[object, ...], Any] = OrderedDict()
_GAIN_RUNS_SIZE = 64


def _gain_runs(problem: Problem, method: str, theta: float | None, solver: str, iterations: str, alpha: float) -> Any:
    """The runs of one problem and method setting at any α (:class:`clik_pin.simulate.GainRuns`), once per process.

    Set up (and checked) with the first point's ``alpha``, which is not part of the key: each run
    checks its own α (:meth:`~clik_pin.simulate.GainRuns.law`).
    """
    from clik_pin.simulate import GainRuns

    key = (problem, method, theta, solver, iterations)
    runs = _GAIN_RUNS.get(key)
    if runs is None:
        built = build_problem(problem)
        spec = _spec(built, _inverse(problem.inverse, problem.damping), method, theta, alpha, solver, iterations,
                     problem.limits, problem.free_base)
        runs = _GAIN_RUNS[key] = GainRuns(built.robot, built.task.frame, built.path, built.q0, spec,
                                          on_singular="stop")
        while len(_GAIN_RUNS) > _GAIN_RUNS_SIZE:
            _GAIN_RUNS.popitem(last=False)
    return runs


def evaluate_point(point: RunPoint, bound: bool = True) -> Row:
    """Run one point and summarise it as a row of its layout (``point.layout``, see :class:`RowLayout`).

    The one evaluator of studies and of the reproduction: the run is :func:`clik_pin.run` on the
    point's problem (built once per process, :func:`build_problem`) with ``on_singular="stop"``
    and no warnings (a sweep records verdicts in its rows); a run that blows up or meets a
    singular Jacobian is kept and marked ``diverged``. A layout without a ``verdict`` column (the
    reproduction's, :attr:`RowLayout.verdict`) has nothing to judge: its run is the core's records
    of the same run, on a :class:`clik_pin.simulate.GainRuns` set up once per problem and method
    setting (the same rows, without building and judging a ``Result`` per point).

    Args:
        point: What to run.
        bound: Also evaluate Theorem 1's quantities and the exact contraction along the run
            (about N kinematic Hessians; NaN where the task or inverse has no exact derivative).

    Returns:
        The row (the layout's columns, in order).

    Raises:
        ClikError: Only with a layout whose ``failures`` is ``"raise"``: the run's error.
    """
    from clik_pin.law_spec import LawSpec
    from clik_pin.simulate import run
    from clik_pin.study.theorem1 import run_bound

    layout = point.layout
    method = get_method(point.method, point.theta)
    problem = point.problem
    summary: Row = {
        **point.fields(),
        "weight": method.weight,
        "implicit": method.implicit,
        "max_iterations": IterationRule.parse(point.iterations).budget(point.alpha)[0] if method.implicit else 0,
        "theorem1_holds": None,
    }
    summary.update({name: math.nan for name, kind in layout.schema.column_types.items()
                    if kind is float and name not in summary})
    started = time.perf_counter()
    law = None
    try:
        built = build_problem(problem)
        inverse = _inverse(problem.inverse, problem.damping)
        if layout.verdict:
            spec = _spec(built, inverse, point.method, point.theta, point.alpha, point.solver, point.iterations,
                         problem.limits, problem.free_base)
            # a sweep records verdicts in its rows, not as warnings
            result: Any = run(built.robot, built.task.frame, built.path, built.q0, spec, on_singular="stop",
                              warn=False)
        else:  # no verdict to judge: the core's records of a run set up once per setting
            runs = _gain_runs(problem, point.method, point.theta, point.solver, point.iterations, point.alpha)
            law = runs.law(point.alpha)
            result = runs.records(point.alpha, law)
    except Exception as error:  # noqa: BLE001 - a point that fails is a row, never a lost chunk
        if layout.failures == "raise":
            raise
        reason = str(error) if isinstance(error, ClikError) else f"{type(error).__name__}: {error}"
        summary.update(verdict="error", stop_reason=reason, diverged=True, steps_done=0, converged_steps=0,
                       evaluations=0, seconds=time.perf_counter() - started)
        return layout.row(summary)
    errors = np.abs(result.error)
    ratios = result.ratio[np.isfinite(result.ratio)]
    summary.update(
        frame=built.task.frame,
        # clik_pin.status: ok, missed, diverged, singular, limited
        verdict=str(result.status) if layout.verdict else None,
        max_error_norm=float(np.max(np.linalg.norm(result.error, axis=1))),  # Result.max_error_norm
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
        summary[f"max_error_{axis}"] = float(np.max(errors[:, axis]))
        summary[f"final_error_{axis}"] = float(errors[-1, axis])
    for extra in layout.summaries:
        summary.update(extra(point, result, built))
    explicit_columns = any(name in layout.schema.column_types for name in EXPLICIT_BOUND_COLUMNS)
    if bound and (method.implicit or explicit_columns):
        try:
            if law is None:
                law = LawSpec.make(built.task, built.path, point.alpha, inverse)
            quantities = run_bound(result, law)
        except (NotImplementedError, ClikError):
            quantities = None  # the task has no Jacobian derivatives: not measured
        if quantities is not None:
            summary.update(eta=quantities.eta, nu=quantities.nu, dtheta_next=quantities.dtheta_next)
            if method.implicit:
                summary.update(
                    theorem1_bound=quantities.bound(method.weight),
                    theorem1_holds=quantities.holds(method.weight),
                    spectral_radius=quantities.spectral_radius(method.weight),
                    lipschitz=quantities.lipschitz(method.weight),
                )
    summary["seconds"] = time.perf_counter() - started
    return layout.row(summary)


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
            free_base=problem.free_base,
        )
        if stepper.joint_limits is not None:
            stepper.joint_limits.check(built.q0)
        if problem.limits is False:  # the inverse refuses a task it cannot serve at the first step (a tall J)
            _check_inverse(built, make_inverse(problem.inverse, problem.damping))


def _check_inverse(built: Built, inverse: Any) -> None:
    """Apply ``inverse`` once at θ[0] on the core, as the first step will: usage errors now, a singular start later."""
    from clik_pin.backend import core_model
    from clik_pin.exceptions import SingularJacobian
    from clik_pin.inverse import core_law_inverse

    jacobian = task_kinematics(built.task, built.q0)[1]
    try:
        core_law_inverse(inverse).apply(core_model(built.robot.model), jacobian, np.zeros(jacobian.shape[0]), built.q0)
    except SingularJacobian:
        pass  # a run outcome (status singular), not bad input
