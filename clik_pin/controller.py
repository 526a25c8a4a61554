"""A CLIK solver for one control cycle at a time, to sit inside a user's own loop.

Example:
    .. code-block:: python

        from clik_pin import ClikController

        solver = ClikController(robot, "panda_hand", path=path)   # pose task, "it", α = 5, limits on
        q = q0
        for k in range(path.n_steps):
            q = solver.step(q)          # θ[k+1]: x_d[k], x_d[k+1] and their velocities from the path

    Without a path, give each cycle's samples, and for the methods that evaluate the law at
    k+1 (``"it"``, ``"et"``, ``"ie"``, ``"theta"``) the next cycle's too:
    ``solver.step(q, x_d, dx_d, x_d_next, dx_d_next)``; poses may be ``pin.SE3`` or 4×4
    matrices, rotations ``pin.Quaternion`` or 3×3 matrices, twists ``pin.Motion`` (in the frame
    named by ``velocity_frame``).

Frames of the inputs. A task velocity Δx_d is, by default, in the task's own convention: world
axes for a position task; for orientation and pose tasks the body frame of the *desired* pose
(``pin.LOCAL`` at x_d: the desired frame's twist M_d⁻¹·Ṁ_d). ``velocity_frame=pin.WORLD`` or
``pin.LOCAL_WORLD_ALIGNED`` takes it in those frames instead and converts it with x_d. A
``pin.Motion`` carries no frame, so it is refused unless ``velocity_frame`` names one.

The model. The controller reads the model it was given at every step (placements, frames,
everything Pinocchio's algorithms read), as Pinocchio's own functions do; when the model's
position or velocity limits change, it rebuilds the limits it keeps from them before the next
step. A change of the model's structure (its nq, nv, joints or frames) is refused: build a new
controller.

Threads. One controller may be called from several threads: its steps run one at a time (a
lock). Separate controllers step in parallel: the compiled core releases the GIL.

No global state: each solver owns its task, law, compiled solver and exactly one ``pin.Data``.
"""

from __future__ import annotations

import operator
import threading
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin import backend as backend_module
from clik_pin import defaults
from clik_pin.backend import check_covered, core_model, task_kinematics
from clik_pin.backend import make_solver as make_core_solver
from clik_pin.compiled import BadInput, ModelChanged
from clik_pin.core_task import core_task
from clik_pin.exceptions import ClikWarning, InvalidArgument
from clik_pin.integrators import StepRecord
from clik_pin.paths import DesiredPath
from clik_pin.poses import task_value, task_velocity
from clik_pin.robot import Robot, load_robot
from clik_pin.spec import ClikSpec
from clik_pin.stepping import Stepper, make_stepper
from clik_pin.tasks import OrientationTask, PoseTask, PositionTask, Task, make_task
from clik_pin.tasks.orientation import quaternion_to_rotation
from clik_pin.tasks.pose import pose_to_se3
from clik_pin.validation import as_vector

#: ``velocity_frame`` values and the names messages give them.
VELOCITY_FRAMES = {
    pin.LOCAL: "pin.LOCAL",
    pin.WORLD: "pin.WORLD",
    pin.LOCAL_WORLD_ALIGNED: "pin.LOCAL_WORLD_ALIGNED",
}
_MOTION = pin.Motion  # looked up once: step() tests each sample's type


