"""Run CLIK along a whole path on the compiled core: :func:`run`, and :func:`run_batch` for many.

A run is built once (:func:`prepare_run`: robot, task, path, stepper, the parameters and
provenance the result records), run by the core (:func:`clik_pin.backend.simulate_core`), and
judged (:func:`clik_pin.stepping.judge`). :mod:`clik_pin.reference` runs the same prepared run
on the plain-Python reference numerics, for the tests. :class:`GainRuns` runs one prepared
problem at many gains α and returns the core's records without a verdict (for sweeps whose rows
hold none, as the paper reproduction's).
"""

from __future__ import annotations

import datetime
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from clik_pin import defaults
from clik_pin._version import __version__
from clik_pin.backend import check_covered, simulate_core, task_kinematics
from clik_pin.exceptions import ClikError, InvalidArgument, SingularJacobian
from clik_pin.integrators import StepRecord
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.law_spec import LawSpec
from clik_pin.paths import DesiredPath, geodesic
from clik_pin.poses import task_value
from clik_pin.result import Result, RunRecord
from clik_pin.robot import Robot, load_robot
from clik_pin.spec import ClikSpec
from clik_pin.stepping import LimitRecorder, Stepper, judge, make_stepper
from clik_pin.stops import StopRule
from clik_pin.tasks import Task, TaskStack, make_task, value_width
from clik_pin.validation import as_vector

ON_SINGULAR = ("raise", "stop")


def run(
    robot: str | pin.Model | pin.RobotWrapper | Robot | None = None,
    frame: str | int | None = None,
    path: DesiredPath | pin.SE3 | pin.Quaternion | npt.ArrayLike | None = None,
    q0: npt.ArrayLike | None = None,
    spec: ClikSpec | None = None,
    *,
    on_singular: str = "raise",
    stop_rule: StopRule | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
    warn: bool = True,
    extra_params: dict[str, object] | None = None,
    **overrides: Any,
) -> Result:
    """Run CLIK with one method over a whole path, and judge whether it followed it.

    Give ``path`` with ``robot``, ``frame`` and ``q0`` (the paper's named scenarios run through
    :func:`clik_pin.paper.run_scenario`, which keeps the paper's own settings). How to track it is
    a :class:`~clik_pin.spec.ClikSpec` (``spec``) and/or its fields as keywords (``method``,
    ``alpha``, ``theta``, ``task``, ``solver``, ``iterations``, ``inverse``, ``limits``,
    ``velocity_limits``, ``tolerance``, ``free_base``), which override the spec's. The defaults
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
        spec: The solver's specification; :class:`~clik_pin.spec.ClikSpec`'s defaults when ``None``.
        on_singular: ``"raise"`` re-raises :class:`~clik_pin.exceptions.SingularJacobian` naming
            the step; ``"stop"`` ends the run there and marks it (for sweeps).
        stop_rule: Divergence limits.
        callback: Called as ``callback(k, record)`` after each step (e.g. by a live viewer or a
            progress bar); the core calls it. What it raises ends the run.
        warn: Whether to issue the result's warnings as :class:`~clik_pin.exceptions.ClikWarning`.
        extra_params: More entries for ``result.params`` (they win over the run's own).
        **overrides: Fields of :class:`~clik_pin.spec.ClikSpec` (see there); a floating base (a
            free-flyer or planar root joint) is held bit for bit unless ``free_base=True``, and
            ``result.params["base"]`` says which.

    Returns:
        The result with all parameters, its ``status`` and ``warnings`` (see
        :mod:`clik_pin.status`), and per step the joints held at a limit and the task scale.

    Raises:
        ClikError: For bad input (its subclasses name the problem; an unknown keyword is named
            with the fields a spec has) or a singular Jacobian.
    """
    chosen = ClikSpec.of(spec, overrides)
    prepared = prepare_run(robot, frame, path, q0, chosen, on_singular=on_singular, extra_params=extra_params,
                           callback=callback)
    check_covered(prepared.law, prepared.implicit_solver)
    step_records: dict[str, Any] = {}
    records = simulate_core(
        prepared.law, prepared.stepper.method, prepared.implicit_solver, prepared.stepper.clamp, prepared.q0,
        on_singular=on_singular, stop_rule=stop_rule or StopRule(), params=prepared.params, meta=prepared.meta,
        limit_log=prepared.recorder.log, step_records=step_records, bounds=prepared.stepper.bounds,
        callback=callback,
    )
    prepared.recorder.fill_from_core(step_records)
    return judge(records, prepared.stepper, prepared.recorder, tolerance=chosen.tolerance, warn=warn,
                 measures=step_records["singular_measure"])


@dataclass(frozen=True)
class PreparedRun:
    """A run built and checked, ready for an engine (:func:`prepare_run`).

    Attributes:
        stepper: The task, law, method, solver and limits.
        q0: θ[0], shape (nq,).
        params: What ``result.params`` records.
        meta: What ``result.meta`` records (provenance).
        recorder: The per-step record of the limits.
    """

    stepper: Stepper
    q0: npt.NDArray[np.float64]
    params: dict[str, object]
    meta: dict[str, object]
    recorder: LimitRecorder

    @property
    def law(self) -> LawSpec:
        """The run's law (its description: task, path, α, inverse)."""
        return self.stepper.law

    @property
    def implicit_solver(self) -> ImplicitSolver | None:
        """The implicit solver, or ``None`` for an explicit method."""
        return self.stepper.solver if self.stepper.method.implicit else None


