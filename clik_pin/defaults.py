"""The one set of defaults of :func:`clik_pin.run`, :class:`clik_pin.ClikController` and ``clik-pin run``.

Chosen for real arms (the paper's scenarios set their own, see ``clik_pin.paper``):

- :data:`TASK` ``"pose"``: a hand is placed in position *and* orientation; a run given a path of
  another kind (3-wide positions, 4-wide quaternions) takes the task that path is for: the first
  registered task kind of that value width (:func:`task_kind_for`, :func:`clik_pin.tasks.kind_of`);
- :data:`METHOD` ``"it"``: the implicit trapezoid, second order (the paper's best method);
- :data:`ALPHA` 5 [1/s]: at T_s = 0.01 s, α·T_s = 0.05, far inside every method's stability bound,
  and an initial error decays by e in 0.2 s;
- :data:`ITERATIONS` ``"tol:1e-10,cap:50"``: the implicit step iterates until its alteration is
  below 1e-10 rad (4.8 iterations a step on a Panda pose path at α·T_s = 0.05) instead of the paper's fixed
  M = ⌊5(1+α)⌋ = 30 (eq. 52), which costs five times as much for the same result;
- :data:`DT` 0.01 [s] for a controller (a run takes the path's);
- limits on (``limits=None``: saturated, SNS, wherever the model has finite position limits);
- the start posture (:func:`start_posture`): the arm's tested home when the arm is known (by name, or
  by the SHA-256 of its URDF file when loaded by path), else the robot's SRDF reference posture
  (example-robot-data's designated one, e.g. talos ``half_sitting``, z1 ``arm_up``), else
  ``pin.neutral``; a near-singular start is warned about (:mod:`clik_pin.status`), and
  :meth:`StartPosture.hint` says how to choose another (``--posture NAME``, ``--q0``).
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.arms import ARMS, home_configuration
from clik_pin.exceptions import UnknownName
from clik_pin.robot import Robot, bundled_urdf_path
from clik_pin.tasks import kind_of

TASK = "pose"
METHOD = "it"
ALPHA = 5.0  # [1/s]
ITERATIONS = "tol:1e-10,cap:50"
DT = 0.01  # [s]
#: Steps of the path a run builds to a target it is given instead of a path (3 s at DT).
TARGET_STEPS = 300


@functools.cache
def _known_urdf_sha256(name: str) -> str | None:
    """SHA-256 of the URDF file a known arm is loaded from (without building its model), or ``None``."""
    try:
        if name == "elbow3r":
            path = bundled_urdf_path()
        else:
            from example_robot_data.robots_loader import ROBOTS, getModelPath

            loader = ROBOTS[name]
            relative = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
            path = Path(getModelPath(relative)) / relative
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except Exception:  # noqa: BLE001 - an arm whose file cannot be found is simply not recognised
        return None


def known_arm(robot: Robot) -> str | None:
    """The name in :data:`clik_pin.arms.ARMS` of ``robot``, or ``None``.

    By its name when loaded by name, by the SHA-256 of its URDF when loaded from a file (so the
    same file gives the same arm whatever it is called).
    """
    if robot.source == robot.name and robot.name in ARMS:
        return robot.name
    if robot.urdf_sha256 is not None:
        for name in ARMS:
            if _known_urdf_sha256(name) == robot.urdf_sha256:
                return name
    return None


#: The name of a known arm's tested home posture (:data:`clik_pin.arms.ARMS`) among its postures.
HOME = "home"
#: The name of ``pin.neutral`` among a robot's postures.
NEUTRAL = "neutral"
#: SRDF posture names taken as the start, in this order, when the robot's package designates none.
POSTURE_PREFERENCE = ("home", "ready", "default", "half_sitting", "standing", "arm_up")


@dataclass(frozen=True)
class StartPosture:
    """The start posture θ[0] a run takes when none is given, and where it comes from.

    Attributes:
        name: Its name among :func:`named_postures` (``"home"``, an SRDF name, ``"neutral"``).
        q: θ[0], shape (nq,).
        origin: ``"home"`` (a known arm's tested home, :mod:`clik_pin.arms`), ``"srdf"`` (a reference
            posture of the robot's SRDF) or ``"neutral"`` (``pin.neutral``: no posture known).
        available: The names :func:`named_postures` offers for this robot, in order.
        srdf: The SRDF file's name for an SRDF posture, else ``""``.
    """

    name: str
    q: NDArray[np.float64]
    origin: str
    available: tuple[str, ...]
    srdf: str = ""

    def describe(self) -> str:
        """One line for the result and the CLI, e.g. ``"SRDF posture 'half_sitting' (talos.srdf)"``."""
        if self.origin == "srdf":
            return f"SRDF posture {self.name!r} ({self.srdf})"
        if self.origin == "home":
            return f"{self.name!r}, clik_pin's tested home of this arm"
        alone = len(self.available) == 1
        return f"{self.name!r} (pin.neutral{': the robot has no reference posture' if alone else ''})"

    def hint(self, nq: int) -> str:
        """How to choose another start: ``--posture`` with the names there are, or ``--q0`` with ``nq`` values."""
        others = [name for name in self.available if name != self.name]
        if others:
            return f"choose another start with --posture NAME ({', '.join(others)}) or --q0 with {nq} values"
        return f"the robot has no reference posture (no SRDF group_state); choose a start with --q0 and {nq} values"


def _wrapped_into_limits(model: pin.Model, q: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """``q`` with each revolute angle moved by whole turns into its position limits, or ``None``.

    SRDF postures are written without regard to the URDF limits (example-robot-data's kinova
    ``arm_up`` has -π/2 for a joint limited to [0.33, 5.95]); the same angle plus 2π is inside.
    Only scalar joints (revolute, prismatic) are checked: they alone have position limits in a run
    (:mod:`clik_pin.limits`). ``None`` when a value is outside its limits and no whole turn mends it.
    """
    q = np.array(q, dtype=float)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for joint in model.joints[1:]:
        i = joint.idx_q
        if joint.nq != 1 or joint.nv != 1 or not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            continue
        if lower[i] <= q[i] <= upper[i]:
            continue
        turned = q[i] + 2 * np.pi * np.ceil((lower[i] - q[i]) / (2 * np.pi))
        if not joint.shortname().startswith("JointModelR") or turned > upper[i]:  # RX, RY, RZ, RevoluteUnaligned
            return None
        q[i] = turned
    return q


def reference_postures(robot: Robot) -> dict[str, NDArray[np.float64]]:
    """The robot's SRDF reference postures (``model.referenceConfigurations``), normalised and inside its limits.

    example-robot-data's loaders read the SRDF into the model (pinocchio matches the SRDF's joints
    to the model's by name, so a sub-model such as ``talos_arm`` gets its joints' values of
    ``half_sitting``); a URDF loaded by path gets the SRDF beside it (:func:`clik_pin.robot.load_robot`).
    A posture that no whole turn brings inside the position limits is left out.
    """
    model = robot.model
    out: dict[str, NDArray[np.float64]] = {}
    for entry in model.referenceConfigurations:
        name = entry if isinstance(entry, str) else entry.key()
        q = np.array(model.referenceConfigurations[name], dtype=float)
        if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
            continue
        inside = _wrapped_into_limits(model, np.array(pin.normalize(model, q)))
        if inside is not None:
            out[str(name)] = inside
    return out


def named_postures(robot: Robot) -> dict[str, tuple[NDArray[np.float64], str]]:
    """Every named start posture of ``robot``: the known arm's ``"home"``, the SRDF's, and ``"neutral"``.

    An SRDF posture is never renamed; ``pin.neutral`` is ``"neutral"`` unless the SRDF has a posture of
    that name (baxter's), then ``"pin.neutral"``. A known arm's tested home takes the name ``"home"``
    before an SRDF ``home`` (xarm7's is all zeros, with the wrist singular).

    Returns:
        Name to (θ, shape (nq,), origin ``"home"``, ``"srdf"`` or ``"neutral"``), in the order
        :func:`start_posture` prefers them.
    """
    out: dict[str, tuple[NDArray[np.float64], str]] = {}
    arm = known_arm(robot)
    if arm is not None:
        out[HOME] = (home_configuration(robot.model, arm), "home")
    srdf = reference_postures(robot)
    first = [robot.srdf_posture] if robot.srdf_posture else []
    for name in [*first, *POSTURE_PREFERENCE, *sorted(srdf)]:
        if name in srdf and name not in out:
            out[name] = (srdf[name], "srdf")
    out[NEUTRAL if NEUTRAL not in out else f"pin.{NEUTRAL}"] = (np.array(pin.neutral(robot.model)), "neutral")
    return out


def start_posture(robot: Robot, name: str | None = None) -> StartPosture:
    """θ[0] when none is given, and where it comes from.

    Without ``name``: a known arm's tested home (:mod:`clik_pin.arms`), else the SRDF posture the
    robot's package designates (example-robot-data's ``ref_posture``), else the first SRDF posture of
    :data:`POSTURE_PREFERENCE`, else any SRDF posture, else ``pin.neutral`` (often singular: an arm
    stretched or hanging straight; :meth:`StartPosture.hint` says how to choose one).

    Args:
        robot: The robot.
        name: A posture name among :func:`named_postures` (``--posture``).

    Raises:
        UnknownName: ``name`` is not one of the robot's postures (the message lists them).
    """
    postures = named_postures(robot)
    available = tuple(postures)
    if name is None:
        name = available[0]
    elif name not in postures:
        raise UnknownName("posture", name, list(available), f"the start postures of {robot.name}")
    q, origin = postures[name]
    srdf = robot.srdf_path.name if origin == "srdf" and robot.srdf_path is not None else ""
    return StartPosture(name, np.array(q), origin, available, srdf)


def start_configuration(robot: Robot, posture: str | None = None) -> NDArray[np.float64]:
    """θ[0] when none is given (a copy): :func:`start_posture` of ``robot``."""
    return start_posture(robot, posture).q


def default_frame_of(robot: Robot) -> str | None:
    """The end-effector frame of a known arm, or ``None``."""
    name = known_arm(robot)
    return ARMS[name].frame if name is not None else None


def task_kind_for(value_width: int | None) -> str:
    """The default task kind for a path whose values have ``value_width`` columns (``None``: no path).

    The first registered kind of that value width (:func:`clik_pin.tasks.kind_of`: 7 pose,
    4 orientation, 3 position, 2 planar-position), else :data:`TASK`.
    """
    kind = kind_of(value_width) if value_width is not None else None
    return kind if kind is not None else TASK
