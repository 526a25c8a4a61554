"""Which implementation runs a CLIK run: the compiled core (``clik_pin._core``) or the Python path.

The Python modules (tasks, inverse, law, integrators, limits, simulate) are the readable
reference; the compiled core mirrors them on Pinocchio's C++ API (``docs/core.md``) and must give
the same numbers (``tests/test_core_*.py``). This module decides which one runs, converts a run's
Python objects into the core's configuration, and turns the core's records back into a
:class:`~clik_pin.result.Result`.

Backends: ``"auto"`` (the core whenever it covers the combination, else Python, saying why in
``result.meta["backend_note"]``), ``"core"`` (the core or an error naming what it does not cover),
``"python"``. The environment variable ``CLIK_PIN_BACKEND=python`` forces the Python path
everywhere (the extension is not even loaded; an explicit ``backend="core"`` then fails, naming
the variable).

The core covers: the built-in tasks (position, orientation, pose, planar-position, planar-pose,
and a mask on any of them), the inverses minimum-norm, damped, singularity-robust and
task-priority over one of them with a posture or joint-centring objective, every method, the
fixed-point solver with every iteration rule, Newton (minimum-norm inverse; not on planar tasks
nor on a masked orientation or pose) and quasi-Newton, joint position and velocity limits, both
saturated as constraints of the step (SNS, ``limits="saturate"``, the default on a model with
limits; :mod:`clik_pin.saturation`) and clamped after each ⊕ (``limits="clamp"``). User tasks
(:class:`~clik_pin.tasks.UserTask` and vector subclasses of :class:`~clik_pin.tasks.Task`) run
on the core too, which calls their ``kinematics`` back for f and J (not with Newton, nor for
Theorem 1: they give no Jacobian derivatives), and so do generalized inverses of the user's
(:class:`~clik_pin.inverse.GeneralizedInverse` subclasses), whose ``apply(J, t)`` the core calls
back. Not covered (Python runs): subclasses of the built-in tasks and inverses, tasks of the
user's on a Lie group (their own error or ⊕), user inverses with a null-space term of their own
(``apply_at``), a per-step ``callback``, any other configuration space.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import warnings
from collections import OrderedDict
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import FixedPoint, IterationRule, Newton, PinocchioSpace, QuasiNewton, get_method
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.integrators.methods import Method
from clik_pin.integrators.newton import newton_budget
from clik_pin.inverse import (
    DampedLeastSquares,
    GeneralizedInverse,
    JointCentering,
    MinimumNorm,
    Posture,
    SingularityRobust,
    TaskPriority,
)
from clik_pin.law import ClikLaw
from clik_pin.limits import LimitedSpace, LimitLog
from clik_pin.poses import ROTATION_TOLERANCE
from clik_pin.result import Result
from clik_pin.saturation import VelocityBounds
from clik_pin.stops import StopRule, core_stop_reason
from clik_pin.tasks import MaskedTask, OrientationTask, PlanarPoseTask, PlanarPositionTask, PoseTask, PositionTask, Task

BACKENDS = ("auto", "core", "python")
#: Environment variable that forces a backend (``python``) for every run and controller.
ENVIRONMENT_VARIABLE = "CLIK_PIN_BACKEND"

_TASKS: dict[type[Task], str] = {
    PositionTask: "position",
    OrientationTask: "orientation",
    PoseTask: "pose",
    PlanarPositionTask: "planar-position",
    PlanarPoseTask: "planar-pose",
}
_PRIMARY_INVERSES = (MinimumNorm, DampedLeastSquares, SingularityRobust)


def _load_core() -> tuple[Any, str]:
    """The compiled module and ``""``, or ``None`` and why it is not used.

    Raises:
        ImportError: If the core was built against another pin than the one installed (its
            libpinocchio ABI would not match); the message says how to fix it.
    """
    if os.environ.get(ENVIRONMENT_VARIABLE, "").strip().lower() == "python":
        return None, f"{ENVIRONMENT_VARIABLE}=python"
    try:
        _core_build = importlib.import_module("clik_pin._core_build")
    except ImportError:
        return None, "the compiled core is not built (install clik-pin with a C++17 compiler: pip install -e .)"
    installed = importlib.metadata.version("pin")
    if installed != _core_build.PIN_VERSION:
        raise ImportError(
            f"clik_pin's compiled core was built against pin {_core_build.PIN_VERSION} but pin {installed} is "
            f"installed (libpinocchio's ABI differs between versions): reinstall clik-pin (pip install -e .) "
            f"or install pin=={_core_build.PIN_VERSION}; {ENVIRONMENT_VARIABLE}=python runs without the core"
        )
    try:
        _core = importlib.import_module("clik_pin._core")
    except ImportError as error:
        return None, f"the compiled core does not load ({error}); reinstall clik-pin (pip install -e .)"
    return _core, ""


#: The compiled module ``clik_pin._core``, or ``None`` (then :data:`missing_reason` says why).
core: Any
core, missing_reason = _load_core()
_warned = False


class _NoCore(Exception):
    """Stands in for the core's exceptions when the core is not loaded (never raised)."""