class ClikController:
    """One CLIK step θ[k] → θ[k+1] per call, for a robot and a task frame.

    The defaults are those of :func:`clik_pin.run` and ``clik-pin run`` (:mod:`clik_pin.defaults`),
    so a loop of :meth:`step` over a path reproduces ``run`` on it.

    The methods with ϑ > 0 evaluate the law at k+1 (eqs. 13-14), so they need x_d[k+1] and
    Δx_d[k+1]: from the ``path`` given here, or as ``x_d_next``/``dx_d_next`` of :meth:`step`.
    Without either, the next sample is predicted as x_d ⊕ T_s·Δx_d with the same Δx_d, which
    loses the trapezoid's second order on a curved path; the first such call warns
    (:class:`~clik_pin.exceptions.ClikWarning`).

    Args:
        robot: A ``pin.Model``, a ``pin.RobotWrapper``, a :class:`~clik_pin.robot.Robot` or
            anything :func:`~clik_pin.robot.load_robot` takes.
        frame: Task frame name or index (ignored when ``task`` is a :class:`Task`).
        path: The desired path the loop follows; its ``dt`` is the control period.
        spec: The solver's specification (:class:`~clik_pin.spec.ClikSpec`: task kind, method,
            ϑ, α, solver, iterations, inverse, limits, velocity limits, free base), its defaults
            when ``None``; the task kind is by default that of the ``path`` (as
            :func:`clik_pin.run`), a pose without one. Its ``tolerance`` is a run's verdict's and
            is not used here.
        dt: Control period T_s [s] (without a path).
        data: The ``pin.Data`` to work in (one per solver); a new one by default.
        mask: Axes to track (see :class:`~clik_pin.tasks.MaskedTask`).
        velocity_frame: The frame of the task velocities given to :meth:`step` (module
            docstring): ``None`` for the task's own convention, or ``pin.LOCAL``, ``pin.WORLD``,
            ``pin.LOCAL_WORLD_ALIGNED``. Needed to pass a ``pin.Motion``.
        **overrides: Fields of the spec (``method="ee"``, ``alpha=20.0``, ``task="position"``, ...).

    Attributes:
        spec: The solver's specification.
        k: The next cycle of the path.
    """

    def __init__(
        self,
        robot: Any,
        frame: str | int | None = None,
        *,
        path: DesiredPath | None = None,
        spec: ClikSpec | None = None,
        dt: float = defaults.DT,
        data: pin.Data | None = None,
        mask: Sequence[bool | int] | None = None,
        velocity_frame: Any = None,
        **overrides: Any,
    ) -> None:
        self.spec = ClikSpec.of(spec, overrides)
        task = self.spec.task
        loaded: Robot = load_robot(robot)
        model = loaded.model
        self.model = model
        self.data = data if data is not None else model.createData()
        if isinstance(task, Task):
            self.task = task
        else:
            frame = defaults.default_frame_of(loaded) if frame is None else frame
            if frame is None:
                raise InvalidArgument("give the task frame: ClikController(robot, frame_name, ...)")
            kind = defaults.task_kind_for(path.x_d.shape[1] if path is not None else None) if task is None else task
            self.task = make_task(kind, model, frame, mask=mask)
        self.path = path
        self.dt = float(path.dt if path is not None else dt)
        self.velocity_frame = _checked_velocity_frame(velocity_frame, self.task, path)
        self._options: dict[str, Any] = self.spec.stepper_options()
        self.k = 0
        self._lock = threading.Lock()
        self._warned_prediction = False
        #: a pin.Motion is in the task's own frame: the core reads it as it is (a pose task's LOCAL twist)
        self._motion_as_is = self.velocity_frame == pin.LOCAL and self.task.dim == 6
        self._build()

    # ------------------------------------------------------------------------------ building

    def _build(self) -> None:
        """The stepper and the engine that runs it, from the model as it is now."""
        model = self.model
        law_path = self.path if self.path is not None else DesiredPath(
            x_d=np.tile(task_kinematics(self.task, pin.neutral(model))[0], (2, 1)),
            dx_d=np.zeros((2, self.task.dim)),
            dt=self.dt,
        )
        self.stepper: Stepper = make_stepper(self.task, law_path, data=self.data, **self._options)
        self.law = self.stepper.law
        self._needs_next = self.stepper.method.weight > 0.0
        self._shape = _shape_of(model)
        self._engine = self._make_engine()
        #: the engine's step on inputs as given (the core's own Solver.step: no Python in between)
        self._engine_step = self._engine.step
        self._nq = model.nq
        # how a change of the model is noticed: the core reading the live model notices it itself;
        # a core copy of the model (where it cannot be borrowed) is compared with the model as a whole
        self._watch: _ModelWatch | None = None
        if not self._engine.follows_model:
            self._watch = _ModelWatch(model, whole=self._engine.whole_model_watch)
        #: what the last cycle did, written by each step that succeeds (the engine's StepData, beside
        #: self.data), and its θ[k+1] (None before the first)
        self._cycle = self._engine.cycle
        self._last_q: NDArray[np.float64] | None = None

    def _make_engine(self) -> Any:
        """The engine of the steps: the compiled core's solver of this stepper.

        Raises:
            InvalidArgument: For what the core does not run (:func:`clik_pin.backend.uncovered`).
        """
        implicit_solver = self.stepper.solver if self.stepper.method.implicit else None
        check_covered(self.law, implicit_solver)
        handed_over = backend_module.core_model(self.law.task.model)
        solver = make_core_solver(
            self.law, self.stepper.method, implicit_solver, self.stepper.clamp, self.dt, self.stepper.bounds,
            model=handed_over,
        )
        return _CoreEngine(solver, follows_model=bool(handed_over.borrowed))

    def _follow_model(self) -> None:
        """Rebuild from the model when its limits changed; refuse a changed structure.

        Raises:
            InvalidArgument: If the model's nq, nv, joints or frames changed.
        """
        model = self.model
        if _shape_of(model) != self._shape:
            raise InvalidArgument(
                "the model's structure (nq, nv, joints or frames) changed since this ClikController was built: "
                "build a new ClikController for the changed model"
            )
        self._build()

    # ------------------------------------------------------------------------------ stepping

    def step(
        self,
        q: npt.ArrayLike,
        x_d: Any = None,
        dx_d: Any = None,
        x_d_next: Any = None,
        dx_d_next: Any = None,
        *,
        k: int | None = None,
    ) -> NDArray[np.float64]:
        """θ[k+1] for this cycle.

        With a ``path`` at construction, call ``step(q)`` once per cycle (or ``step(q, k=k)``
        for cycle k); otherwise give the samples.

        Args:
            q: Current configuration θ[k], shape (nq,).
            x_d: Desired task value of this cycle, shape (value_size,), or ``pin.SE3`` /
                4×4 matrix (pose), ``pin.Quaternion`` / 3×3 matrix (orientation).
            dx_d: Desired task velocity of this cycle, shape (dim,), or ``pin.Motion`` (with
                ``velocity_frame``), in the frame of the module docstring.
            x_d_next: Desired value of the next cycle (predicted when omitted, with a warning
                for the methods that need it).
            dx_d_next: Desired velocity of the next cycle (``dx_d`` when omitted).
            k: With a path: the cycle (default: one more than the last call's).

        Returns:
            θ[k+1], shape (nq,).

        Raises:
            SingularJacobian: With the minimum-norm inverse at a singular configuration.
            InvalidArgument: For inputs of the wrong shape or kind, a cycle past the path, or a
                model whose structure changed.
        """
        lock = self._lock
        lock.acquire()
        try:
            if q is None:
                raise InvalidArgument(f"q must be the configuration θ[k], shape ({self.model.nq},), got None")
            if self.path is None and x_d is not None and dx_d is not None and k is None:
                if (x_d_next is not None or not self._needs_next) and (self._motion_as_is or (
                        self.velocity_frame is None and type(dx_d) is not _MOTION and type(dx_d_next) is not _MOTION)):
                    samples = (x_d, dx_d, x_d_next, dx_d_next)  # as the engine takes them (_given_samples)
                else:
                    samples = self._given_samples(x_d, dx_d, x_d_next, dx_d_next)
                cycle = None
            else:
                samples, cycle = self._path_samples(x_d, dx_d, k)
            if self._watch is not None and self._watch.changed(self.model):
                self._follow_model()
            out = np.empty(self._nq)
            try:
                self._engine_step(q, *samples, out, self._cycle)
            except BadInput:
                q, samples = self._checked(q, samples)
                self._engine.checked_step(q, *samples, out, self._cycle)
            except ModelChanged:
                self._follow_model()
                self._engine_step(q, *samples, out, self._cycle)
            if cycle is not None:
                self.k = cycle + 1
            self._last_q = out
            return out
        finally:
            lock.release()

    def _path_samples(self, x_d: Any, dx_d: Any, k: Any) -> tuple[tuple[Any, Any, Any, Any], int]:
        """x_d[k], Δx_d[k], x_d[k+1], Δx_d[k+1] of the path, and the cycle k.

        Raises:
            InvalidArgument: Without a path, with samples given to a path controller, or for a
                cycle outside the path.
        """
        path = self.path
        if path is None:
            if x_d is None or dx_d is None:
                raise InvalidArgument("give both x_d and dx_d of this cycle, or a path=... at construction")
            raise InvalidArgument("k is for a controller that follows a path; give this cycle's samples without it")
        if x_d is not None or dx_d is not None:
            raise InvalidArgument("this controller follows its path: call step(q) (or step(q, k=...)) without samples")
        cycle = self.k if k is None else _cycle_index(k)
        if not 0 <= cycle < path.n_steps:
            raise InvalidArgument(f"cycle k={cycle} is outside the path's steps 0..{path.n_steps - 1}")
        return (path.x_d[cycle], path.dx_d[cycle], path.x_d[cycle + 1], path.dx_d[cycle + 1]), cycle

    def _given_samples(self, x_d: Any, dx_d: Any, x_d_next: Any, dx_d_next: Any) -> tuple[Any, Any, Any, Any]:
        """This cycle's samples as the engine takes them.

        The core reads Pinocchio's types as the C++ objects they wrap (a ``pin.SE3``, a
        ``pin.Quaternion``, and a ``pin.Motion`` in the task's frame, ``velocity_frame=pin.LOCAL``)
        and arrays in place; a twist in another frame is turned into the task's here. The rest
        passes as it is (the core refuses what it cannot read, and :meth:`_checked` then converts
        it or names the problem).
        """
        if x_d_next is None and self._needs_next and not self._warned_prediction:
            self._warned_prediction = True
            warnings.warn(
                f"method {self.stepper.method.name!r} evaluates the law at the next cycle, but no x_d_next was given: "
                "it is predicted as x_d ⊕ T_s·dx_d, which loses the method's order on a curved path; pass "
                "x_d_next and dx_d_next, or the whole path as ClikController(..., path=path)",
                ClikWarning,
                stacklevel=4,
            )
        if self.velocity_frame is not None or type(dx_d) is pin.Motion:
            dx_d = self._velocity(dx_d, x_d, "dx_d")
        if dx_d_next is not None and (self.velocity_frame is not None or type(dx_d_next) is pin.Motion):
            dx_d_next = self._velocity(dx_d_next, x_d if x_d_next is None else x_d_next, "dx_d_next")
        return x_d, dx_d, x_d_next, dx_d_next

    def _velocity(self, velocity: Any, x: Any, name: str) -> Any:
        """A task velocity in the task's own frame (module docstring), as the engine takes it."""
        frame = self.velocity_frame
        if type(velocity) is pin.Motion and self._motion_as_is:
            return velocity  # the core reads the twist it wraps
        if type(velocity) is pin.Motion:
            if frame is None:
                raise InvalidArgument(
                    f"{name} is a pin.Motion, which carries no frame: name it, "
                    "ClikController(..., velocity_frame=pin.LOCAL | pin.WORLD | pin.LOCAL_WORLD_ALIGNED)"
                )
            if self.task.dim != 6:
                raise InvalidArgument(
                    f"{name} is a pin.Motion (6 values), but this task's velocity has {self.task.dim}"
                )
            if frame == pin.LOCAL:
                return velocity.vector
        if frame is None or frame == pin.LOCAL or isinstance(self.task, PositionTask):
            return velocity
        return _to_desired_body_frame(velocity, task_value(x, self.task.value_size, "x_d"), frame, name)

    def _checked(self, q: Any, samples: tuple[Any, Any, Any, Any]) -> tuple[Any, tuple[Any, Any, Any, Any]]:
        """``q`` and the samples as checked float vectors, or the problem named.

        Raises:
            InvalidArgument: For an input of the wrong kind, shape or value.
        """
        task = self.task
        x, dx, x_next, dx_next = samples
        checked = (
            as_vector(task_value(x, task.value_size, "x_d"), "x_d", task.value_size),
            as_vector(task_velocity(dx, task.dim, "dx_d"), "dx_d", task.dim),
            None if x_next is None else as_vector(
                task_value(x_next, task.value_size, "x_d_next"), "x_d_next", task.value_size
            ),
            None if dx_next is None else as_vector(
                task_velocity(dx_next, task.dim, "dx_d_next"), "dx_d_next", task.dim
            ),
        )
        for value, name in ((checked[0], "x_d"), (checked[2], "x_d_next")):
            if value is not None:
                task.check_values(value[None], name)
        return as_vector(q, "q", self.model.nq), checked

    # ------------------------------------------------------------------------------ records

    @property
    def last_saturated(self) -> NDArray[np.bool_] | None:
        """Joints held at a limit in the last step, shape (nv,); ``None`` without limits.

        With ``limits="clamp"``, the joints clipped after the step.
        """
        if self._last_q is None or self.stepper.mode == "off":
            return None
        return np.asarray(self._cycle.held, dtype=bool)

    @property
    def last_scale(self) -> float:
        """Task scale of the last step (1: the whole task followed; the velocity scale with the clamp)."""
        return 1.0 if self._last_q is None else float(self._cycle.scale)

    @property
    def last_record(self) -> StepRecord | None:
        """The :class:`~clik_pin.integrators.StepRecord` of the last step (``None`` before the first)."""
        cycle = self._cycle
        if self._last_q is None:
            return None
        return StepRecord(self._last_q, int(cycle.iterations), float(cycle.alteration), float(cycle.ratio),
                          bool(cycle.converged), int(cycle.evaluations), float(cycle.residual))

    def value(self, q: npt.ArrayLike) -> NDArray[np.float64]:
        """Task value f(q), shape (value_size,)."""
        return task_kinematics(self.task, as_vector(q, "q", self.model.nq))[0]

    def error(self, q: npt.ArrayLike, x_d: Any) -> NDArray[np.float64]:
        """Task error x_d ⊖ f(q), shape (dim,); ``x_d`` in any form :meth:`step` takes."""
        bound = core_task(self.task)
        x = bound.kinematics(core_model(self.model), as_vector(q, "q", self.model.nq))[0]
        return np.asarray(bound.error(task_value(x_d, self.task.value_size, "x_d"), x))


