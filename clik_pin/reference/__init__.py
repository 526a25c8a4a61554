"""The plain-NumPy reference of clik_pin's numerics: the readable version, and the tests' oracle, not an engine.

clik_pin runs on its compiled core (``clik_pin._core``, ``src/clik_core/``). The Python modules of
the numerics are the same mathematics written to be read next to the paper (Drexler, *Closed-Loop
Inverse Kinematics Algorithm with Implicit Numerical Integration*): plain NumPy and Pinocchio, one
expression per formula, no speed tricks, each function citing the equation it implements. Where
each equation lives:

- the task f(θ), J(θ), the error x_d ⊖ f(θ) of eq. (8), x ⊕ v and ∂e/∂θ of each kind, a mask and a
  stack — :mod:`clik_pin.reference.tasks` (what each kind is: :mod:`clik_pin.tasks`); ∂J/∂θ_i of
  eq. (16) and eq. (26) — its ``jacobian_derivatives``, via :mod:`clik_pin.reference.hessian`;
- J# of eq. (9) — :mod:`clik_pin.reference.inverse` (minimum-norm with its singularity measure,
  damped, singularity-robust, task priority, a stack's levels; the kinds: :mod:`clik_pin.inverse`);
- the law t(θ, k) of eq. (8), Δθ = J#t of eq. (9) and its derivative, eqs. (23)-(26) —
  :mod:`clik_pin.reference.law`;
- the methods' weights ϑ (eqs. 5, 35, 39, 43) — :mod:`clik_pin.integrators.methods`; the update
  law (11) with ψ of eq. (44) and Algorithm 1's step 1 (eqs. 12-13) —
  :mod:`clik_pin.reference.integrator` (``update_law``, ``Integrator``); steps 2-4 (eqs. 14-15) —
  its ``fixed_point``, the iteration count M of eq. (52) — :mod:`clik_pin.integrators.iteration`;
  Newton and quasi-Newton on the implicit equation — its ``newton`` (the solvers' configurations
  are :mod:`clik_pin.integrators`);
- joint limits as constraints (SNS, Flacco et al. 2015) — :mod:`clik_pin.reference.sns`,
  :mod:`clik_pin.reference.saturated`;
- the run loop k = 0..N−1 and Theorem 1's η, ν, ‖Δθ[k+1]‖∞ (eqs. 16-17) — this module.

This module runs them whole, so that tests can hold the core against them:

- :func:`run`: :func:`clik_pin.run` with the reference's loop (:func:`simulate`) in place of the
  core's, from the same prepared run (:func:`clik_pin.simulate.prepare_run`) to the same verdict;
- :class:`ReferenceController`: :class:`~clik_pin.controller.ClikController` stepping the
  reference integrator;
- :func:`run_bound`: Theorem 1's quantities along a run (:mod:`clik_pin.study.theorem1`).

The tests hold each bound component against these functions and against independent truths
(``tests/test_core_components.py``, ``tests/test_minimum_norm_oracle.py``), and whole runs against
:func:`run` (``tests/test_core_equality.py``). Nothing in clik_pin's runtime calls this module; it
is many times slower than the core (figures in docs/core.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

import clik_pin.reference.inverse as plain_inverse
import clik_pin.reference.tasks as plain_tasks
from clik_pin.compiled import BadInput
from clik_pin.controller import ClikController
from clik_pin.exceptions import InvalidArgument, SingularJacobian
from clik_pin.integrators import StepRecord
from clik_pin.limits import LimitLog
from clik_pin.paths import DesiredPath
from clik_pin.reference.integrator import Stepping
from clik_pin.reference.law import ClikLaw
from clik_pin.reference.stepper import ReferenceStepper
from clik_pin.result import Result
from clik_pin.simulate import ON_SINGULAR, prepare_run
from clik_pin.spec import ClikSpec
from clik_pin.stepping import Stepper, judge
from clik_pin.stops import NON_FINITE, StopRule
from clik_pin.tasks import Task
from clik_pin.validation import as_vector

Scalar = TypeVar("Scalar", bound=np.generic)



def run(
    robot: Any = None,
    frame: Any = None,
    path: Any = None,
    q0: Any = None,
    spec: ClikSpec | None = None,
    *,
    on_singular: str = "raise",
    stop_rule: StopRule | None = None,
    callback: Callable[[int, StepRecord], None] | None = None,
    warn: bool = True,
    extra_params: dict[str, object] | None = None,
    **overrides: Any,
) -> Result:
    """:func:`clik_pin.run` on the reference numerics: the same arguments, the same kind of result.

    ``result.meta["engine"]`` is ``"reference"``.
    """
    chosen = ClikSpec.of(spec, overrides)
    prepared = prepare_run(robot, frame, path, q0, chosen, on_singular=on_singular, extra_params=extra_params,
                           callback=callback)
    meta = {**prepared.meta, "engine": "reference"}
    stepper = ReferenceStepper(prepared.stepper)
    result = simulate(
        stepper.law, stepper, prepared.q0, on_singular=on_singular, stop_rule=stop_rule, params=prepared.params,
        meta=meta, callback=stepper.recording(prepared.recorder), limit_log=prepared.recorder.log,
    )
    return judge(result, prepared.stepper, prepared.recorder, tolerance=chosen.tolerance, warn=warn)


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
    """Integrate from θ[0] = ``q0`` over the law's path, k = 0..N−1: θ[k+1] from θ[k] by ``integrator.step``.

    Each step is eq. (9) into the update law (11) (Algorithm 1 for the implicit methods); x[k] =
    f(θ[k]) and e[k] = x_d[k] ⊖ x[k] (eq. 8) are recorded from the same kinematics pass that the
    step at θ[k] uses.

    Args:
        law: The CLIK law (task, path, gain, inverse).
        integrator: The method and solver, built on the same law (an
            :class:`~clik_pin.reference.integrator.Integrator`, or anything with its ``step``).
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
        errors[k] = plain_tasks.error(law.task, path.x_d[k], kinematics.x)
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




