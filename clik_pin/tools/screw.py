r"""Build a URDF from a product-of-exponentials (PoE) description of a serial arm.

A serial arm in PoE form (Lynch & Park, *Modern Robotics*, Sec. 4.1) is given by
one screw axis per joint, expressed in the world (space) frame at the home
configuration θ = 0, and by the home pose M of the end effector:

.. math::

    T(\theta) = e^{[S_1]\theta_1} e^{[S_2]\theta_2} \cdots e^{[S_n]\theta_n} M,
    \qquad S_i = (\omega_i, -\omega_i \times q_i) \text{ (revolute)},
    \quad S_i = (0, \omega_i) \text{ (prismatic)}.

Construction used by :func:`build_urdf`. At home every link frame is aligned
with the world frame and placed at its joint's axis point ``q_i``:

- joint ``i`` has origin ``xyz = q_i - q_{i-1}`` (``q_0`` = world origin),
  ``rpy = 0`` and ``axis = ω_i``;
- a fixed joint puts the link ``ee_frame`` at ``M`` relative to ``q_n``.

Since ``e^{[S_i]θ} = Trans(q_i) Rot(ω_i, θ) Trans(-q_i)``, the URDF chain
``Trans(q_1) Rot_1 Trans(q_2 - q_1) Rot_2 ... Trans(-q_n) M`` telescopes to
the PoE product above, so the URDF reproduces it exactly (up to rounding of
the order of 1e-16).

Visuals (spheres at the joints, cylinders along the segments, a small sphere
at the end effector) carry no mass and do not change the kinematics. Links get
no ``<inertial>``: the URDF is meant for kinematics.

Example::

    from clik_pin.tools.screw import elbow3r_arm, write_urdf

    write_urdf(elbow3r_arm(), "urdf/elbow3r.urdf", name="elbow3r")
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt
import yourdfpy
from lxml import etree

from clik_pin.exceptions import InvalidArgument
from clik_pin.files import write_text
from clik_pin.validation import as_vector, finite

JointKind = Literal["revolute", "prismatic", "continuous"]

JOINT_KINDS: tuple[str, ...] = ("revolute", "prismatic", "continuous")
UNIT_TOL = 1e-9  # [-] tolerance on |ω| = 1 and on R^T R = I, det R = 1
DEFAULT_REVOLUTE_LIMIT = math.pi  # [rad] default |θ| bound of revolute joints
DEFAULT_PRISMATIC_LIMIT = 1.0  # [m] default |θ| bound of prismatic joints
DEFAULT_VELOCITY = 3.0  # [rad/s] or [m/s]
DEFAULT_EFFORT = 100.0  # [N m] or [N]
DEFAULT_LINK_RADIUS = 0.04  # [m] radius of the visual cylinders
MIN_SEGMENT = 1e-9  # [m] segments shorter than this get no cylinder

ARM_COLOR = (0.6, 0.6, 0.62, 1.0)  # grey links, RGBA in [0, 1]
JOINT_COLOR = (1.0, 0.5, 0.05, 1.0)  # orange joints
EE_COLOR = (0.1, 0.4, 0.9, 1.0)  # blue end effector


def _vector3(value: npt.ArrayLike, what: str) -> tuple[float, float, float]:
    """``value`` as a finite 3-tuple of floats (:func:`clik_pin.validation.as_vector`), without -0.0."""
    array = as_vector(value, what, 3) + 0.0  # "+ 0.0" turns -0.0 into 0.0 so the URDF has no "-0.0"
    return (float(array[0]), float(array[1]), float(array[2]))


def _check_name(value: object, what: str) -> str:
    """Check that ``value`` is a usable URDF name.

    Args:
        value: Candidate name.
        what: Description of the name used in error messages.

    Returns:
        The name.

    Raises:
        InvalidArgument: If ``value`` is not a non-empty string without whitespace.
    """
    if not isinstance(value, str) or not value or any(c.isspace() for c in value):
        raise InvalidArgument(
            f"{what} must be a non-empty string without whitespace, got {value!r}"
        )
    return value


@dataclass(frozen=True)
class ScrewJoint:
    """One joint of a PoE arm, described in the world frame at home (θ = 0).

    Array-like inputs are validated and stored as tuples of floats, so
    instances are immutable and hashable.

    Attributes:
        name: Joint name, used as the URDF joint name.
        axis: ω, unit direction of the joint axis in the world frame at home,
            shape (3,), [-]. For a prismatic joint it is the sliding direction.
        point: q, a point on the joint axis in the world frame at home,
            shape (3,), [m]. The child link frame is placed there.
        kind: "revolute", "prismatic" or "continuous".
        lower: Lower position limit, [rad] or [m]. Defaults to -π for revolute
            and -1 m for prismatic joints; must stay ``None`` for continuous ones.
        upper: Upper position limit, [rad] or [m]. Defaults to +π / +1 m.
        velocity: Velocity limit, [rad/s] or [m/s], > 0.
        effort: Effort limit, [N m] or [N], > 0.

    Raises:
        InvalidArgument: On an empty or non-string name, an axis or point that
            is not a finite 3-vector, a zero or non-unit axis, an unknown kind,
            non-finite limits, ``lower >= upper``, limits on a continuous joint,
            or a non-positive velocity or effort.
    """

    name: str
    axis: npt.ArrayLike
    point: npt.ArrayLike = (0.0, 0.0, 0.0)
    kind: JointKind = "revolute"
    lower: float | None = None
    upper: float | None = None
    velocity: float = DEFAULT_VELOCITY
    effort: float = DEFAULT_EFFORT

    def __post_init__(self) -> None:
        """Validate and normalise the fields (see the class docstring)."""
        name = _check_name(self.name, "joint name")
        what = f"joint {name!r}"
        axis = _vector3(self.axis, f"{what} axis")
        norm = math.sqrt(sum(c * c for c in axis))
        if norm == 0.0:
            raise InvalidArgument(
                f"{what} axis must be a nonzero 3-vector, got {list(axis)}"
            )
        if abs(norm - 1.0) > UNIT_TOL:
            raise InvalidArgument(
                f"{what} axis must be a unit vector, got norm {norm:.6g}; "
                "divide it by its norm"
            )
        point = _vector3(self.point, f"{what} point")
        if self.kind not in JOINT_KINDS:
            raise InvalidArgument(
                f"{what} kind must be one of {list(JOINT_KINDS)}, got {self.kind!r}"
            )
        if self.kind == "continuous":
            if self.lower is not None or self.upper is not None:
                raise InvalidArgument(
                    f"{what} is continuous and takes no lower/upper limits; "
                    "use kind='revolute' for a bounded joint"
                )
            lower = upper = None
        else:
            default = (
                DEFAULT_REVOLUTE_LIMIT
                if self.kind == "revolute"
                else DEFAULT_PRISMATIC_LIMIT
            )
            lower = -default if self.lower is None else self.lower
            upper = default if self.upper is None else self.upper
            lower = finite(lower, f"{what} lower limit")
            upper = finite(upper, f"{what} upper limit")
            if not lower < upper:
                raise InvalidArgument(
                    f"{what} limits must satisfy lower < upper, "
                    f"got lower={lower}, upper={upper}"
                )
        velocity = finite(self.velocity, f"{what} velocity limit")
        effort = finite(self.effort, f"{what} effort limit")
        if velocity <= 0.0:
            raise InvalidArgument(f"{what} velocity limit must be > 0, got {velocity}")
        if effort <= 0.0:
            raise InvalidArgument(f"{what} effort limit must be > 0, got {effort}")
        for attr, value in (
            ("axis", axis),
            ("point", point),
            ("lower", lower),
            ("upper", upper),
            ("velocity", velocity),
            ("effort", effort),
        ):
            object.__setattr__(self, attr, value)

    @property
    def screw_axis(self) -> np.ndarray:
        """Space-frame screw axis S = (ω, v), shape (6,), [-] and [m].

        ``v = -ω × q`` for revolute and continuous joints, and ``S = (0, ω)``
        for prismatic joints (angular part first, as in Modern Robotics).
        """
        omega = np.array(self.axis)
        if self.kind == "prismatic":
            return np.concatenate([np.zeros(3), omega])
        return np.concatenate([omega, -np.cross(omega, np.array(self.point))])


def _home_pose(value: npt.ArrayLike) -> tuple[tuple[float, ...], ...]:
    """Validate the home end-effector pose and return it as a 4x4 tuple.

    Args:
        value: Position, shape (3,), [m], or homogeneous pose, shape (4, 4).

    Returns:
        The 4x4 homogeneous transform as nested tuples.

    Raises:
        InvalidArgument: On a wrong shape, non-finite entries, a bottom row other
            than (0, 0, 0, 1) or a rotation block that is not in SO(3).
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(
            f"home_ee must be a numeric 3-vector or 4x4 matrix, got {value!r}"
        ) from None
    if array.shape == (3,):
        pose = np.eye(4)
        pose[:3, 3] = array
    elif array.shape == (4, 4):
        pose = array.copy()
    else:
        raise InvalidArgument(
            f"home_ee must have shape (3,) or (4, 4), got shape {array.shape}"
        )
    if not np.all(np.isfinite(pose)):
        raise InvalidArgument(f"home_ee must be finite, got {array.tolist()}")
    if not np.array_equal(pose[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidArgument(
            f"home_ee bottom row must be [0, 0, 0, 1], got {pose[3].tolist()}"
        )
    rotation = pose[:3, :3]
    orthogonality = np.max(np.abs(rotation.T @ rotation - np.eye(3)))
    if orthogonality > UNIT_TOL or np.linalg.det(rotation) < 0.0:
        raise InvalidArgument(
            "home_ee rotation block must be a rotation matrix (R^T R = I, "
            f"det R = +1), got R^T R - I up to {orthogonality:.3g} and "
            f"det R = {np.linalg.det(rotation):.6g}"
        )
    pose = pose + 0.0  # no -0.0 in the written URDF
    return tuple(tuple(float(x) for x in row) for row in pose)


def _link_names(n_joints: int) -> tuple[str, ...]:
    """Names ``link1`` ... ``link<n>`` of the moving links, base to tip."""
    return tuple(f"link{i}" for i in range(1, n_joints + 1))


@dataclass(frozen=True)
class ScrewArm:
    """A serial arm in product-of-exponentials form.

    Attributes:
        joints: The joints from base to tip, at least one.
        home_ee: M, home pose of the end effector in the world frame: a position,
            shape (3,), [m] (orientation = world), or a homogeneous transform,
            shape (4, 4). Stored as a 4x4 tuple; see :attr:`home_pose`.
        ee_frame: Name of the end-effector link (a Pinocchio frame).
        base_link: Name of the root link, fixed to the world.
        link_radius: Radius of the visual cylinders, [m], > 0. Joint spheres
            have 1.5 times this radius, the end-effector sphere 0.75 times.

    Raises:
        InvalidArgument: If there are no joints, an item of ``joints`` is not a
            :class:`ScrewJoint`, a name is invalid or used twice (joint names,
            ``base_link``, ``ee_frame`` and the generated ``link<i>`` names share
            one namespace), ``home_ee`` is invalid, or ``link_radius`` is not a
            positive finite number.
    """

    joints: tuple[ScrewJoint, ...]
    home_ee: npt.ArrayLike
    ee_frame: str = "ee"
    base_link: str = "base_link"
    link_radius: float = DEFAULT_LINK_RADIUS

    def __post_init__(self) -> None:
        """Validate and normalise the fields (see the class docstring)."""
        if isinstance(self.joints, ScrewJoint) or not isinstance(
            self.joints, Sequence
        ):
            raise InvalidArgument(
                "joints must be a sequence of ScrewJoint, "
                f"got {type(self.joints).__name__}"
            )
        joints = tuple(self.joints)
        if not joints:
            raise InvalidArgument(
                "arm must have at least one joint, got 0; "
                "pass joints=(ScrewJoint(...), ...)"
            )
        for index, joint in enumerate(joints):
            if not isinstance(joint, ScrewJoint):
                raise InvalidArgument(
                    f"joints[{index}] must be a ScrewJoint, got {type(joint).__name__}"
                )
        ee_frame = _check_name(self.ee_frame, "ee_frame")
        base_link = _check_name(self.base_link, "base_link")
        link_names = _link_names(len(joints))
        seen: dict[str, str] = {}
        for name, role in (
            [(base_link, "base_link"), (ee_frame, "ee_frame")]
            + [(j.name, "a joint name") for j in joints]
            + [(n, "a generated link name") for n in link_names]
        ):
            if name in seen:
                raise InvalidArgument(
                    f"duplicate name {name!r}, used as {seen[name]} and as {role}; "
                    "give every joint and frame a unique name"
                )
            seen[name] = role
        radius = finite(self.link_radius, "link_radius")
        if radius <= 0.0:
            raise InvalidArgument(f"link_radius must be > 0 [m], got {radius}")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "home_ee", _home_pose(self.home_ee))
        object.__setattr__(self, "link_radius", radius)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joints)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Names of the moving links, ``link1`` ... ``link<n>``, base to tip."""
        return _link_names(self.n_joints)

    @property
    def home_pose(self) -> np.ndarray:
        """M, home pose of the end effector in the world frame, shape (4, 4)."""
        return np.array(self.home_ee)

    @property
    def screw_axes(self) -> np.ndarray:
        """Space-frame screw axes as columns, shape (6, n), angular part first."""
        return np.column_stack([joint.screw_axis for joint in self.joints])


def _translation(xyz: npt.ArrayLike) -> np.ndarray:
    """Homogeneous translation, shape (4, 4), from ``xyz``, shape (3,), [m]."""
    transform = np.eye(4)
    transform[:3, 3] = xyz
    return transform


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """Rotation matrix, shape (3, 3), taking the z axis onto unit ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    cos_angle = float(np.dot(z, direction))
    if cos_angle < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    axis = np.cross(z, direction)
    skew = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    # Rodrigues for unit vectors: R = I + [k] + [k]^2 / (1 + cos).
    return np.eye(3) + skew + skew @ skew / (1.0 + cos_angle)