# ---------------------------------------------------------------------------------- engines


class _CoreEngine:
    """The compiled core's control cycle (``clik_pin._core.Solver.step``).

    Args:
        solver: The core's solver.
        follows_model: Whether the core reads the caller's model live (then it notices changes
            itself); otherwise the controller compares the whole model with a snapshot.
    """

    #: A core copy of the model is compared with the model as a whole.
    whole_model_watch = True

    def __init__(self, solver: Any, follows_model: bool) -> None:
        self.solver = solver
        self.step = solver.step
        self.follows_model = follows_model
        #: what a cycle did (``_core.StepData``: the step's record, the joints held, the scale)
        self.cycle = backend_module.core.StepData()

    def checked_step(
        self, q: Any, x: Any, dx: Any, x_next: Any, dx_next: Any, out: NDArray[np.float64], cycle: Any
    ) -> None:
        """θ[k+1] into ``out`` and what the step did into ``cycle``, from inputs the Python checks passed.

        Raises:
            InvalidArgument: With the core's own words, if it still refuses them.
        """
        try:
            self.solver.step(q, x, dx, x_next, dx_next, out, cycle)
        except BadInput as error:
            raise InvalidArgument(str(error)) from None


# ---------------------------------------------------------------------------------- helpers


def _cycle_index(k: Any) -> int:
    """``k`` as a cycle index (any integer type).

    Raises:
        InvalidArgument: If it is not an integer.
    """
    if isinstance(k, bool):
        raise InvalidArgument(f"k must be an integer cycle, got {k!r}")
    try:
        return operator.index(k)
    except TypeError:
        raise InvalidArgument(f"k must be an integer cycle, got {k!r}") from None