def prepare_run(
    robot: str | pin.Model | pin.RobotWrapper | Robot | None,
    frame: str | int | None,
    path: DesiredPath | pin.SE3 | pin.Quaternion | npt.ArrayLike | None,
    q0: npt.ArrayLike | None,
    spec: ClikSpec,
    *,
    on_singular: str = "raise",
    extra_params: dict[str, object] | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
) -> PreparedRun:
    """Everything of :func:`run` before an engine runs it: arguments checked, objects built.

    Raises:
        ClikError: For bad input (as :func:`run`).
    """
    if on_singular not in ON_SINGULAR:
        raise InvalidArgument(f"on_singular must be one of {ON_SINGULAR}, got {on_singular!r}")
    if path is None:
        raise InvalidArgument(
            "no desired path: pass path=DesiredPath(...) (e.g. straight_line), "
            "or run a named scenario with clik_pin.paper.run_scenario('paper', ...)"
        )
    loaded = load_robot("elbow3r" if robot is None else robot)
    task = spec.task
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
        width = path.x_d.shape[1] if isinstance(path, DesiredPath) else value_width(path)
        kind = defaults.task_kind_for(width) if task is None else task
        task_obj = make_task(kind, loaded.model, frame)
    posture = None
    if q0 is None:
        posture = defaults.start_posture(loaded)
        q0 = posture.q
    else:
        q0 = as_vector(q0, "q0", loaded.model.nq)
    if not isinstance(path, DesiredPath):  # a target: the geodesic to it from where θ[0] puts the frame
        start = task_kinematics(task_obj, q0)[0]
        target = task_value(path, task_obj.value_size, "the target")
        task_obj.check_values(target[None], "the target")
        path = geodesic(start, target, defaults.TARGET_STEPS, defaults.DT, ops=task_obj)
    stepper = make_stepper(task_obj, path, **spec.stepper_options())
    if stepper.joint_limits is not None:
        stepper.joint_limits.check(q0)
    recorder = LimitRecorder(stepper, path.n_steps, callback)
    law, method_obj, solver_obj = stepper.law, stepper.method, stepper.solver
    params: dict[str, object] = {
        "robot": loaded.source,
        "frame": task_obj.frame,
        "task": task_obj.kind,
        **({"stack": task_obj.describe()["tasks"]} if isinstance(task_obj, TaskStack) else {}),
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
    return PreparedRun(stepper, q0, params, meta, recorder)


class GainRuns:
    """Runs that differ only in the gain α: built and checked once, each run the core's records, no verdict.

    :func:`run` builds a run's objects, its :class:`~clik_pin.result.Result` and its verdict
    (:mod:`clik_pin.status`) each time; a sweep whose rows hold no verdict (the paper
    reproduction's) needs only the core's records of each α. This prepares the run once
    (:func:`prepare_run` with every check of :func:`run`), and :meth:`records` runs it at any α on
    the core with the same configuration :func:`run` gives it (the law of eq. 8-9 at that α, the
    same method, solver, inverse and limits), after the same checks of α (≥ 0, and an iteration
    budget M = ⌊5(1+α)⌋ that fits, eq. 52).

    Args:
        robot, frame, path, q0, spec: As :func:`run` (``spec.alpha`` is the α of the checks made here).
        on_singular: As :func:`run`.
        stop_rule: Divergence limits.

    Raises:
        ClikError: For bad input, as :func:`run` raises it.
    """

    def __init__(
        self,
        robot: str | pin.Model | pin.RobotWrapper | Robot | None,
        frame: str | int | None,
        path: DesiredPath,
        q0: npt.ArrayLike | None,
        spec: ClikSpec,
        *,
        on_singular: str = "raise",
        stop_rule: StopRule | None = None,
    ) -> None:
        prepared = prepare_run(robot, frame, path, q0, spec, on_singular=on_singular)
        check_covered(prepared.law, prepared.implicit_solver)
        self.prepared = prepared
        self.spec = spec
        self.on_singular = on_singular
        self.stop_rule = stop_rule or StopRule()
        rule = getattr(prepared.stepper.solver, "rule", None)
        #: The iteration rule whose budget each α must fit (implicit methods), else ``None``.
        self._rule = rule if prepared.stepper.method.implicit else None

    def law(self, alpha: float) -> LawSpec:
        """The run's law at gain ``alpha`` (its task, path and inverse).

        Raises:
            InvalidArgument: For a negative or non-finite α, or one whose iteration budget does not fit.
        """
        law = self.prepared.law.at_gain(alpha)  # checks α
        if self._rule is not None:
            self._rule.budget(law.alpha)
        return law

    def records(self, alpha: float, law: LawSpec | None = None) -> RunRecord:
        """The core's records of the run at gain ``alpha`` (``law``: :meth:`law` of it, if already made).

        ``diverged`` is as a :class:`~clik_pin.result.Result` has it (a stop at a singular
        Jacobian is not a divergence); ``params`` and ``meta`` are empty (a row does not hold them).

        Raises:
            InvalidArgument: As :meth:`law`.
            SingularJacobian: With ``on_singular="raise"``.
        """
        law = law if law is not None else self.law(alpha)
        prepared = self.prepared
        records = simulate_core(
            law, prepared.stepper.method, prepared.implicit_solver, prepared.stepper.clamp, prepared.q0,
            on_singular=self.on_singular, stop_rule=self.stop_rule, params={}, meta={},
            bounds=prepared.stepper.bounds,
        )
        singular = bool(records.stop_reason) and records.stop_reason.startswith(SingularJacobian.MESSAGE_START)
        return records._replace(diverged=records.diverged and not singular) if singular else records


def run_batch(
    runs: Sequence[Mapping[str, Any]], workers: int | None = None, *, errors: str = "raise"
) -> list[Any]:
    """Several whole runs in one call, ``clik_pin.run(**run)`` each, on a pool of threads.

    The core releases the GIL for the whole loop of a run, so runs overlap on ``workers``
    threads (the Python parts of each run, building its objects and its result, do not).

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