#: The core's refusal of an input it cannot read in place (the Python checks then name the problem).
BadInput: type[Exception] = core.BadInput if core is not None else _NoCore
#: The core's notice that a borrowed model's limits or structure changed since a solver was built.
ModelChanged: type[Exception] = core.ModelChanged if core is not None else _NoCore


def available() -> bool:
    """Whether the compiled core can run (built, loadable, not switched off)."""
    return core is not None


def requested_backend(backend: str) -> str:
    """``backend`` after the environment variable, checked.

    The variable decides for ``"auto"``; an explicit ``"core"`` or ``"python"`` stays (and
    ``CLIK_PIN_BACKEND=python`` keeps the extension unloaded, so an explicit ``"core"`` then fails
    with that reason rather than running Python in its place).

    Raises:
        InvalidArgument: For a name that is not a backend.
    """
    if backend not in BACKENDS:
        raise InvalidArgument(f"unknown backend {backend!r}; use one of {', '.join(BACKENDS)}")
    forced = os.environ.get(ENVIRONMENT_VARIABLE, "").strip().lower()
    if forced and forced not in BACKENDS:
        raise InvalidArgument(f"{ENVIRONMENT_VARIABLE}={forced!r} is not a backend; use one of {', '.join(BACKENDS)}")
    return forced if forced and backend == "auto" else backend


def uncovered(law: ClikLaw, solver: ImplicitSolver | None, space: object, callback: object = None) -> str:
    """Why the core cannot run this combination, or ``""`` if it can."""
    if type(law) is not ClikLaw:
        return f"the law is a {type(law).__name__}, not a ClikLaw"
    task = law.task
    inner = task.task if type(task) is MaskedTask else task
    if type(inner) not in _TASKS and not is_external_task(task):
        return (f"the task is a {type(task).__name__} that is not a vector task (the core calls back vector "
                "tasks: error x_d − x, value_size = dim, no mask)")
    inverse_reason = _uncovered_inverse(law.inverse)
    if inverse_reason:
        return inverse_reason
    if solver is not None and type(solver) not in (FixedPoint, Newton, QuasiNewton):
        return f"the solver is a {type(solver).__name__}"
    if type(solver) is Newton:
        if is_external_task(task):
            return "a user task gives no Jacobian derivatives (Newton)"
        if type(law.inverse) is not MinimumNorm:
            return "Newton's exact derivative needs the minimum-norm inverse"
        if type(inner) in (PlanarPositionTask, PlanarPoseTask):
            return "the planar tasks have no Jacobian derivatives (Newton)"
        if type(task) is MaskedTask and type(inner) in (OrientationTask, PoseTask):
            return "a masked orientation or pose task has no exact error Jacobian (Newton)"
    if type(space) is LimitedSpace:
        space = space.space
    if type(space) is not PinocchioSpace:
        return f"the configuration space is a {type(space).__name__}"
    if callback is not None:
        return "a per-step callback runs on the Python path"
    return ""