def _material(name: str, rgba: tuple[float, ...]) -> yourdfpy.Material:
    """A named material with colour ``rgba``, shape (4,), in [0, 1]."""
    return yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array(rgba)))


def _sphere(name: str, radius: float, material: yourdfpy.Material) -> yourdfpy.Visual:
    """A sphere visual of ``radius`` [m] at the link origin."""
    return yourdfpy.Visual(
        name=name,
        origin=np.eye(4),
        geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=radius)),
        material=material,
    )


def _segment(
    name: str,
    start: np.ndarray,
    end: np.ndarray,
    radius: float,
    material: yourdfpy.Material,
) -> yourdfpy.Visual | None:
    """A cylinder visual from ``start`` to ``end`` (link frame, shape (3,), [m]).

    Returns:
        The visual, or ``None`` for a segment shorter than ``MIN_SEGMENT``.
    """
    delta = end - start
    length = float(np.linalg.norm(delta))
    if length < MIN_SEGMENT:
        return None
    origin = _translation(0.5 * (start + end) + 0.0)
    origin[:3, :3] = _rotation_z_to(delta / length)
    return yourdfpy.Visual(
        name=name,
        origin=origin,
        geometry=yourdfpy.Geometry(
            cylinder=yourdfpy.Cylinder(radius=radius, length=length)
        ),
        material=material,
    )


