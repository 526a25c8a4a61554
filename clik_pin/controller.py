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
    ``solver.step(q, x_d, dx_d, x_d_next, dx_d_next)``; poses may be ``pin.SE3``, rotations
    ``pin.Quaternion`` or matrices, twists ``pin.Motion``.

No global state: each solver owns its task, law, integrator and exactly one ``pin.Data``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin import backend as backend_module
from clik_pin import defaults
from clik_pin.backend import choose as choose_backend
from clik_pin.backend import make_solver as make_core_solver
from clik_pin.exceptions import ClikWarning, InvalidArgument
from clik_pin.integrators import StepRecord
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.inverse import GeneralizedInverse
from clik_pin.paths import DesiredPath
from clik_pin.poses import task_value, task_velocity
from clik_pin.robot import Robot, load_robot
from clik_pin.stepping import LimitsSpec, make_stepper
from clik_pin.tasks import Task, make_task
from clik_pin.validation import as_vector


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
        task: Task kind or a task instance on the robot's model; by default the kind of the
            ``path`` (as :func:`clik_pin.run`), a pose without one.
        alpha: Feedback gain α [1/s].
        dt: Control period T_s [s] (without a path).
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        theta: ϑ for ``method="theta"``.
        inverse: Generalized inverse; minimum-norm by default.
        solver: Implicit solver name or instance.
        iterations: Iteration rule of the implicit solver.
        data: The ``pin.Data`` to work in (one per solver); a new one by default.
        mask: Axes to track (see :class:`~clik_pin.tasks.MaskedTask`).
        limits: Joint limits, as in :func:`clik_pin.run` (saturated by default where the model
            has finite limits).
        velocity_limits: ``"model"`` or |θ̇| bounds, shape (nv,), kept by the step.
        backend: ``"auto"`` (the compiled core when it covers the combination), ``"core"`` or
            ``"python"`` (see :mod:`clik_pin.backend`).

    Attributes:
        backend: The backend that runs the steps, ``"core"`` or ``"python"``.
        backend_note: Why not the core, when ``backend`` is ``"python"`` under ``"auto"``.
    """

    def __init__(
        self,
        robot: Any,
        frame: str | int | None = None,
        *,
        path: DesiredPath | None = None,
        task: str | Task | None = None,
        alpha: float = defaults.ALPHA,
        dt: float = defaults.DT,
        method: str = defaults.METHOD,
        theta: float | None = None,
        inverse: GeneralizedInverse | None = None,
        solver: str | ImplicitSolver = "fixed-point",
        iterations: str | int = defaults.ITERATIONS,
        data: pin.Data | None = None,
        mask: Sequence[bool | int] | None = None,
        limits: LimitsSpec = None,
        velocity_limits: npt.ArrayLike | str | None = None,
        backend: str = "auto",
    ) -> None:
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
        law_path = path if path is not None else DesiredPath(
            x_d=np.tile(self.task.value(self.data, pin.neutral(model)), (2, 1)),
            dx_d=np.zeros((2, self.task.dim)),
            dt=self.dt,
        )
        self.stepper = make_stepper(
            self.task, law_path, alpha=alpha, method=method, theta=theta, solver=solver, iterations=iterations,
            inverse=inverse, limits=limits, velocity_limits=velocity_limits, data=self.data,
        )
        self.law = self.stepper.law
        self.integrator = self.stepper.integrator
        self.k = 0
        self._last_record: StepRecord | None = None
        #: θ[k+1] and the rest of the last core step's record, made a StepRecord only when read
        self._core_record: tuple[NDArray[np.float64], tuple[int, float, float, bool, int, float]] | None = None
        implicit_solver = self.stepper.solver if self.stepper.method.implicit else None
        self.backend, self.backend_note = choose_backend(backend, self.law, implicit_solver, self.integrator.space)
        self._core = None
        if self.backend == "core":
            self._core = make_core_solver(
                self.law, self.stepper.method, implicit_solver, self.integrator.space, self.dt, self.stepper.bounds
            )
        self._last_limits: tuple[NDArray[np.bool_] | None, float] = (None, 1.0)
        self._warned_prediction = False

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
            dx_d: Desired task velocity of this cycle, shape (dim,), or ``pin.Motion``.
            x_d_next: Desired value of the next cycle (predicted when omitted, with a warning
                for the methods that need it).
            dx_d_next: Desired velocity of the next cycle (``dx_d`` when omitted).
            k: With a path: the cycle (default: one more than the last call's).

        Returns:
            θ[k+1], shape (nq,).

        Raises:
            SingularJacobian: With the minimum-norm inverse at a singular configuration.
            InvalidArgument: For inputs of the wrong shape or kind, or a cycle past the path.
        """
        if self._core is not None:
            stepped = self._unconverted_core_step(q, x_d, dx_d, x_d_next, dx_d_next, k)
            if stepped is not None:
                return stepped
        q = as_vector(q, "q", self.model.nq)
        if x_d is None and dx_d is None:
            step_k = self._path_cycle(k)
            if self._core is not None:
                assert self.path is not None  # _path_cycle checked it
                path = self.path
                return self._core_step(q, path.x_d[step_k], path.dx_d[step_k], path.x_d[step_k + 1],
                                       path.dx_d[step_k + 1])
        else:
            if self.path is not None:
                raise InvalidArgument(
                    "this controller follows its path: call step(q) (or step(q, k=...)) without samples"
                )
            if x_d is None or dx_d is None:
                raise InvalidArgument("give both x_d and dx_d of this cycle, or a path=... at construction")
            samples = self._cycle_samples(x_d, dx_d, x_d_next, dx_d_next)
            if self._core is not None:
                return self._core_step(q, *samples)
            x, dx, x_next, dx_next = samples
            self.law.path = DesiredPath(x_d=np.stack([x, x_next]), dx_d=np.stack([dx, dx_next]), dt=self.dt)
            step_k = 0
        self._core_record = None
        self._last_record = self.stepper.step(q, step_k)
        self._last_limits = self.stepper.last_limits()
        return self._last_record.q

    def _unconverted_core_step(
        self, q: Any, x_d: Any, dx_d: Any, x_d_next: Any, dx_d_next: Any, k: int | None
    ) -> NDArray[np.float64] | None:
        """One core step on the caller's arrays as they are, or ``None`` when the checked path must run.

        The core reads float64 vectors of the right length in place and checks that they are
        finite (``Solver.step``); anything else (lists, Pinocchio types, other dtypes, a bad
        shape or value, a cycle past the path) raises its ``BadInput``, and the checked path then
        converts the input or names the problem. So a control loop that hands over numpy arrays
        pays for no conversion. The first call without the next samples for a method that needs
        them takes the checked path too, which warns.
        """
        assert self._core is not None
        path = self.path
        if path is not None:
            step_k = self.k if k is None else k
            if x_d is not None or dx_d is not None or type(step_k) is not int or not 0 <= step_k < path.n_steps:
                return None
            arrays = (q, path.x_d[step_k], path.dx_d[step_k], path.x_d[step_k + 1], path.dx_d[step_k + 1])
        else:
            if x_d is None or dx_d is None:
                return None
            if x_d_next is None and self.stepper.method.weight > 0.0 and not self._warned_prediction:
                return None
            arrays = (q, x_d, dx_d, x_d_next, dx_d_next)
        out = np.empty(self.model.nq)
        try:
            record = self._core.step(*arrays, out)
        except backend_module.core.BadInput:
            return None
        if path is not None:
            self.k = step_k + 1
        self._core_record = (out, record)
        return out

    def _core_step(
        self,
        q: NDArray[np.float64],
        x_d: NDArray[np.float64],
        dx_d: NDArray[np.float64],
        x_next: NDArray[np.float64],
        dx_next: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """One step on the compiled core (inputs already checked float vectors)."""
        assert self._core is not None
        out = np.empty(self.model.nq)
        arrays = [np.ascontiguousarray(a, dtype=float) for a in (q, x_d, dx_d, x_next, dx_next)]
        try:
            self._core_record = (out, self._core.step(*arrays, out))
        except backend_module.core.BadInput as error:  # the Python checks ran already: say what the core says
            raise InvalidArgument(str(error)) from None
        return out

    @property
    def last_saturated(self) -> NDArray[np.bool_] | None:
        """Joints held at a limit in the last step, shape (nv,); ``None`` without limits.

        With ``limits="clamp"``, the joints clipped after the step.
        """
        return self._limits_of_last_step()[0]

    @property
    def last_scale(self) -> float:
        """Task scale of the last step (1: the whole task followed; the velocity scale with the clamp)."""
        return self._limits_of_last_step()[1]

    def _limits_of_last_step(self) -> tuple[NDArray[np.bool_] | None, float]:
        if self._core_record is not None and self._core is not None and self.stepper.mode != "off":
            held, scale = self._core.last_limits()
            return np.asarray(held, dtype=bool), float(scale)
        return self._last_limits

    @property
    def last_record(self) -> StepRecord | None:
        """The :class:`~clik_pin.integrators.StepRecord` of the last step (``None`` before the first)."""
        if self._core_record is not None:
            q, (iterations, alteration, ratio, converged, evaluations, residual) = self._core_record
            return StepRecord(q, iterations, alteration, ratio, bool(converged), evaluations, residual)
        return self._last_record

    def _path_cycle(self, k: int | None) -> int:
        if self.path is None:
            raise InvalidArgument("give this cycle's x_d and dx_d, or a path=... at construction")
        step_k = self.k if k is None else int(k)
        if not 0 <= step_k < self.path.n_steps:
            raise InvalidArgument(f"cycle k={step_k} is outside the path's steps 0..{self.path.n_steps - 1}")
        self.k = step_k + 1
        return step_k

    def _cycle_samples(
        self, x_d: Any, dx_d: Any, x_d_next: Any, dx_d_next: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """This cycle's x_d[k], Δx_d[k], x_d[k+1], Δx_d[k+1] as checked float vectors.

        A method of weight 0 (explicit Euler) never evaluates the law at k+1, so its x_d[k+1] is
        not predicted (x_d[k] stands in); the others predict it as x_d ⊕ T_s·Δx_d when omitted.
        """
        task = self.task
        x = as_vector(task_value(x_d, task.value_size, "x_d"), "x_d", task.value_size)
        dx = as_vector(task_velocity(dx_d, task.dim, "dx_d"), "dx_d", task.dim)
        needs_next = self.stepper.method.weight > 0.0
        if needs_next and x_d_next is None and not self._warned_prediction:
            self._warned_prediction = True
            warnings.warn(
                f"method {self.stepper.method.name!r} evaluates the law at the next cycle, but no x_d_next was given: "
                "it is predicted as x_d ⊕ T_s·dx_d, which loses the method's order on a curved path; pass "
                "x_d_next and dx_d_next, or the whole path as ClikController(..., path=path)",
                ClikWarning,
                stacklevel=3,
            )
        dx_next = dx
        if dx_d_next is not None:
            dx_next = as_vector(task_velocity(dx_d_next, task.dim, "dx_d_next"), "dx_d_next", task.dim)
        if x_d_next is not None:
            x_next = as_vector(task_value(x_d_next, task.value_size, "x_d_next"), "x_d_next", task.value_size)
        elif needs_next:
            x_next = task.integrate(x, self.dt * dx)
        else:
            x_next = x
        return x, dx, x_next, dx_next

    def value(self, q: npt.ArrayLike) -> NDArray[np.float64]:
        """Task value f(q), shape (value_size,)."""
        return self.task.value(self.data, as_vector(q, "q", self.model.nq))

    def error(self, q: npt.ArrayLike, x_d: Any) -> NDArray[np.float64]:
        """Task error x_d ⊖ f(q), shape (dim,); ``x_d`` in any form :meth:`step` takes."""
        return self.task.error(task_value(x_d, self.task.value_size, "x_d"), self.value(q))