def is_external_task(task: Task) -> bool:
    """Whether the core runs ``task`` by calling it back: a vector task of Python (not built in).

    A :class:`~clik_pin.tasks.UserTask`, or a :class:`~clik_pin.tasks.Task` subclass that keeps
    the base class's vector error x_d − x and x + v, with ``value_size == dim``; the core calls
    its ``kinematics`` for f and J and does everything else itself.
    """
    kind = type(task)
    if kind in _TASKS or kind is MaskedTask or not isinstance(task, Task):
        return False
    return kind.error is Task.error and kind.integrate is Task.integrate and task.value_size == task.dim


def is_external_inverse(inverse: GeneralizedInverse) -> bool:
    """Whether the core runs ``inverse`` by calling its ``apply(J, t)`` back: a generalized inverse of the user's.

    A :class:`~clik_pin.inverse.GeneralizedInverse` subclass that is not built in and keeps the
    base class's ``apply_at`` (no null-space term of its own).
    """
    kind = type(inverse)
    return (
        isinstance(inverse, GeneralizedInverse)
        and kind not in (TaskPriority, *_PRIMARY_INVERSES)
        and kind.apply_at is GeneralizedInverse.apply_at
    )


def _uncovered_inverse(inverse: GeneralizedInverse) -> str:
    if is_external_inverse(inverse):
        return ""
    if type(inverse) is TaskPriority:
        if type(inverse.objective) not in (Posture, JointCentering):
            return f"the null-space objective is a {type(inverse.objective).__name__}"
        inverse = inverse.primary
    if type(inverse) not in _PRIMARY_INVERSES:
        return f"the inverse is a {type(inverse).__name__}"
    return ""


def choose(
    backend: str, law: ClikLaw, solver: ImplicitSolver | None, space: object, callback: object = None
) -> tuple[str, str]:
    """``("core" | "python", note)``: the backend that runs, and why not the core when it does not.

    Raises:
        InvalidArgument: For ``backend="core"`` when the core is missing or does not cover the run.
    """
    global _warned
    wanted = requested_backend(backend)
    if wanted == "python":
        return "python", ""
    reason = missing_reason if core is None else uncovered(law, solver, space, callback)
    if not reason:
        return "core", ""
    if wanted == "core":
        raise InvalidArgument(f"the compiled core cannot run this: {reason}; use backend='auto' or 'python'")
    if core is None and not _warned:
        _warned = True
        warnings.warn(f"clik_pin runs on its Python path: {reason}", RuntimeWarning, stacklevel=3)
    return "python", reason


# ----------------------------------------------------------------------------------- conversion

#: The core's models by ``id`` of the ``pin.Model``, each with a copy to detect later changes.
_models: OrderedDict[int, tuple[pin.Model, Any]] = OrderedDict()
_MODEL_CACHE = 8


def core_model(model: pin.Model) -> Any:
    """The core's model of ``model``: the ``pin.Model`` itself, or a copy where it cannot be read in place.

    The core reads the C++ model inside the ``pin.Model`` object (``_core.Model.borrow``), so its
    solvers see the model as it is at each step, as Pinocchio's functions do (``.borrowed`` is
    true). Where that is not possible (a pin whose bindings the core cannot read), the model is
    handed over as ``model.saveToString()``, cached: a model seen before and equal to it
    (``pin.Model.__eq__``) reuses its copy, so a changed model, or a new one at a reused address,
    is handed over again.
    """
    assert core is not None
    borrowed = core.Model.borrow(model)
    if borrowed is not None:
        return borrowed
    cached = _models.get(id(model))
    if cached is not None and cached[0] == model:
        _models.move_to_end(id(model))
        return cached[1]
    handed_over = core.Model(model.saveToString())
    _models[id(model)] = (pin.Model(model), handed_over)
    while len(_models) > _MODEL_CACHE:
        _models.popitem(last=False)
    return handed_over


