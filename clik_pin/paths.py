"""Desired task-space paths x_d[k] and their velocities Δx_d[k], k = 0..N."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.poses import task_value, task_values
from clik_pin.validation import as_matrix, as_vector, positive, positive_int

if TYPE_CHECKING:
    from clik_pin.tasks import Task


@dataclass(frozen=True)
class DesiredPath:
    """Samples of a desired path at t = k·dt, k = 0..N.

    Attributes:
        x_d: Desired task values, shape (N+1, value_size).
        dx_d: Desired task velocities Δx_d[k] as used in the task vector (eq. 8),
            shape (N+1, dim), [task unit / s].
        dt: Sample period T_s, [s].
    """

    x_d: NDArray[np.float64]
    dx_d: NDArray[np.float64]
    dt: float

    def __post_init__(self) -> None:
        x_d = as_matrix(self.x_d, "x_d")
        dx_d = as_matrix(self.dx_d, "dx_d")
        if x_d.shape[0] != dx_d.shape[0]:
            raise InvalidArgument(
                f"x_d and dx_d must have the same number of samples (N+1), got {x_d.shape[0]} and {dx_d.shape[0]}"
            )
        if x_d.shape[0] < 2:
            raise InvalidArgument(f"a path needs N >= 1, i.e. at least 2 samples, got {x_d.shape[0]}")
        x_d.setflags(write=False)
        dx_d.setflags(write=False)
        object.__setattr__(self, "x_d", x_d)
        object.__setattr__(self, "dx_d", dx_d)
        object.__setattr__(self, "dt", positive(self.dt, "dt", " [s]"))

    @property
    def n_steps(self) -> int:
        """N, the number of steps (the path has N+1 samples)."""
        return int(self.x_d.shape[0] - 1)

    @property
    def times(self) -> NDArray[np.float64]:
        """Sample times k·dt, shape (N+1,) [s]."""
        return cast(NDArray[np.float64], np.arange(self.n_steps + 1) * self.dt)


def straight_line(
    start: npt.ArrayLike,
    displacement: npt.ArrayLike,
    n_steps: int,
    dt: float,
    *,
    velocity_per_step: bool = False,
) -> DesiredPath:
    """Straight line x_d[k] = start + (k/N)·d, traversed at constant speed (eq. 50).

    Args:
        start: Start point x_d[0], shape (m,).
        displacement: d, the vector from start to end, shape (m,).
        n_steps: N ≥ 1.
        dt: Sample period T_s > 0, [s].
        velocity_per_step: If ``True``, Δx_d[k] = d/N, eq. (51) as printed in the paper
            (a per-step increment, which the update law then multiplies by T_s). If
            ``False`` (default), Δx_d[k] = d/(N·T_s), the true velocity of the path.

    Returns:
        The path, with N+1 samples.
    """
    n_steps = positive_int(n_steps, "n_steps (N)")
    dt = positive(dt, "dt", " [s]")
    start = as_vector(start, "start")
    displacement = as_vector(displacement, "displacement", start.shape[0])
    k = np.arange(n_steps + 1)[:, None]
    x_d = start + (k / n_steps) * displacement
    velocity = displacement / n_steps if velocity_per_step else displacement / (n_steps * dt)
    dx_d = np.tile(velocity, (n_steps + 1, 1))
    return DesiredPath(x_d=x_d, dx_d=dx_d, dt=dt)


# --- Time scalings, geodesics, circles, user samples -------------------------------------------------

#: Names of the time scalings s(t) ∈ [0, 1] of :func:`time_scaling`.
SCALINGS = ("constant", "quintic")


class GroupOps(Protocol):
    """What a path needs of a task space: x_d ⊖ x and x ⊕ v (every :class:`~clik_pin.tasks.Task` has both)."""

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """x_d ⊖ x, shape (dim,)."""
        ...

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """X ⊕ v, shape (value_size,)."""
        ...


class _VectorOps:
    """ℝᵐ: x_d ⊖ x = x_d − x, x ⊕ v = x + v."""

    @staticmethod
    def error(x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(x_d, dtype=float) - x

    @staticmethod
    def integrate(x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(x, dtype=float) + v


class _PoseOps:
    """SE(3) poses as (position, quaternion), body-frame twists: a pose task's ⊖ and ⊕, by the compiled core."""

    value_size = 7

    def __init__(self) -> None:
        from clik_pin.compiled import core

        # a pose kind's ⊖ and ⊕ read no model: any frame index and tangent size do
        self._pose = core.Task(core.PoseTask(0), [], 1)

    def error(self, x_d: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self._pose.error(np.asarray(x_d, dtype=float), np.asarray(x, dtype=float)))

    def integrate(self, x: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self._pose.integrate(np.asarray(x, dtype=float), np.asarray(v, dtype=float)))


