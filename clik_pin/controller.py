"""A CLIK solver for one control cycle at a time, to sit inside a user's own loop.

Example:
    .. code-block:: python

        import pinocchio as pin
        from clik_pin.controller import ClikController

        solver = ClikController(model, "panda_hand", task="pose", alpha=5.0, dt=0.01, method="it")
        for k in range(n):
            q = solver.step(q, x_d[k], dx_d[k])   # next configuration for this cycle

No global state: each solver owns its task, law, integrator and exactly one ``pin.Data``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin import backend as backend_module
from clik_pin.backend import choose as choose_backend
from clik_pin.backend import make_solver as make_core_solver
from clik_pin.integrators import Integrator, PinocchioSpace, StepRecord, get_method, make_solver
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.inverse import GeneralizedInverse
from clik_pin.law import ClikLaw
from clik_pin.limits import JointLimits, LimitedSpace
from clik_pin.paths import DesiredPath
from clik_pin.tasks import Task, make_task
from clik_pin.validation import as_vector


class ClikController:
    """One CLIK step θ[k] → θ[k+1] per call, for a ``pin.Model`` and a task frame.

    The implicit methods need x_d and Δx_d of the next cycle too (eq. 13-14 at k+1). Pass them
    as ``x_d_next``/``dx_d_next`` when known; otherwise the next sample is predicted as
    x_d ⊕ T_s·Δx_d with the same Δx_d (exact for constant velocities).

    Args:
        model: The Pinocchio model.
        frame: Task frame name or index (ignored when ``task`` is a :class:`Task`).
        task: Task kind (e.g. ``"pose"``) or a task instance on ``model``.
        alpha: Feedback gain α [1/s].
        dt: Control period T_s [s].
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        theta: ϑ for ``method="theta"``.
        inverse: Generalized inverse; minimum-norm by default.
        solver: Implicit solver name or instance.
        iterations: Iteration rule of the fixed-point solver.
        data: The ``pin.Data`` to work in (one per solver); a new one by default.
        mask: Axes to track (see :class:`~clik_pin.tasks.MaskedTask`).
        limits: Keep the model's joint position limits (clamp after each step).
        velocity_limits: |θ̇| bounds, shape (nv,), scaling each step.
        backend: ``"auto"`` (the compiled core when it covers the combination), ``"core"`` or
            ``"python"`` (see :mod:`clik_pin.backend`).

    Attributes:
        backend: The backend that runs the steps, ``"core"`` or ``"python"``.
        backend_note: Why not the core, when ``backend`` is ``"python"`` under ``"auto"``.
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str | int,
        *,
        task: str | Task = "pose",
        alpha: float = 5.0,
        dt: float = 0.01,
        method: str = "it",
        theta: float | None = None,
        inverse: GeneralizedInverse | None = None,
        solver: str | ImplicitSolver = "fixed-point",
        iterations: str | int = "paper",
        data: pin.Data | None = None,
        mask: Sequence[bool | int] | None = None,
        limits: bool = False,
        velocity_limits: npt.ArrayLike | None = None,
        backend: str = "auto",
    ) -> None:
        self.model = model
        self.data = data if data is not None else model.createData()
        self.task = task if isinstance(task, Task) else make_task(task, model, frame, mask=mask)
        self.dt = float(dt)
        zeros = DesiredPath(
            x_d=np.tile(self.task.value(self.data, pin.neutral(model)), (2, 1)),
            dx_d=np.zeros((2, self.task.dim)),
            dt=dt,
        )
        self.law = ClikLaw(self.task, zeros, alpha, inverse=inverse, data=self.data)
        space: PinocchioSpace | LimitedSpace = PinocchioSpace(model)
        if limits or velocity_limits is not None:
            space = LimitedSpace(space, JointLimits.from_model(model), velocity_limits=velocity_limits, dt=dt)
        solver_obj = solver if isinstance(solver, ImplicitSolver) else make_solver(solver, iterations)
        method_obj = get_method(method, theta)
        self.integrator = Integrator(method_obj, self.law, space, self.dt, solver=solver_obj)
        self._last_record: StepRecord | None = None
        #: θ[k+1] and the rest of the last core step's record, made a StepRecord only when read
        self._core_record: tuple[NDArray[np.float64], tuple[int, float, float, bool, int, float]] | None = None
        self._nq = int(model.nq)
        implicit_solver = solver_obj if method_obj.implicit else None
        self.backend, self.backend_note = choose_backend(backend, self.law, implicit_solver, space)
        self._core = None
        if self.backend == "core":
            self._core = make_core_solver(self.law, method_obj, implicit_solver, space, self.dt)

    def step(
        self,
        q: npt.ArrayLike,
        x_d: npt.ArrayLike,
        dx_d: npt.ArrayLike,
        x_d_next: npt.ArrayLike | None = None,
        dx_d_next: npt.ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """θ[k+1] for this cycle.

        Args:
            q: Current configuration θ[k], shape (nq,).
            x_d: Desired task value of this cycle, shape (value_size,).
            dx_d: Desired task velocity of this cycle, shape (dim,).
            x_d_next: Desired value of the next cycle (predicted when omitted).
            dx_d_next: Desired velocity of the next cycle (``dx_d`` when omitted).

        Returns:
            θ[k+1], shape (nq,).

        Raises:
            SingularJacobian: With the minimum-norm inverse at a singular configuration.
            InvalidArgument: For inputs of the wrong shape.
        """
        if self._core is not None:
            out = np.empty(self._nq)
            try:  # the core reads float arrays in place and checks sizes and finiteness: no numpy validation
                self._core_record = (out, self._core.step(q, x_d, dx_d, x_d_next, dx_d_next, out))
            except backend_module.core.BadInput:  # lists, other dtypes or bad values: the Python checks say why
                self._core_record = (out, self._core.step(*self._checked(q, x_d, dx_d, x_d_next, dx_d_next), out))
            return out
        q, x_d, dx_d, x_next, dx_next = self._checked(q, x_d, dx_d, x_d_next, dx_d_next)
        self.law.path = DesiredPath(x_d=np.stack([x_d, x_next]), dx_d=np.stack([dx_d, dx_next]), dt=self.dt)
        self._last_record = self.integrator.step(q, 0)
        return self._last_record.q

    @property
    def last_record(self) -> StepRecord | None:
        """The :class:`~clik_pin.integrators.StepRecord` of the last step (``None`` before the first)."""
        if self._core_record is not None:
            q, (iterations, alteration, ratio, converged, evaluations, residual) = self._core_record
            return StepRecord(q, iterations, alteration, ratio, bool(converged), evaluations, residual)
        return self._last_record

    def _checked(
        self,
        q: npt.ArrayLike,
        x_d: npt.ArrayLike,
        dx_d: npt.ArrayLike,
        x_d_next: npt.ArrayLike | None,
        dx_d_next: npt.ArrayLike | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The step's inputs as checked float vectors, the next sample predicted when not given.

        Raises:
            InvalidArgument: For inputs of the wrong shape or not finite.
        """
        q = as_vector(q, "q", self.model.nq)
        x_d = as_vector(x_d, "x_d", self.task.value_size)
        dx_d = as_vector(dx_d, "dx_d", self.task.dim)
        dx_next = dx_d if dx_d_next is None else as_vector(dx_d_next, "dx_d_next", self.task.dim)
        if x_d_next is None:
            x_next = self.task.integrate(x_d, self.dt * dx_d)
        else:
            x_next = as_vector(x_d_next, "x_d_next", self.task.value_size)
        return q, x_d, dx_d, x_next, dx_next

    def value(self, q: npt.ArrayLike) -> NDArray[np.float64]:
        """Task value f(q), shape (value_size,)."""
        return self.task.value(self.data, as_vector(q, "q", self.model.nq))

    def error(self, q: npt.ArrayLike, x_d: npt.ArrayLike) -> NDArray[np.float64]:
        """Task error x_d ⊖ f(q), shape (dim,)."""
        return self.task.error(as_vector(x_d, "x_d", self.task.value_size), self.value(q))