def core_config(
    law: ClikLaw,
    method: Method,
    solver: ImplicitSolver | None,
    space: object,
    dt: float,
    bounds: VelocityBounds | None = None,
) -> dict[str, Any]:
    """The core's configuration of a covered run (see :func:`uncovered`).

    ``bounds`` are the limits the steps keep as constraints (SNS, :mod:`clik_pin.saturated`);
    ``None`` for none (a :class:`~clik_pin.limits.LimitedSpace` ``space`` clamps instead).
    """
    task = law.task
    inner = task.task if type(task) is MaskedTask else task
    rows = [int(i) for i in task.indices] if type(task) is MaskedTask else []
    task_config: dict[str, Any]
    if is_external_task(task):
        data = task.model.createData()
        task_config = {"task": "external", "external": lambda q: task.kinematics(data, q), "external_size": task.dim}
    else:
        task_config = {"task": _TASKS[type(inner)], "frame_id": int(task.frame_id)}
    config: dict[str, Any] = {
        **task_config,
        "rows": rows,
        "alpha": float(law.alpha),
        "weight": float(method.weight),
        "implicit": bool(method.implicit),
        "dt": float(dt),
        "rotation_tolerance": ROTATION_TOLERANCE,
        **_inverse_config(law.inverse),
        **_solver_config(solver),
    }
    if type(space) is LimitedSpace:
        config["lower"] = np.asarray(space.limits.lower, dtype=float)
        config["upper"] = np.asarray(space.limits.upper, dtype=float)
        config["max_step"] = np.zeros(0) if space.max_step is None else np.asarray(space.max_step, dtype=float)
    if bounds is not None:
        config["saturation"] = {
            "q_index": [int(i) for i in bounds.q_index],
            "v_index": [int(i) for i in bounds.v_index],
            "lower": np.asarray(bounds.lower, dtype=float),
            "upper": np.asarray(bounds.upper, dtype=float),
            "max_speed": np.asarray(bounds.max_speed, dtype=float),
        }
    return config


def _inverse_config(inverse: GeneralizedInverse) -> dict[str, Any]:
    config: dict[str, Any] = {"objective": "none"}
    if type(inverse) is TaskPriority:
        objective = inverse.objective
        assert isinstance(objective, Posture)
        bounded = objective.bounded if type(objective) is JointCentering else np.ones(objective.q_ref.size, dtype=bool)
        config.update(
            objective=objective.name,
            gain=float(objective.gain),
            q_ref=np.asarray(objective.q_ref, dtype=float),
            bounded=[bool(b) for b in bounded],
        )
        inverse = inverse.primary
    if is_external_inverse(inverse):
        config.update(inverse="external", external_inverse=inverse.apply)
    elif type(inverse) is MinimumNorm:
        config.update(inverse="minimum-norm", threshold=inverse.threshold)
    elif type(inverse) is DampedLeastSquares:
        config.update(inverse="damped", damping=inverse.damping)
    else:
        assert type(inverse) is SingularityRobust
        config.update(inverse="singularity-robust", threshold=inverse.threshold, max_damping=inverse.max_damping)
    return config


def _solver_config(solver: ImplicitSolver | None) -> dict[str, Any]:
    rule = getattr(solver, "rule", None) or IterationRule.from_paper()
    config: dict[str, Any] = {
        "solver": "fixed-point" if solver is None else solver.name,
        "paper": rule.paper,
        "count": rule.count or 0,
        "tol": float("nan") if rule.tol is None else rule.tol,
        "cap": rule.cap,
    }
    if isinstance(solver, (Newton, QuasiNewton)):
        cap, tol = newton_budget(solver.rule)
        config.update(guess=solver.guess, residual=solver.residual_space, newton_cap=cap, newton_tol=tol)
    return config


def make_solver(
    law: ClikLaw,
    method: Method,
    solver: ImplicitSolver | None,
    space: object,
    dt: float,
    bounds: VelocityBounds | None = None,
) -> Any:
    """A ``clik_pin._core.Solver`` for a covered combination (one model hand-over; see :func:`core_config`)."""
    assert core is not None
    return core.Solver(core_model(law.task.model), core_config(law, method, solver, space, dt, bounds))


# ----------------------------------------------------------------------------------- Theorem 1