def _checked_velocity_frame(frame: Any, task: Task, path: DesiredPath | None) -> Any:
    """``velocity_frame`` checked against the task.

    Raises:
        InvalidArgument: For a value that is not a frame, one the task cannot take, or any frame with a path.
    """
    if frame is None:
        return None
    if frame not in VELOCITY_FRAMES:
        raise InvalidArgument(
            f"velocity_frame must be None, {', '.join(VELOCITY_FRAMES.values())}; got {frame!r}"
        )
    if path is not None:
        raise InvalidArgument("velocity_frame is for the samples given to step(); a path's Δx_d is in the task's frame")
    if type(task) not in (PositionTask, OrientationTask, PoseTask):
        raise InvalidArgument(
            f"velocity_frame needs a position, orientation or pose task (unmasked), this one is a {type(task).__name__}"
        )
    if type(task) is PositionTask and frame == pin.LOCAL:
        raise InvalidArgument(
            "a position task takes its velocity in world axes: velocity_frame=pin.LOCAL_WORLD_ALIGNED (or None)"
        )
    return frame


def _to_desired_body_frame(velocity: Any, x_d: NDArray[np.float64], frame: Any, name: str) -> NDArray[np.float64]:
    """A velocity in ``frame`` (pin.WORLD or pin.LOCAL_WORLD_ALIGNED) as the desired frame's body velocity.

    For a pose (x_d of 7 values): the twist in the frame of M_d; for an orientation (4 values):
    the angular velocity R_dᵀ·ω.
    """
    if x_d.shape == (7,):
        placement = pose_to_se3(x_d)
        motion = velocity if type(velocity) is pin.Motion else pin.Motion(as_vector(velocity, name, 6))
        if frame == pin.WORLD:
            return np.asarray(placement.actInv(motion).vector)
        rotation_t = placement.rotation.T
        return np.concatenate([rotation_t @ motion.linear, rotation_t @ motion.angular])
    rotation = quaternion_to_rotation(x_d)
    return np.asarray(rotation.T @ as_vector(velocity, name, 3))


