"""A CLIK solver, described: what to track and how to integrate it, frozen and checked once.

A :class:`ClikSpec` is everything of a run or a controller that is not the robot, the frame, the
path and θ[0]: the task kind, the method (eqs. 10-11 and its ϑ), the gain α of eq. (8), the
implicit solver with its iteration rule (Algorithm 1, eq. 52; Newton), the generalized inverse of
eq. (9), the joint and speed limits and the tolerance of the verdict. :func:`clik_pin.run`,
:class:`~clik_pin.controller.ClikController` and ``clik-pin run`` take one, and any of its fields
as keyword overrides:

    >>> from clik_pin import ClikSpec
    >>> spec = ClikSpec(method="it", alpha=20.0, solver="newton")
    >>> spec.replace(alpha=50.0).alpha
    50.0

A spec checks what it can without the robot when it is made (names, ranges, the iteration rule);
what needs the model (the limits' and speeds' shapes) is checked when a run or controller is
built on it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from clik_pin import defaults
from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.integrators import IterationRule, get_method, make_solver
from clik_pin.integrators.base import ImplicitSolver
from clik_pin.inverse import GeneralizedInverse
from clik_pin.limits import JointLimits
from clik_pin.status import Tolerance
from clik_pin.tasks import TASKS, Task
from clik_pin.validation import non_negative

#: The fields a stepper is built from (:meth:`ClikSpec.stepper_options`).
_STEPPER_FIELDS = (
    "alpha", "method", "theta", "solver", "iterations", "inverse", "limits", "velocity_limits", "free_base",
)
#: The joint-limit modes a spec names (or ``None``: saturate where the model has limits, True, False).
LIMIT_MODES = ("saturate", "clamp", "off")


@dataclass(frozen=True)
class ClikSpec:
    """The specification of a CLIK solver (frozen; :meth:`replace` makes a changed copy).

    Attributes:
        task: Task kind (``"position"``, ``"orientation"``, ``"pose"``, ``"planar-position"``,
            ``"planar-pose"``) or a :class:`~clik_pin.tasks.Task`; ``None``: the kind the path's
            values are for (pose for 7-wide, position for 3-wide).
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"`` (eqs. 10-11).
        theta: ϑ ∈ [0, 1] for ``method="theta"``.
        alpha: Feedback gain α ≥ 0 of eq. (8) [1/s].
        solver: Implicit solver name (``"fixed-point"`` = Algorithm 1, ``"newton"``,
            ``"quasi-newton"``) or instance.
        iterations: Iteration rule of the implicit solver: ``"tol:1e-10,cap:50"`` by default,
            ``"paper"`` (M = ⌊5(1+α)⌋, eq. 52), a count, or ``"tol:X[,cap:N]"``.
        inverse: Generalized inverse J# of eq. (9); minimum-norm by default.
        limits: ``"saturate"`` (SNS, the default where the model has finite limits), ``"clamp"``,
            ``"off"``/``False``, or a :class:`~clik_pin.limits.JointLimits` to saturate on.
        velocity_limits: ``None`` (the model's, when saturating), ``"model"``, ``"off"``, or |θ̇|
            bounds, shape (nv,) [rad/s].
        tolerance: How far from its path a run may end (:class:`~clik_pin.status.Tolerance`:
            1e-3 m and 1e-2 rad by default; one number for both, or a (linear, angular) pair).
        free_base: Let a floating base move like a joint (held by default).
    """

    task: str | Task | None = None
    method: str = defaults.METHOD
    theta: float | None = None
    alpha: float = defaults.ALPHA
    solver: str | ImplicitSolver = "fixed-point"
    iterations: str | int | IterationRule | None = defaults.ITERATIONS
    inverse: GeneralizedInverse | None = None
    limits: bool | str | JointLimits | None = None
    velocity_limits: npt.ArrayLike | str | None = None
    tolerance: Tolerance | float | tuple[float, float] | None = None
    free_base: bool = False

    def __post_init__(self) -> None:
        if self.task is not None and not isinstance(self.task, Task) and self.task not in TASKS:
            raise UnknownName("task", self.task, TASKS, "or give a clik_pin.tasks.Task")
        get_method(self.method, self.theta)
        object.__setattr__(self, "alpha", non_negative(self.alpha, "alpha", " [1/s]"))
        if self.iterations is None:  # as a run's iterations=None: the default rule
            object.__setattr__(self, "iterations", defaults.ITERATIONS)
        iterations = self.iterations if self.iterations is not None else defaults.ITERATIONS
        if not isinstance(self.solver, ImplicitSolver):
            make_solver(self.solver, iterations)
        rule = iterations if isinstance(iterations, IterationRule) else IterationRule.parse(iterations)
        rule.budget(self.alpha)
        if self.inverse is not None and not isinstance(self.inverse, GeneralizedInverse):
            raise InvalidArgument(
                f"inverse must be a GeneralizedInverse (e.g. clik_pin.DampedLeastSquares(0.05)), got {self.inverse!r}"
            )
        limits = self.limits
        if not (limits is None or isinstance(limits, (bool, JointLimits)) or limits in LIMIT_MODES):
            raise InvalidArgument(
                f"limits must be one of {LIMIT_MODES}, True/False/None or a JointLimits, got {limits!r}"
            )
        speeds = self.velocity_limits
        if isinstance(speeds, str) and speeds not in ("model", "off"):
            raise InvalidArgument(f"velocity_limits must be 'model', 'off', None or |θ̇| bounds, got {speeds!r}")
        Tolerance.parse(self.tolerance)
        if not isinstance(self.free_base, (bool, np.bool_)):
            raise InvalidArgument(f"free_base must be True or False, got {self.free_base!r}")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The fields a spec has (and a run or controller takes as overrides)."""
        return tuple(item.name for item in dataclasses.fields(cls))

    def replace(self, **overrides: Any) -> ClikSpec:
        """A copy with ``overrides`` applied (and checked).

        Raises:
            InvalidArgument: For a name that is not a field (the message lists them) or a bad value.
        """
        unknown = sorted(set(overrides) - set(self.field_names()))
        if unknown:
            raise InvalidArgument(
                f"unknown option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; a ClikSpec has "
                f"{', '.join(self.field_names())}"
            )
        return dataclasses.replace(self, **overrides) if overrides else self

    @classmethod
    def of(cls, spec: ClikSpec | None, overrides: dict[str, Any]) -> ClikSpec:
        """``spec`` (the defaults when ``None``) with ``overrides`` applied.

        Raises:
            InvalidArgument: If ``spec`` is not a ClikSpec, or as :meth:`replace`.
        """
        if spec is not None and not isinstance(spec, ClikSpec):
            raise InvalidArgument(f"spec must be a ClikSpec, got {type(spec).__name__}")
        return (spec or cls()).replace(**overrides)

    def stepper_options(self) -> dict[str, Any]:
        """The keywords of :func:`clik_pin.stepping.make_stepper` this spec gives (all but task and tolerance)."""
        return {name: getattr(self, name) for name in _STEPPER_FIELDS}

    def describe(self) -> dict[str, object]:
        """JSON-ready description (what a result header records of it)."""
        def plain(value: Any) -> Any:
            if value is None or isinstance(value, (str, bool, int)):
                return value
            if isinstance(value, JointLimits):
                return {"joint_limits": "given", "bounded": int(np.count_nonzero(value.bounded))}
            if isinstance(value, float):
                return value if math.isfinite(value) else str(value)
            describe = getattr(value, "describe", None)
            if callable(describe):
                return describe()
            if isinstance(value, IterationRule):
                return str(value)
            return np.asarray(value).tolist()

        return {name: plain(getattr(self, name)) for name in self.field_names()}