def _core_ops(ops: Any) -> Any:
    """A task's ⊖ and ⊕ as its run computes them (its ``_core.Task``, :mod:`clik_pin.core_task`); other ops as given."""
    from clik_pin.tasks import Task

    if not isinstance(ops, Task):
        return ops
    from clik_pin.core_task import core_task

    return core_task(ops)


def time_scaling(kind: str, n_steps: int, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A time scaling s(t) from 0 to 1 over T = N·T_s and its rate ṡ.

    * ``"constant"``: s = t/T, ṡ = 1/T (constant speed; starts and ends with a velocity jump).
    * ``"quintic"``: s = 10τ³ − 15τ⁴ + 6τ⁵ with τ = t/T, the rest-to-rest polynomial with
      ṡ = s̈ = 0 at both ends, ṡ = 30τ²(1 − τ)²/T.

    Args:
        kind: One of :data:`SCALINGS`.
        n_steps: N ≥ 1.
        dt: T_s > 0 [s].

    Returns:
        ``(s, s_dot)``, each of shape (N+1,); ``s_dot`` in [1/s].

    Raises:
        UnknownName: For an unknown ``kind``.
    """
    n_steps = positive_int(n_steps, "n_steps (N)")
    dt = positive(dt, "dt", " [s]")
    tau = np.arange(n_steps + 1) / n_steps
    duration = n_steps * dt
    if kind == "constant":
        return tau, np.full(n_steps + 1, 1.0 / duration)
    if kind == "quintic":
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        return s, 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
    raise UnknownName("time scaling", kind, SCALINGS)


def geodesic(
    start: npt.ArrayLike,
    target: npt.ArrayLike,
    n_steps: int,
    dt: float,
    *,
    ops: GroupOps | None = None,
    scaling: str = "quintic",
) -> DesiredPath:
    """The geodesic x_d(t) = start ⊕ s(t)·ξ with ξ = target ⊖ start, and Δx_d = ṡ(t)·ξ.

    On a vector space this is the straight line; on SE(3) (``ops`` a pose task or
    :func:`pose_path`) it is x_d = M₀·Exp(s·log6(M₀⁻¹M₁)), whose body twist is exactly ṡ·ξ
    (one-parameter subgroup), so Δx_d is consistent with x_d in the pose task's convention.

    Args:
        start: x_d[0], shape (value_size,); with a pose or orientation task (or no ``ops``
            and a ``pin.SE3``), also ``pin.SE3``, ``pin.Quaternion`` or a matrix
            (:mod:`clik_pin.poses`).
        target: x_d[N], same forms.
        n_steps: N ≥ 1.
        dt: T_s > 0 [s].
        ops: The task (or any object with ``error`` and ``integrate``); ℝᵐ by default. For a
            :class:`~clik_pin.tasks.MaskedTask` the path is the inner task's geodesic (so it
            ends at ``target`` exactly) and Δx_d keeps the selected axes of its velocity.
        scaling: A time scaling of :func:`time_scaling`.

    Returns:
        The path; ``dx_d`` has the task's ``dim`` columns.
    """
    from clik_pin.tasks.masked import MaskedTask
    from clik_pin.tasks.stack import TaskStack

    if isinstance(ops, TaskStack):
        # each task of a stack along its own geodesic (a masked one as above), side by side
        start = as_vector(start, "start", ops.value_size)
        target = as_vector(target, "target", ops.value_size)
        parts = [geodesic(start[m.values], target[m.values], n_steps, dt, ops=m.task, scaling=scaling)
                 for m in ops.members]
        return DesiredPath(x_d=np.hstack([part.x_d for part in parts]), dx_d=np.hstack([part.dx_d for part in parts]),
                           dt=dt)
    if isinstance(ops, MaskedTask):
        # The path of a masked task is the inner task's geodesic, to the requested target; the masked
        # task tracks the selected axes of its velocity. Integrating the masked twist (zeros on the
        # free axes) instead would end elsewhere: on SE(3) the axes of log6 couple through Exp.
        whole = geodesic(start, target, n_steps, dt, ops=ops.task, scaling=scaling)
        return DesiredPath(x_d=whole.x_d, dx_d=whole.dx_d[:, ops.indices], dt=dt)
    if ops is None and (_is_pose(start) or _is_pose(target)):
        ops = _PoseOps()
    ops = _core_ops(ops) if ops is not None else _VectorOps()
    start = _as_value(start, ops, "start")
    target = as_vector(_as_value(target, ops, "target"), "target", start.shape[0])
    s, s_dot = time_scaling(scaling, n_steps, dt)
    xi = np.asarray(ops.error(target, start), dtype=float)
    x_d = np.array([ops.integrate(start, value * xi) for value in s])
    x_d[-1] = target if np.allclose(ops.error(target, x_d[-1]), 0.0, atol=1e-12) else x_d[-1]
    return DesiredPath(x_d=x_d, dx_d=s_dot[:, None] * xi, dt=dt)


def pose_path(
    start: npt.ArrayLike | pin.SE3,
    target: npt.ArrayLike | pin.SE3,
    n_steps: int,
    dt: float,
    *,
    scaling: str = "quintic",
) -> DesiredPath:
    """Pose-to-pose geodesic on SE(3) for :class:`~clik_pin.tasks.PoseTask` (via exp/log).

    Args:
        start: Start pose: ``pin.SE3``, a 4×4 matrix, a (position, rotation) pair or
            (x, y, z, qx, qy, qz, qw).
        target: Target pose, same forms.
        n_steps: N ≥ 1.
        dt: T_s > 0 [s].
        scaling: ``"quintic"`` (rest to rest, default) or ``"constant"``.

    Returns:
        x_d of shape (N+1, 7) and Δx_d (body twists) of shape (N+1, 6).
    """
    return geodesic(start, target, n_steps, dt, ops=_PoseOps(), scaling=scaling)


def circle(
    center: npt.ArrayLike,
    radius: float,
    n_steps: int,
    dt: float,
    *,
    normal: npt.ArrayLike = (0.0, 0.0, 1.0),
    start_angle: float = 0.0,
    turns: float = 1.0,
    scaling: str = "constant",
) -> DesiredPath:
    """A circle (or arc) of positions: x_d = c + r(cos φ·u + sin φ·w), φ = φ₀ + 2π·turns·s(t).

    Args:
        center: c, shape (3,) [m] (or (2,) for a planar-position task; ``normal`` is then ignored).
        radius: r > 0 [m].
        n_steps: N ≥ 1.
        dt: T_s > 0 [s].
        normal: Normal of the circle's plane, shape (3,); u, w complete it to a right-handed
            frame (u is the world axis most orthogonal to the normal, projected).
        start_angle: φ₀ [rad].
        turns: Number of turns (fractions give arcs; negative turns reverse the direction).
        scaling: ``"constant"`` (default) or ``"quintic"`` (starts and ends at rest).

    Returns:
        x_d of shape (N+1, len(center)) and its exact velocity Δx_d [m/s].
    """
    center = as_vector(center, "center")
    radius = positive(radius, "radius", " [m]")
    if center.shape[0] == 2:
        u, w = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    elif center.shape[0] == 3:
        n = as_vector(normal, "normal", 3)
        norm = float(np.linalg.norm(n))
        if norm == 0.0:
            raise InvalidArgument("the circle's normal must be a non-zero vector")
        n = n / norm
        u = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = u - (u @ n) * n
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
    else:
        raise InvalidArgument(f"a circle's center must have 2 or 3 coordinates, got {center.shape[0]}")
    s, s_dot = time_scaling(scaling, n_steps, dt)
    phi = start_angle + 2.0 * np.pi * turns * s
    phi_dot = 2.0 * np.pi * turns * s_dot
    x_d = center + radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w)
    dx_d = radius * phi_dot[:, None] * (-np.sin(phi)[:, None] * u + np.cos(phi)[:, None] * w)
    return DesiredPath(x_d=x_d, dx_d=dx_d, dt=dt)


def from_samples(
    x_d: npt.ArrayLike,
    dt: float,
    dx_d: npt.ArrayLike | None = None,
    *,
    ops: GroupOps | None = None,
) -> DesiredPath:
    """A path from the caller's samples x_d[k] (and optionally Δx_d[k]).

    Without ``dx_d`` the velocities are second-order finite differences on the task space,
    taken in the chart at each sample: ((x_d[k+1] ⊖ x_d[k]) − (x_d[k−1] ⊖ x_d[k])) / 2T_s
    inside, one-sided three-point formulas at the ends; so they are consistent with x_d.

    Args:
        x_d: Samples, shape (N+1, value_size), or a sequence of ``pin.SE3`` (poses) or
            rotations (with an orientation task as ``ops``).
        dt: T_s > 0 [s].
        dx_d: Velocities, shape (N+1, dim); computed when omitted.
        ops: The task (for x_d on a Lie group, e.g. poses); ℝᵐ by default.

    Raises:
        InvalidArgument: If the arrays are not 2-D, have fewer than 2 rows, or have different
            numbers of rows.
    """
    size = getattr(ops, "value_size", None)
    if size is None and isinstance(x_d, (list, tuple)) and x_d and _is_pose(x_d[0]):
        size, ops = 7, ops if ops is not None else _PoseOps()
    samples = as_matrix(task_values(x_d, size, "x_d") if size in (4, 7) else x_d, "x_d")
    dt = positive(dt, "dt", " [s]")
    if samples.shape[0] < 2:
        raise InvalidArgument(f"x_d needs at least 2 samples (rows), got {samples.shape[0]}")
    if dx_d is not None:
        velocities = as_matrix(dx_d, "dx_d")
        if velocities.shape[0] != samples.shape[0]:
            raise InvalidArgument(
                f"x_d has {samples.shape[0]} samples but dx_d has {velocities.shape[0]}; give one velocity per sample"
            )
        return DesiredPath(x_d=samples, dx_d=velocities, dt=dt)
    ops = _core_ops(ops) if ops is not None else _VectorOps()
    last = samples.shape[0] - 1

    def chart(k: int, j: int) -> NDArray[np.float64]:
        return np.asarray(ops.error(samples[j], samples[k]), dtype=float)  # x[j] ⊖ x[k]

    if last == 1:
        velocity = chart(0, 1) / dt
        return DesiredPath(x_d=samples, dx_d=np.array([velocity, velocity]), dt=dt)
    rows = [(4.0 * chart(0, 1) - chart(0, 2)) / (2.0 * dt)]  # second-order one-sided, in the chart at x[0]
    rows += [(chart(k, k + 1) - chart(k, k - 1)) / (2.0 * dt) for k in range(1, last)]
    rows.append((chart(last, last - 2) - 4.0 * chart(last, last - 1)) / (2.0 * dt))
    return DesiredPath(x_d=samples, dx_d=np.array(rows), dt=dt)


def offset_target(
    kind: str,
    start: npt.ArrayLike,
    offset: npt.ArrayLike = (0.0, 0.0, 0.0),
    rotate_deg: npt.ArrayLike = (0.0, 0.0, 0.0),
) -> NDArray[np.float64]:
    """The task value reached by moving ``start`` by a world offset and a world rotation.

    The rotation is R_off = R_z(rz)·R_y(ry)·R_x(rx) (roll-pitch-yaw about fixed world axes,
    ``pin.rpy.rpyToMatrix``) applied about the frame origin: R_target = R_off·R_start. The task
    class does the arithmetic (:meth:`clik_pin.tasks.Task.offset_value`).

    Args:
        kind: A registered task kind (:data:`clik_pin.tasks.TASKS`): ``position``,
            ``orientation``, ``pose``, ``planar-position``, ``planar-pose``, ... (a masked task
            uses its inner kind).
        start: Start value, shape (value_size,) (a pose or rotation also as ``pin.SE3``,
            ``pin.Quaternion`` or a matrix, see :mod:`clik_pin.poses`).
        offset: World translation (dx, dy, dz) [m]; planar tasks use (dx, dy).
        rotate_deg: (rx, ry, rz) [deg]; planar-pose uses rz only.

    Raises:
        InvalidArgument: For a task kind without a frame (e.g. a user task), or a start of
            the wrong shape.
    """
    cls = _frame_task_class(kind, "a target offset", "; build the path with from_samples")
    start = as_vector(task_value(start, cls.value_size, "start"), "start", cls.value_size)
    offset = as_vector(offset, "offset", 3)
    rpy = np.deg2rad(as_vector(rotate_deg, "rotate_deg", 3))
    return np.asarray(cls.offset_value(start, offset, rpy), dtype=float)


def pose_target(kind: str, pose: npt.ArrayLike) -> NDArray[np.float64]:
    """The task value of a world pose (x, y, z [m], rx, ry, rz [deg], roll-pitch-yaw).

    The task class reads the parts it holds (:meth:`clik_pin.tasks.Task.pose_value`).

    Args:
        kind: The task kind (as in :func:`offset_target`).
        pose: Shape (6,).

    Raises:
        InvalidArgument: For a task kind without a frame.
    """
    cls = _frame_task_class(kind, "a target pose", "")
    pose = as_vector(pose, "target pose", 6)
    return np.asarray(cls.pose_value(pose[:3], np.deg2rad(pose[3:])), dtype=float)


def _frame_task_class(kind: str, what: str, hint: str) -> type[Task]:
    """The registered class of ``kind``, or an error that ``what`` needs a frame task."""
    from clik_pin.tasks import TASKS

    if kind not in TASKS:
        raise InvalidArgument(f"{what} needs a frame task, not a {kind!r} task{hint}")
    return TASKS[kind]


def _is_pose(value: Any) -> bool:
    """Whether ``value`` is a pose in a Pinocchio form (``pin.SE3`` or a 4×4 matrix)."""
    return isinstance(value, pin.SE3) or np.shape(value) == (4, 4)


def _as_value(value: Any, ops: object, name: str) -> NDArray[np.float64]:
    """A task value as an array: Pinocchio types converted for a pose/orientation ``ops``."""
    size = getattr(ops, "value_size", None)
    if size in (4, 7) or isinstance(value, (pin.SE3, pin.Quaternion)):
        return task_value(value, 7 if size is None else int(size), name)
    return as_vector(value, name)