def _limit(joint: ScrewJoint) -> yourdfpy.Limit:
    """URDF ``<limit>`` of ``joint`` (no position bounds if continuous)."""
    return yourdfpy.Limit(
        effort=joint.effort,
        velocity=joint.velocity,
        lower=joint.lower,
        upper=joint.upper,
    )


def build_urdf(arm: ScrewArm, name: str = "screw_arm") -> yourdfpy.URDF:
    """Build the URDF model of a PoE arm.

    Link ``link<i>`` is the child of joint ``i``; its frame is at ``q_i`` and
    world-aligned at home. See the module docstring for why this is exact.

    Args:
        arm: The arm description.
        name: Robot name written in ``<robot name=...>``.

    Returns:
        The model, without a scene graph (no meshes to load).

    Raises:
        InvalidArgument: If ``arm`` is not a :class:`ScrewArm` or ``name`` is not a
            non-empty string without whitespace.
    """
    if not isinstance(arm, ScrewArm):
        raise InvalidArgument(f"arm must be a ScrewArm, got {type(arm).__name__}")
    _check_name(name, "robot name")
    grey = _material("grey", ARM_COLOR)
    orange = _material("orange", JOINT_COLOR)
    blue = _material("blue", EE_COLOR)
    radius = arm.link_radius
    points = [np.zeros(3)] + [np.array(j.point) for j in arm.joints]
    ee_position = arm.home_pose[:3, 3]

    links = [yourdfpy.Link(name=arm.base_link)]
    base_segment = _segment("base_segment", points[0], points[1], radius, grey)
    links[0].visuals.append(_sphere("base_sphere", 1.5 * radius, grey))
    if base_segment is not None:
        links[0].visuals.append(base_segment)

    joints = []
    parents = [arm.base_link, *arm.link_names]
    for i, joint in enumerate(arm.joints, start=1):
        here = points[i]
        there = points[i + 1] if i < arm.n_joints else ee_position
        joints.append(
            yourdfpy.Joint(
                name=joint.name,
                type=joint.kind,
                parent=parents[i - 1],
                child=parents[i],
                origin=_translation(here - points[i - 1] + 0.0),
                axis=np.array(joint.axis),
                limit=_limit(joint),
            )
        )
        link = yourdfpy.Link(name=parents[i])
        link.visuals.append(_sphere(f"{joint.name}_sphere", 1.5 * radius, orange))
        segment = _segment(
            f"{parents[i]}_segment", np.zeros(3), there - here, radius, grey
        )
        if segment is not None:
            link.visuals.append(segment)
        links.append(link)

    ee_origin = arm.home_pose
    ee_origin[:3, 3] = ee_position - points[-1] + 0.0
    joints.append(
        yourdfpy.Joint(
            name=f"{arm.ee_frame}_fixed_joint",
            type="fixed",
            parent=parents[-1],
            child=arm.ee_frame,
            origin=ee_origin,
        )
    )
    links.append(
        yourdfpy.Link(
            name=arm.ee_frame,
            visuals=[_sphere(f"{arm.ee_frame}_sphere", 0.75 * radius, blue)],
        )
    )
    robot = yourdfpy.Robot(
        name=name, links=links, joints=joints, materials=[grey, orange, blue]
    )
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def urdf_string(arm: ScrewArm, name: str = "screw_arm") -> str:
    """Serialise the URDF of ``arm`` to an XML string.

    Args:
        arm: The arm description.
        name: Robot name.

    Returns:
        Pretty-printed UTF-8 XML with an XML declaration and a "generated"
        comment. The text is deterministic for a given ``arm`` and ``name``.

    Raises:
        InvalidArgument: As :func:`build_urdf`.
    """
    tree = build_urdf(arm, name).write_xml()
    # yourdfpy's writer prints rpy = (0, -0.0, 0) for identity rotations;
    # rewrite every origin with "-0.0" -> "0.0" (the values are unchanged).
    for origin in tree.getroot().iter("origin"):
        for key in ("xyz", "rpy"):
            values = origin.get(key).split()
            origin.set(key, " ".join(repr(float(v) + 0.0) for v in values))
    tree.getroot().insert(
        0, etree.Comment(" Generated by clik_pin.tools.screw.build_urdf; do not edit. ")
    )
    return etree.tostring(
        tree, xml_declaration=True, pretty_print=True, encoding="UTF-8"
    ).decode("utf-8")