class _ModelWatch:
    """Notices a change of the model a controller was built on, where no core reads it live.

    Args:
        model: The model as it is now.
        whole: Compare the whole model (``pin.Model.__eq__``, for a core copy of it), not only
            its structure and limits (enough for the Python path, which reads the rest live).
    """

    def __init__(self, model: pin.Model, whole: bool) -> None:
        self.snapshot = pin.Model(model) if whole else None
        self.seen = _shape_and_limits(model)

    def changed(self, model: pin.Model) -> bool:
        if self.snapshot is not None:
            return bool(model != self.snapshot)
        return _shape_and_limits(model) != self.seen


def _shape_of(model: pin.Model) -> tuple[int, int, int, int]:
    """The model's structure as a controller depends on it: nq, nv, joints, frames."""
    return (model.nq, model.nv, model.njoints, model.nframes)


def _shape_and_limits(model: pin.Model) -> tuple[object, ...]:
    """The structure (:func:`_shape_of`) and the bytes of the position and velocity limits."""
    return (
        *_shape_of(model),
        np.asarray(model.lowerPositionLimit).tobytes(), np.asarray(model.upperPositionLimit).tobytes(),
        np.asarray(model.lowerVelocityLimit).tobytes(), np.asarray(model.upperVelocityLimit).tobytes(),
    )