def run_bound_records(law: ClikLaw, q: npt.NDArray[np.float64], backend: str = "auto") -> dict[str, Any] | None:
    """Theorem 1's quantities along ``q`` (K+1, nq) from the core, or ``None`` when Python computes them.

    The entries of :class:`clik_pin.study.theorem1.RunBound` the run gives: ``eta``, ``nu``,
    ``dtheta_next``, ``derivative_radius`` and ``derivative_norm`` (the core's ``theorem1.hpp``
    mirrors :func:`clik_pin.study.theorem1.run_bound`). Covered as a run is (:func:`uncovered`),
    except the planar tasks, which have no Jacobian derivatives.

    Raises:
        InvalidArgument: For ``backend="core"`` when the core is missing or does not cover the law.
    """
    wanted = requested_backend(backend)
    if wanted == "python":
        return None
    space = PinocchioSpace(law.task.model)
    reason = missing_reason if core is None else uncovered(law, None, space)
    inner = law.task.task if type(law.task) is MaskedTask else law.task
    if not reason and type(inner) in (PlanarPositionTask, PlanarPoseTask):
        reason = "the planar tasks have no Jacobian derivatives"
    if not reason and is_external_task(law.task):
        reason = "a user task gives no Jacobian derivatives"
    if reason:
        if wanted == "core":
            raise InvalidArgument(f"the compiled core cannot run this: {reason}; use backend='auto' or 'python'")
        return None
    path = law.path
    solver = make_solver(law, get_method("ee"), None, space, path.dt)
    return dict(solver.run_bound(np.ascontiguousarray(q, dtype=float), path.x_d, path.dx_d))


# ----------------------------------------------------------------------------------- a whole run


def run_records(
    law: ClikLaw,
    method: Method,
    solver: ImplicitSolver | None,
    space: object,
    dt: float,
    q0: npt.NDArray[np.float64],
    stop_rule: StopRule,
    bounds: VelocityBounds | None = None,
) -> dict[str, Any]:
    """The core's records of one whole run (see ``clik_pin.simulate.simulate``)."""
    core_solver = make_solver(law, method, solver, space, dt, bounds)
    path = law.path
    return dict(core_solver.run(q0, path.x_d, path.dx_d, stop_rule.max_error, stop_rule.max_configuration))


def fill_limit_log(log: LimitLog, records: dict[str, Any]) -> None:
    """Replay what the limits did, step by step, into ``log`` (as :meth:`LimitLog.record` does)."""
    clamped, scale = records["clamped"], records["scale"]
    for k in range(int(records["recorded_steps"])):
        log.note(k, np.flatnonzero(clamped[k]), float(scale[k]))


def simulate_core(
    law: ClikLaw,
    method: Method,
    solver: ImplicitSolver | None,
    space: object,
    q0: npt.NDArray[np.float64],
    *,
    on_singular: str,
    stop_rule: StopRule,
    params: dict[str, object],
    meta: dict[str, object],
    limit_log: LimitLog | None = None,
    step_records: dict[str, Any] | None = None,
    bounds: VelocityBounds | None = None,
) -> Result:
    """``clik_pin.simulate.simulate`` on the compiled core: the same result, the same stops.

    ``bounds`` saturates the joint limits in every step (SNS, as
    :class:`~clik_pin.saturated.SaturatingIntegrator` does). ``step_records``, if given, receives
    the records the :class:`~clik_pin.result.Result` does not hold: ``"singular_measure"``,
    σ_min/σ_max of the task Jacobian at each kept θ[k], shape (K+1,), from the core's kinematics
    pass (what :func:`clik_pin.status.relative_singular_measures` computes again on the Python
    path); for a limited space the per-step ``"clamped"`` (K, nq) and ``"scale"`` (K,), and with
    ``bounds`` the per-step ``"saturated"`` (K, nv) and task ``"scale"`` (K,) (for
    :class:`clik_pin.stepping.LimitRecorder`).

    Raises:
        SingularJacobian: With ``on_singular="raise"``.
    """
    path = law.path
    records = run_records(law, method, solver, space, path.dt, q0, stop_rule, bounds)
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
    return Result(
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