def write_urdf(
    arm: ScrewArm, path: str | os.PathLike[str], name: str = "screw_arm"
) -> Path:
    """Write the URDF of ``arm`` to ``path`` atomically.

    The text goes to a temporary file in the target directory, which then
    replaces ``path`` (:func:`clik_pin.files.write_text`), so readers never
    see a partial file. Missing parent directories are created.

    Args:
        arm: The arm description.
        path: Destination file, usually ending in ``.urdf``.
        name: Robot name.

    Returns:
        The destination path.

    Raises:
        InvalidArgument: As :func:`build_urdf`.
        OutputError: If the file cannot be written.
    """
    return write_text(Path(path), urdf_string(arm, name))


def elbow3r_arm(l1: float = 1.0, l2: float = 1.0) -> ScrewArm:
    r"""The elbow manipulator of Drexler's CLIK paper, Section 4, Eqs. (47)-(49).

    .. math::

        \omega_1 = (0, 0, 1),\ \omega_2 = \omega_3 = (1, 0, 0),\quad
        q_1 = q_2 = (0, 0, 0),\ q_3 = (0, 0, l_1),\quad
        p(0) = (0, 0, l_1 + l_2).

    Joints ``joint1``..``joint3`` are revolute with limits ±π; the end-effector
    frame is ``ee`` with world orientation at home.

    Args:
        l1: Length of the second segment, [m], > 0.
        l2: Length of the third segment, [m], > 0.

    Returns:
        The arm description.

    Raises:
        InvalidArgument: If ``l1`` or ``l2`` is not a positive finite number.
    """
    l1 = finite(l1, "l1")
    l2 = finite(l2, "l2")
    if l1 <= 0.0 or l2 <= 0.0:
        raise InvalidArgument(f"segment lengths must be > 0 [m], got l1={l1}, l2={l2}")
    return ScrewArm(
        joints=(
            ScrewJoint("joint1", axis=(0.0, 0.0, 1.0), point=(0.0, 0.0, 0.0)),
            ScrewJoint("joint2", axis=(1.0, 0.0, 0.0), point=(0.0, 0.0, 0.0)),
            ScrewJoint("joint3", axis=(1.0, 0.0, 0.0), point=(0.0, 0.0, l1)),
        ),
        home_ee=(0.0, 0.0, l1 + l2),
        ee_frame="ee",
    )


