"""The task interface: the map θ ↦ x = f(θ) and its task Jacobian J(θ) (paper, Section 2)."""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, ClassVar, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.bound import CoreBound, TaskBase, _core
from clik_pin.compiled import core_model
from clik_pin.exceptions import InvalidArgument
from clik_pin.poses import check_unit_quaternions
from clik_pin.robot import resolve_frame


def require_degrees_of_freedom(model: pin.Model) -> None:
    """Refuse a model without degrees of freedom before any Pinocchio call on it.

    Pinocchio's frame Jacobians of a model with ``nv == 0`` (no joint, or only fixed joints)
    write out of bounds and crash the interpreter, so every task checks this first.

    Raises:
        InvalidArgument: If ``model`` is not a Pinocchio model or has ``nv == 0``.
    """
    nv = getattr(model, "nv", None)
    if not isinstance(nv, int):
        raise InvalidArgument(f"a task needs a pinocchio.Model, got {type(model).__name__}")
    if nv < 1:
        name = getattr(model, "name", "")
        who = f"robot {name!r}" if name else "the model"
        raise InvalidArgument(
            f"{who} has no degrees of freedom (nv = 0: no joint, or only fixed joints); "
            "CLIK needs at least one movable joint: give a robot with revolute or prismatic joints"
        )


def shape_of(value: Any) -> tuple[int, ...] | None:
    """``np.shape(value)``, or ``None`` for a ragged value (e.g. a (position, rotation) pair) numpy cannot shape."""
    try:
        return tuple(np.shape(value))
    except ValueError:
        return None


def _on_core(task: Task) -> Any:
    """The core's object of a built-in kind's task (its ``core_function``, unmasked).

    The object is kept on the task (with its Pinocchio workspace, made at the first call) while the
    task's frames and model stay those it was made for; it is not pickled (:class:`CoreBound`).
    """
    key = (task.frame_id, getattr(task, "reference_id", None), id(task.model), int(task.model.nv))
    cached = vars(task).get("_cached_core_task")
    if cached is None or cached[0] != key:
        cached = (key, _core.Task(task.core_function(), [], key[3]))
        task.__dict__["_cached_core_task"] = cached
    return cached[1]


def _floats(value: Any) -> NDArray[np.float64]:
    return np.asarray(value, dtype=float)


# What a built-in kind computes, on the core: each kind's class takes those of these that its
# kind has (e.g. ``kinematics = core_kinematics``); the plain versions are clik_pin.reference.tasks.