class ReferenceController(ClikController):
    """:class:`~clik_pin.controller.ClikController` stepping the reference integrator (same arguments).

    Every input goes through the controller's Python checks, then the reference law follows a
    two-sample path x_d[k], x_d[k+1] at step 0.
    """

    def _make_engine(self) -> Any:
        return _ReferenceEngine(self.stepper, self.task, self.dt)


class _ReferenceEngine:
    """The reference's control cycle, with the core's signature.

    Every input goes through the Python checks (:meth:`ClikController._checked`) first, then the
    law follows a two-sample path x_d[k], x_d[k+1] at step 0.
    """

    #: The reference reads the live model but keeps limits derived from it: compare those.
    follows_model = False
    whole_model_watch = False

    def __init__(self, stepper: Stepper, task: Task, dt: float) -> None:
        self.reference = ReferenceStepper(stepper)
        self.task = task
        self.dt = dt
        self.cycle = ReferenceStepData()

    def step(self, *arguments: Any) -> None:
        """Refuses unchecked inputs (``BadInput``), so the caller runs its checks first."""
        raise BadInput("the reference checks its inputs")

    def checked_step(
        self, q: Any, x: Any, dx: Any, x_next: Any, dx_next: Any, out: NDArray[np.float64], cycle: ReferenceStepData
    ) -> None:
        """θ[k+1] into ``out`` and what the step did into ``cycle``, from checked inputs."""
        if dx_next is None:
            dx_next = dx
        if x_next is None:
            moves = self.reference.stepper.method.weight > 0.0
            x_next = plain_tasks.integrate(self.task, x, self.dt * dx) if moves else x
        self.reference.law.path = DesiredPath(x_d=np.stack([x, x_next]), dx_d=np.stack([dx, dx_next]), dt=self.dt)
        record = self.reference.step(q, 0)
        out[:] = record.q
        held, scale = self.reference.last_limits()
        cycle.fill(record, held, scale)


@dataclass
class ReferenceStepData:
    """What a reference cycle did, read as ``clik_pin._core.StepData`` is.

    The step's record's fields (``iterations``, ``alteration``, ``ratio``, ``converged``,
    ``evaluations``, ``residual``) are read through to :attr:`record`.
    """

    record: StepRecord = StepRecord(np.zeros(0))
    held: NDArray[np.bool_] | None = None
    scale: float = 1.0

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "record":  # not there yet (copying, unpickling)
            raise AttributeError(name)
        return getattr(self.record, name)

    def fill(self, record: StepRecord, held: NDArray[np.bool_] | None, scale: float) -> None:
        """Take a step's record, its held joints (``None`` without limits) and its scale."""
        self.record, self.held, self.scale = record, held, scale


def run_bound(result: Result, law: ClikLaw) -> Any:
    """Theorem 1's η, ν, ‖Δθ[k+1]‖∞ and the exact map derivative along ``result``, in Python.

    The reference of :func:`clik_pin.study.theorem1.run_bound` (which the core computes).

    Raises:
        NotImplementedError: If the task has no Jacobian derivatives.
    """
    from clik_pin.study.theorem1 import RunBound, inf_norm  # the study's types; the core modules import no study

    task, data, inverse = law.task, law.data, law.inverse
    n = int(task.model.nv)
    eta = nu = dtheta_next = 0.0
    steps = result.q.shape[0] - 1
    radius = np.full(steps, math.inf)
    norm = np.full(steps, math.inf)
    for k, q in enumerate(result.q):
        derivatives = plain_tasks.jacobian_derivatives(task, data, q)  # (nv, dim, nv), [i] = ∂J/∂θ_i
        nu = max(nu, max(inf_norm(derivative) for derivative in derivatives))  # eq. (16)
        kinematics = law.evaluate(q)
        try:
            pseudo_inverse = plain_inverse.matrix(inverse, kinematics.jacobian)
        except SingularJacobian:
            eta = math.inf
            continue
        eta = max(eta, inf_norm(pseudo_inverse))
        if k == 0:
            continue
        try:
            dtheta = law.velocity(kinematics, k)  # Δθ[k] as the implicit difference of step k−1
        except SingularJacobian:
            dtheta_next = math.inf
            continue
        dtheta_next = max(dtheta_next, float(np.max(np.abs(dtheta))))
        try:  # eq. (26)
            derivative = law.velocity_jacobian(kinematics, dtheta, k, jacobian_derivatives=derivatives)
        except InvalidArgument:  # no exact derivative for this inverse or task: not measured
            radius[k - 1] = norm[k - 1] = math.nan
            continue
        except SingularJacobian:
            continue
        radius[k - 1] = float(np.max(np.abs(np.linalg.eigvals(derivative))))
        norm[k - 1] = inf_norm(derivative)
    return RunBound(
        eta=eta,
        nu=nu,
        dtheta_next=dtheta_next,
        n=n,
        alpha=float(law.alpha),
        dt=float(law.path.dt),
        derivative_radius=radius,
        derivative_norm=norm,
    )