# UR5 dimensions of the example-robot-data ``ur5_robot.urdf`` (ur_description), [m].
UR5_H1 = 0.089159  # base to shoulder height
UR5_SHOULDER_Y = 0.13585  # shoulder_lift offset along y
UR5_ELBOW_Y = -0.1197  # elbow offset along y
UR5_L1 = 0.425  # upper arm
UR5_L2 = 0.39225  # forearm
UR5_WRIST1_Y = 0.093  # wrist_2 offset along y
UR5_H2 = 0.09465  # wrist_3 offset along -z at home
UR5_W2 = 0.0823  # flange (tool0) offset along y
UR5_W1 = UR5_SHOULDER_Y + UR5_ELBOW_Y + UR5_WRIST1_Y  # 0.10915


def ur5_arm() -> ScrewArm:
    """The UR5 in PoE form (Lynch & Park, *Modern Robotics*, Example 4.5).

    Numbers are those of example-robot-data's ``ur5_robot.urdf``:
    H1 = 0.089159, L1 = 0.425, L2 = 0.39225, W1 = 0.13585 - 0.1197 + 0.093 =
    0.10915, H2 = 0.09465, W2 = 0.0823 [m]. (Modern Robotics rounds them to
    0.089, 0.425, 0.392, 0.109, 0.095, 0.082.)

    Axes ω = (0,0,1), (0,1,0), (0,1,0), (0,1,0), (0,0,-1), (0,1,0), and
    M = [[-1,0,0,L1+L2], [0,0,1,W1+W2], [0,1,0,H1-H2], [0,0,0,1]].
    The axis points are the physical joint origins of the erd URDF (e.g. the
    shoulder point is (0, 0.13585, H1), not Modern Robotics' (0, 0, H1)); they
    lie on the same axes, so the screws are the same and only visuals differ.

    Convention relative to the example-robot-data ``ur5`` model (checked in
    ``tests/test_screw.py``): joint names, joint zeros and joint signs are the
    same (θ_ours = θ_erd, both arms stretched along +x at θ = 0), the world
    frame is erd's ``base_link`` (= its ``world`` frame), and ``tool0`` here
    equals erd's ``tool0`` frame, so T_erd(θ) = T_ours(θ) with identity
    base and tool offsets. Agreement is about 1e-11, not 1e-16, because the
    erd URDF writes π/2 as 1.57079632679.

    Returns:
        The arm description, end-effector frame ``tool0``, joint limits as in
        the erd URDF (±2π, elbow ±π).
    """
    h1, l1, l2, w1, h2, w2 = UR5_H1, UR5_L1, UR5_L2, UR5_W1, UR5_H2, UR5_W2
    y_shoulder = UR5_SHOULDER_Y
    y_elbow = UR5_SHOULDER_Y + UR5_ELBOW_Y
    two_pi = 2.0 * math.pi
    # name, axis ω, point q [m], |limit| [rad], velocity [rad/s], effort [N m]
    table = (
        ("shoulder_pan_joint", (0, 0, 1), (0, 0, h1), two_pi, 3.15, 150.0),
        ("shoulder_lift_joint", (0, 1, 0), (0, y_shoulder, h1), two_pi, 3.15, 150.0),
        ("elbow_joint", (0, 1, 0), (l1, y_elbow, h1), math.pi, 3.15, 150.0),
        ("wrist_1_joint", (0, 1, 0), (l1 + l2, y_elbow, h1), two_pi, 3.2, 28.0),
        ("wrist_2_joint", (0, 0, -1), (l1 + l2, w1, h1), two_pi, 3.2, 28.0),
        ("wrist_3_joint", (0, 1, 0), (l1 + l2, w1, h1 - h2), two_pi, 3.2, 28.0),
    )
    return ScrewArm(
        joints=tuple(
            ScrewJoint(name, axis, point, lower=-bound, upper=bound,
                       velocity=velocity, effort=effort)
            for name, axis, point, bound, velocity, effort in table
        ),
        home_ee=(
            (-1.0, 0.0, 0.0, l1 + l2),
            (0.0, 0.0, 1.0, w1 + w2),
            (0.0, 1.0, 0.0, h1 - h2),
            (0.0, 0.0, 0.0, 1.0),
        ),
        ee_frame="tool0",
        link_radius=0.04,
    )