def core_kinematics(
    self: Task, data: pin.Data, q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """f(θ), shape (value_size,), and J(θ), shape (dim, nv), of eqs. (8)-(9), computed by the core.

    ``data`` is not written: the core keeps a workspace of its own (a user's task uses ``data``).
    """
    x, jacobian = _on_core(self).kinematics(core_model(self.model), _floats(q))
    return np.asarray(x), np.asarray(jacobian)


def core_jacobian_derivatives(self: Task, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """∂J/∂θ_i (eq. 16's ν, eq. 26) for every tangent direction i, shape (nv, dim, nv), computed by the core."""
    derivatives = _on_core(self).jacobian_derivatives(core_model(self.model), _floats(q))
    return np.ascontiguousarray(np.stack([np.asarray(d) for d in derivatives]))


def core_error(self: Task, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The error x_d ⊖ f(θ) of eq. (8), shape (dim,), on the kind's group, computed by the core."""
    return np.asarray(_on_core(self).error(_floats(x_d), _floats(x)))


def core_integrate(self: Task, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """X ⊕ v on the kind's group, shape (value_size,), computed by the core."""
    return np.asarray(_on_core(self).integrate(_floats(x), _floats(v)))


def core_error_jacobian(
    self: Task, x_d: NDArray[np.float64], x: NDArray[np.float64], jacobian: NDArray[np.float64]
) -> NDArray[np.float64]:
    """∂e/∂θ of e(θ) = x_d ⊖ f(θ) at fixed x_d, shape (dim, nv), computed by the core."""
    return np.asarray(_on_core(self).error_jacobian(_floats(x_d), _floats(x), _floats(jacobian)))


class _NamedAfterClass:
    """The ``kind`` of a task class that declares none: its class name (registering still needs one declared)."""

    def __get__(self, instance: object, owner: type) -> str:
        return owner.__name__


class Task(CoreBound, TaskBase):
    """A task: forward kinematics into the task space and its Jacobian.

    Subclasses set :attr:`dim` (the dimension of the task space, i.e. of task errors and
    velocities) and :attr:`value_size` (the length of the stored task value x, which equals
    ``dim`` for vector-valued tasks and is larger for tasks on a Lie group, e.g. a pose stored
    as position and quaternion), and implement :meth:`kinematics`.

    The CLIK convention is used throughout: :meth:`jacobian` is ∂x/∂θ (not the Jacobian of the
    error, as in pink or mink), and :meth:`error` is e = x_d ⊖ x.

    A task kind is one room: besides its numerics, its class holds every fact the rest of the
    package asks about the kind (the class attributes and classmethods below, :data:`FACTS`):
    the units of its error axes (status, tolerances), its value width (the default task of a
    path), how a world offset or a world pose becomes one of its values (paths, the CLI), which
    Pinocchio types it reads as a target, whether it has Jacobian derivatives (Newton, Theorem 1)
    and the name of its type in the compiled core. A kind registered with
    :func:`clik_pin.tasks.register` is then known to ``make_task``, ``--task``, the status and
    the path builders without editing them (docs/core.md, "Adding a task").

    Every task is an object of the compiled core (``clik_pin._core.TaskBase``, :mod:`clik_pin.bound`):
    the core computes a built-in kind itself (:attr:`core_kind`) and calls any other task's
    :meth:`kinematics` (and, when it has them, its :meth:`jacobian_derivatives`, :meth:`error`,
    :meth:`integrate` and :meth:`error_jacobian`) back, on a ``pin.Data`` of the object's own
    (made from :attr:`model` at the first call, and not pickled).

    Attributes:
        model: The Pinocchio model.
        frame: Name of the task frame.
        frame_id: Index of the task frame in ``model.frames``.
    """

    _core_base = TaskBase

    #: The kind's name (a key of :data:`clik_pin.tasks.TASKS` for a registered kind); a class of
    #: yours that declares none is named after itself.
    kind: str = cast(str, _NamedAfterClass())
    #: Dimension of the task space: of errors, velocities and Jacobian rows.
    dim: int
    #: Length of the stored task value x (``dim`` for a vector task, more on a Lie group).
    value_size: int
    #: The unit of each error axis, ``dim`` entries: ``"m"`` (linear, held to the linear
    #: tolerance), ``"rad"`` (angular, the angular tolerance) or ``""`` (unknown, as linear).
    #: ``None``: not known at all (a user task), every axis ``""``.
    axis_units: tuple[str, ...] | None = None
    #: The kind's name in the compiled core (the ``kind`` of its bound class, which
    #: :meth:`core_function` builds, ``src/clik_core/tasks.hpp``), or ``None`` when the core has
    #: no type for it (it then calls the task back, see docs/core.md). A subclass inherits it, but
    #: is the core's kind only when it overrides none of the kind's numerics
    #: (:func:`clik_pin.tasks.core_kind_of`).
    core_kind: ClassVar[str | None] = None
    #: Whether :meth:`jacobian_derivatives` is implemented (Newton's eq. 26, Theorem 1's ν); a
    #: subclass that does not say is given whether it has the method.
    has_derivatives: bool = False
    #: Whether the error is a plain difference x_d − x row by row (angles possibly wrapped), so
    #: that ∂e/∂θ = −J and a mask keeps the error Jacobian exact (False on a Lie group, where
    #: every row of ∂e/∂θ mixes all rows of J).
    vector_error: bool = True
    #: Whether the value's first three entries are the frame origin's world position [m] (the
    #: status checks such a task's target against the arm's reach).
    world_position: bool = False
    #: Which parts of a world pose the value holds: ``"position"``, ``"rotation"`` (``clik-pin run
    #: --target-pose`` refuses the parts a task would ignore, and asks for those it needs).
    pose_parts: tuple[str, ...] = ()
    #: Where the value holds unit quaternions (qx, qy, qz, qw): the first entry of each (a pose:
    #: ``(3,)``; an orientation: ``(0,)``). The values a run or a controller is given are refused
    #: when one of these is not a rotation's (:meth:`check_values`).
    quaternions_at: tuple[int, ...] = ()

    def __init__(self, model: pin.Model, frame: str | int) -> None:
        require_degrees_of_freedom(model)
        self.model = model
        self.frame_id = resolve_frame(model, frame)
        self.frame = model.frames[self.frame_id].name

    def check_values(self, values: NDArray[np.float64], name: str = "x_d") -> None:
        """Refuse task values, shape (n, value_size), whose quaternions are not unit ones (:attr:`quaternions_at`).

        Raises:
            InvalidArgument: Naming the row and the norm, for a quaternion with |‖q‖ − 1| above
                :data:`clik_pin.poses.ROTATION_TOLERANCE` (a zero or non-finite one included).
        """
        for start in self.quaternions_at:
            check_unit_quaternions(np.asarray(values, dtype=float)[:, start:start + 4], name)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "has_derivatives" not in vars(cls):  # see has_derivatives: the fact follows the method
            cls.has_derivatives = cls.jacobian_derivatives is not Task.jacobian_derivatives

    @classmethod
    def offset_value(
        cls, start: NDArray[np.float64], offset: NDArray[np.float64], rpy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The value reached from ``start`` by a world offset and a world rotation.

        The rotation R_off = R_z(rz)·R_y(ry)·R_x(rx) (``pin.rpy.rpyToMatrix``) turns the frame
        about its origin: R_target = R_off·R_start (:func:`clik_pin.paths.offset_target`).

        Args:
            start: Start value, shape (value_size,).
            offset: World translation (dx, dy, dz) [m], shape (3,).
            rpy: (rx, ry, rz) [rad], shape (3,).

        Raises:
            InvalidArgument: For a kind without a frame (the base class: e.g. a user task).
        """
        raise InvalidArgument(
            f"a target offset needs a frame task, not a {cls._kind_name()!r} task; build the path with from_samples"
        )

    @classmethod
    def pose_value(cls, position: NDArray[np.float64], rpy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The value of a world pose (:func:`clik_pin.paths.pose_target`).

        Args:
            position: (x, y, z) [m], shape (3,).
            rpy: Roll-pitch-yaw (rx, ry, rz) [rad] about fixed world axes, shape (3,).

        Raises:
            InvalidArgument: For a kind without a frame (the base class).
        """
        raise InvalidArgument(f"a target pose needs a frame task, not a {cls._kind_name()!r} task")

    @classmethod
    def reads_target(cls, target: object) -> bool:
        """Whether ``target`` is one of this kind's values in a Pinocchio form (not an array of value_size).

        E.g. a ``pin.SE3`` or a 4×4 matrix for a pose, a ``pin.Quaternion`` or a 3×3 matrix for
        an orientation (:func:`clik_pin.tasks.value_width`); False in the base class.
        """
        return False

    def core_function(self) -> Any:
        """The compiled core's object of this task's kind, on its frames (e.g. ``_core.PositionTask(frame_id)``).

        Each kind with a :attr:`core_kind` defines it; the core computes a task of such a class
        itself when the class overrides none of the kind's numerics
        (:func:`clik_pin.tasks.core_kind_of`).

        Raises:
            InvalidArgument: For a task the core has no type for (it calls such a task back).
        """
        raise InvalidArgument(f"the compiled core has no type for a {self._kind_name()!r} task; it calls it back")

    @classmethod
    def _kind_name(cls) -> str:
        """The kind's name for messages (the class name when the kind is set per instance)."""
        return str(getattr(cls, "kind", cls.__name__))

    @abstractmethod
    def kinematics(self, data: pin.Data, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One kinematics pass: the task value and the task Jacobian at ``q``.

        Args:
            data: Workspace for ``model`` (modified).
            q: Configuration, shape (nq,).

        Returns:
            ``(x, J)``: task value, shape (value_size,), and task Jacobian, shape (dim, nv).
        """

    def jacobian_derivatives(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂J/∂θ_i for every tangent direction i (Theorem 1's ν, eq. 16; Newton's eq. 26).

        Args:
            data: Workspace for ``model`` (modified).
            q: Configuration, shape (nq,).

        Returns:
            Array of shape (nv, dim, nv) whose ``[i]`` is ∂J/∂θ_i.

        Raises:
            NotImplementedError: If the task does not provide them.
        """
        raise NotImplementedError(f"the {self.kind} task does not provide Jacobian derivatives")

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task error e = x_d ⊖ x, shape (dim,): eq. (8)'s x_d[k] − f(θ), the plain difference for vector tasks.

        Args:
            x_d: Desired value x_d[k], shape (value_size,).
            x: Task value f(θ), shape (value_size,).
        """
        return x_d - x

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """X ⊕ v, the inverse of :meth:`error`: ``error(integrate(x, v), x) == v``.

        Args:
            x: Task value, shape (value_size,).
            v: Task-space displacement, shape (dim,).

        Returns:
            The displaced task value, shape (value_size,); x + v for vector tasks.
        """
        return x + v

    def error_jacobian(
        self, x_d: NDArray[np.float64], x: NDArray[np.float64], jacobian: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """∂e/∂θ of the error e(θ) = x_d ⊖ f(θ) at fixed x_d, shape (dim, nv).

        −J for vector tasks; tasks on a Lie group add the derivative of their log map
        (e.g. ``-Jlog6(E)·Ad(E⁻¹)·J``). Newton solvers need it for ∂t/∂θ = α·∂e/∂θ.

        Args:
            x_d: Desired task value, shape (value_size,).
            x: Task value f(θ), shape (value_size,).
            jacobian: Task Jacobian J(θ), shape (dim, nv).
        """
        return -jacobian

    def value(self, data: pin.Data, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task value x = f(q), shape (value_size,)."""
        return self.kinematics(data, q)[0]

    def describe(self) -> dict[str, object]:
        """JSON-ready description of the task."""
        return {"task": self.kind, "frame": self.frame, "dim": self.dim}
