"""Tests of clik_pin.tools.screw against truths computed independently here.

The product of exponentials is recomputed in this file with numpy (Rodrigues'
formula), the elbow arm against its hand-derived closed form, Jacobians
against finite differences, and the UR5 against example-robot-data's model.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from clik_pin.exceptions import ClikError, InvalidArgument
from clik_pin.tools.screw import (
    ScrewArm,
    ScrewJoint,
    build_urdf,
    elbow3r_arm,
    ur5_arm,
    urdf_string,
    write_urdf,
)

REPO_ROOT = Path(__file__).resolve().parent.parent
ELBOW_URDF = REPO_ROOT / "urdf" / "elbow3r.urdf"

FK_TOL = 1e-12  # [m], [-]: URDF vs PoE only differ by rounding (~1e-16)
FD_STEP = 1e-6  # [rad] central-difference step
FD_TOL = 1e-6  # [m/rad]: central differences are O(h^2) + O(eps/h) ~ 1e-10
ERD_TOL = 1e-9  # erd's URDF writes pi/2 as 1.57079632679 (error ~5e-12)
N_ELBOW_SAMPLES = 60
N_UR5_SAMPLES = 40


# --- Independent PoE implementation ------------------------------------------


def skew(w: np.ndarray) -> np.ndarray:
    """[w], shape (3, 3), of w, shape (3,)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp_twist(omega: np.ndarray, v: np.ndarray, theta: float) -> np.ndarray:
    """e^{[S] theta}, shape (4, 4), for S = (omega, v) with |omega| = 1 or omega = 0.

    Modern Robotics Prop. 3.25 (rotation by Rodrigues, translation by the
    G(theta) integral) and the pure-translation case for prismatic screws.
    """
    transform = np.eye(4)
    if np.linalg.norm(omega) == 0.0:
        transform[:3, 3] = v * theta
        return transform
    W = skew(omega)
    transform[:3, :3] = np.eye(3) + math.sin(theta) * W + (1 - math.cos(theta)) * W @ W
    G = (
        np.eye(3) * theta
        + (1 - math.cos(theta)) * W
        + (theta - math.sin(theta)) * W @ W
    )
    transform[:3, 3] = G @ v
    return transform


def poe(screws: list[tuple[np.ndarray, np.ndarray]], M: np.ndarray, theta) -> np.ndarray:
    """T(theta) = e^[S1]th1 ... e^[Sn]thn M, shape (4, 4)."""
    T = np.eye(4)
    for (omega, v), th in zip(screws, theta):
        T = T @ exp_twist(omega, v, th)
    return T @ M


def revolute_screw(omega, q) -> tuple[np.ndarray, np.ndarray]:
    """(omega, -omega x q) of a revolute joint."""
    omega = np.asarray(omega, dtype=float)
    return omega, -np.cross(omega, np.asarray(q, dtype=float))


def elbow_position(theta, l1: float = 1.0, l2: float = 1.0) -> np.ndarray:
    """Closed-form elbow-arm end-effector position, shape (3,), [m].

    Joint 2/3 rotate about x: R_x(a) (0, 0, l) = (0, -l sin a, l cos a);
    joint 1 then rotates that about z.
    """
    t1, t2, t3 = theta
    y = -(l1 * math.sin(t2) + l2 * math.sin(t2 + t3))
    z = l1 * math.cos(t2) + l2 * math.cos(t2 + t3)
    return np.array([-math.sin(t1) * y, math.cos(t1) * y, z])


def frame_pose(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str) -> np.ndarray:
    """World pose of ``frame``, shape (4, 4)."""
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)].homogeneous.copy()


@pytest.fixture(scope="module")
def elbow_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(ELBOW_URDF))


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO_ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- Generated file -----------------------------------------------------------


def test_script_regenerates_committed_urdf(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "elbow3r.urdf"
    assert load_script("make_elbow3r").main(["--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == ELBOW_URDF.read_text(encoding="utf-8")
    assert list(out.parent.iterdir()) == [out]  # no temp file left behind


def test_write_urdf_replaces_existing_file(tmp_path: Path) -> None:
    out = tmp_path / "arm.urdf"
    out.write_text("stale")
    write_urdf(elbow3r_arm(), out, name="elbow3r")
    assert out.read_text(encoding="utf-8") == urdf_string(elbow3r_arm(), "elbow3r")


def test_yourdfpy_validates_and_round_trips() -> None:
    built = build_urdf(elbow3r_arm(), "elbow3r")
    assert built.validate(), built.errors
    loaded = yourdfpy.URDF.load(str(ELBOW_URDF), build_scene_graph=False, load_meshes=False)
    assert loaded.validate(), loaded.errors
    assert loaded.robot.name == "elbow3r"
    assert sorted(loaded.joint_map) == sorted(built.joint_map)


# --- Elbow arm in Pinocchio ---------------------------------------------------


def test_elbow_model_structure(elbow_model: pin.Model) -> None:
    assert elbow_model.nq == 3 and elbow_model.nv == 3
    assert elbow_model.existFrame("ee")
    assert list(elbow_model.names)[1:] == ["joint1", "joint2", "joint3"]
    for joint in list(elbow_model.joints)[1:]:
        assert joint.shortname().startswith("JointModelR"), joint.shortname()
        assert joint.nq == 1
    np.testing.assert_allclose(elbow_model.lowerPositionLimit, -np.pi, rtol=0, atol=0)
    np.testing.assert_allclose(elbow_model.upperPositionLimit, np.pi, rtol=0, atol=0)
    home = frame_pose(elbow_model, elbow_model.createData(), np.zeros(3), "ee")
    np.testing.assert_allclose(home, _translation([0.0, 0.0, 2.0]), rtol=0, atol=0)


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def test_elbow_fk_matches_poe_and_closed_form(elbow_model: pin.Model) -> None:
    data = elbow_model.createData()
    l1 = l2 = 1.0
    screws = [  # Eqs. (47)-(48)
        revolute_screw([0, 0, 1], [0, 0, 0]),
        revolute_screw([1, 0, 0], [0, 0, 0]),
        revolute_screw([1, 0, 0], [0, 0, l1]),
    ]
    M = _translation([0.0, 0.0, l1 + l2])  # Eq. (49)
    rng = np.random.default_rng(47)
    for theta in rng.uniform(-np.pi, np.pi, size=(N_ELBOW_SAMPLES, 3)):
        T = frame_pose(elbow_model, data, theta, "ee")
        expected = poe(screws, M, theta)
        np.testing.assert_allclose(T, expected, rtol=0, atol=FK_TOL)
        np.testing.assert_allclose(T[:3, 3], elbow_position(theta, l1, l2), rtol=0, atol=FK_TOL)


def test_elbow_other_lengths_match_closed_form() -> None:
    l1, l2 = 0.7, 1.3
    model = pin.buildModelFromXML(urdf_string(elbow3r_arm(l1, l2), "elbow"))
    data = model.createData()
    rng = np.random.default_rng(48)
    for theta in rng.uniform(-np.pi, np.pi, size=(20, 3)):
        p = frame_pose(model, data, theta, "ee")[:3, 3]
        np.testing.assert_allclose(p, elbow_position(theta, l1, l2), rtol=0, atol=FK_TOL)


def test_elbow_jacobian_matches_finite_differences(elbow_model: pin.Model) -> None:
    data = elbow_model.createData()
    fid = elbow_model.getFrameId("ee")
    rng = np.random.default_rng(49)
    for theta in rng.uniform(-np.pi, np.pi, size=(20, 3)):
        J = pin.computeFrameJacobian(
            elbow_model, data, theta, fid, pin.LOCAL_WORLD_ALIGNED
        )[:3]
        J_fd = np.zeros((3, 3))
        for k in range(3):
            step = np.zeros(3)
            step[k] = FD_STEP
            plus = frame_pose(elbow_model, data, theta + step, "ee")[:3, 3]
            minus = frame_pose(elbow_model, data, theta - step, "ee")[:3, 3]
            J_fd[:, k] = (plus - minus) / (2 * FD_STEP)
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=FD_TOL)


def test_screw_axes_property() -> None:
    arm = elbow3r_arm(l1=1.5)
    expected = np.column_stack(
        [np.concatenate(revolute_screw(w, q)) for w, q in
         [([0, 0, 1], [0, 0, 0]), ([1, 0, 0], [0, 0, 0]), ([1, 0, 0], [0, 0, 1.5])]]
    )
    np.testing.assert_array_equal(arm.screw_axes, expected)
    assert arm.screw_axes.shape == (6, 3)
    slider = ScrewJoint("s", axis=(0, 1, 0), point=(5, 5, 5), kind="prismatic")
    np.testing.assert_array_equal(slider.screw_axis, [0, 0, 0, 0, 1, 0])


def test_random_arm_with_prismatic_joints_and_home_rotation_matches_poe() -> None:
    """A general arm: random unit axes and points, mixed kinds, rotated M."""
    rng = np.random.default_rng(50)
    kinds = ["revolute", "prismatic", "revolute", "revolute", "prismatic", "revolute"]
    joints, screws = [], []
    for i, kind in enumerate(kinds):
        omega = rng.normal(size=3)
        omega /= np.linalg.norm(omega)
        q = rng.uniform(-1, 1, size=3)
        joints.append(ScrewJoint(f"j{i}", axis=omega, point=q, kind=kind))
        screws.append((np.zeros(3), omega) if kind == "prismatic" else revolute_screw(omega, q))
    M = pin.SE3.Random().homogeneous
    arm = ScrewArm(joints=tuple(joints), home_ee=M, ee_frame="tip")
    model = pin.buildModelFromXML(urdf_string(arm, "random"))
    data = model.createData()
    assert model.nq == len(kinds)
    for theta in rng.uniform(-1, 1, size=(30, len(kinds))):
        np.testing.assert_allclose(
            frame_pose(model, data, theta, "tip"), poe(screws, M, theta), rtol=0, atol=FK_TOL
        )


def test_continuous_joint_matches_poe() -> None:
    arm = ScrewArm(
        joints=(
            ScrewJoint("spin", axis=(0, 0, 1), kind="continuous"),
            ScrewJoint("bend", axis=(0, 1, 0), point=(0.5, 0, 0)),
        ),
        home_ee=(1.0, 0.0, 0.0),
    )
    model = pin.buildModelFromXML(urdf_string(arm, "cont"))
    assert (model.nq, model.nv) == (3, 2)  # continuous joint: (cos, sin)
    data = model.createData()
    screws = [revolute_screw([0, 0, 1], [0, 0, 0]), revolute_screw([0, 1, 0], [0.5, 0, 0])]
    for t1, t2 in np.random.default_rng(51).uniform(-np.pi, np.pi, size=(10, 2)):
        q = np.array([math.cos(t1), math.sin(t1), t2])
        np.testing.assert_allclose(
            frame_pose(model, data, q, "ee"), poe(screws, np.array(arm.home_pose), [t1, t2]),
            rtol=0, atol=FK_TOL,
        )


# --- UR5 against example-robot-data -----------------------------------------------


def test_ur5_matches_example_robot_data() -> None:
    erd_model = example_robot_data.load("ur5").model
    erd_data = erd_model.createData()
    ours = pin.buildModelFromXML(urdf_string(ur5_arm(), "ur5"))
    our_data = ours.createData()
    assert ours.nq == erd_model.nq == 6
    assert list(ours.names) == list(erd_model.names)

    # Fixed offsets: A from the base frames, B from the tools at home.
    zero = np.zeros(6)
    A = frame_pose(erd_model, erd_data, zero, "base_link") @ np.linalg.inv(
        frame_pose(ours, our_data, zero, "base_link")
    )
    B = np.linalg.inv(A @ frame_pose(ours, our_data, zero, "tool0")) @ frame_pose(
        erd_model, erd_data, zero, "tool0"
    )
    rng = np.random.default_rng(52)
    for theta in rng.uniform(-np.pi, np.pi, size=(N_UR5_SAMPLES, 6)):
        np.testing.assert_allclose(
            frame_pose(erd_model, erd_data, theta, "tool0"),
            A @ frame_pose(ours, our_data, theta, "tool0") @ B,
            rtol=0, atol=ERD_TOL,
        )
    # The convention documented in ur5_arm(): same zeros and signs, no offsets.
    np.testing.assert_allclose(A, np.eye(4), rtol=0, atol=ERD_TOL)
    np.testing.assert_allclose(B, np.eye(4), rtol=0, atol=ERD_TOL)


def test_ur5_home_is_modern_robotics_m() -> None:
    arm = ur5_arm()
    model = pin.buildModelFromXML(urdf_string(arm, "ur5"))
    L1, L2, W1, W2, H1, H2 = 0.425, 0.39225, 0.10915, 0.0823, 0.089159, 0.09465
    M = np.array(
        [[-1, 0, 0, L1 + L2], [0, 0, 1, W1 + W2], [0, 1, 0, H1 - H2], [0, 0, 0, 1]], float
    )
    np.testing.assert_allclose(arm.home_pose, M, rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        frame_pose(model, model.createData(), np.zeros(6), "tool0"), M, rtol=0, atol=FK_TOL
    )


def test_ur5_screw_axes_are_modern_robotics_example_4_5() -> None:
    L1, L2, W1, H1, H2 = 0.425, 0.39225, 0.10915, 0.089159, 0.09465
    S_list = np.array(  # Modern Robotics Eq. (4.15) layout, one column per joint
        [
            [0, 0, 0, 0, 0, 0],
            [0, 1, 1, 1, 0, 1],
            [1, 0, 0, 0, -1, 0],
            [0, -H1, -H1, -H1, -W1, H2 - H1],
            [0, 0, 0, 0, L1 + L2, 0],
            [0, 0, L1, L1 + L2, 0, L1 + L2],
        ],
        float,
    )
    np.testing.assert_allclose(ur5_arm().screw_axes, S_list, rtol=0, atol=1e-15)


# --- Visuals --------------------------------------------------------------------


def test_every_link_has_visual_geometry_and_materials() -> None:
    urdf = yourdfpy.URDF.load(str(ELBOW_URDF), build_scene_graph=False, load_meshes=False)
    robot = urdf.robot
    assert [link.name for link in robot.links] == ["base_link", "link1", "link2", "link3", "ee"]
    for link in robot.links:
        assert link.visuals, link.name
        for visual in link.visuals:
            g = visual.geometry
            assert g is not None and (g.sphere is not None or g.cylinder is not None)
            assert visual.material is not None and visual.material.name
    assert {m.name for m in robot.materials} == {"grey", "orange", "blue"}
    for material in robot.materials:
        assert material.color is not None and material.color.rgba.shape == (4,)
    # Segments: link2 spans q2 -> q3, link3 spans q3 -> ee, both of length l1 = l2 = 1.
    cylinders = [v.geometry.cylinder for link in robot.links for v in link.visuals
                 if v.geometry.cylinder is not None]
    assert [c.length for c in cylinders] == [1.0, 1.0]


def test_cylinder_is_oriented_along_segment() -> None:
    arm = ScrewArm(
        joints=(
            ScrewJoint("a", axis=(0, 0, 1), point=(0, 0, 0.5)),
            ScrewJoint("b", axis=(0, 0, 1), point=(1, 2, 2)),
        ),
        home_ee=(1.0, 2.0, -1.0),  # straight down from b: the half-turn case
    )
    links = {link.name: link for link in build_urdf(arm, "seg").robot.links}
    # Segment vectors in each link's (world-aligned) frame.
    for link_name, delta in [("base_link", (0, 0, 0.5)), ("link1", (1, 2, 1.5)),
                             ("link2", (0, 0, -3))]:
        (visual,) = [v for v in links[link_name].visuals if v.geometry.cylinder is not None]
        delta = np.asarray(delta, dtype=float)
        R = visual.origin[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), rtol=0, atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], delta / np.linalg.norm(delta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(visual.origin[:3, 3], 0.5 * delta, atol=1e-12)
        assert visual.geometry.cylinder.length == pytest.approx(np.linalg.norm(delta))


def test_pinocchio_visual_model_loads(elbow_model: pin.Model) -> None:
    visual_model = pin.buildGeomFromUrdf(elbow_model, str(ELBOW_URDF), pin.GeometryType.VISUAL)
    # base sphere, 3 joint spheres, 2 segments, ee sphere.
    assert visual_model.ngeoms == 7
    colors = {tuple(np.round(g.meshColor, 3)) for g in visual_model.geometryObjects}
    assert (1.0, 0.5, 0.05, 1.0) in colors and (0.6, 0.6, 0.62, 1.0) in colors


# --- Validation -------------------------------------------------------------------

GOOD = {"name": "j1", "axis": (0, 0, 1)}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"axis": (0, 0, 0)},
            r"joint 'j1' axis must be a nonzero 3-vector, got \[0\.0, 0\.0, 0\.0\]",
        ),
        (
            {"axis": (0, 0, 2)},
            r"joint 'j1' axis must be a unit vector, got norm 2; divide",
        ),
        ({"axis": (0, 1)}, r"joint 'j1' axis must have shape \(3,\), got \(2,\)"),
        (
            {"axis": np.eye(3)},
            r"joint 'j1' axis must have shape \(3,\), got \(3, 3\)",
        ),
        ({"axis": (0, np.nan, 1)}, r"joint 'j1' axis must be finite"),
        ({"axis": ("x", 0, 1)}, r"joint 'j1' axis must be a vector of numbers"),
        ({"point": (0, 0, np.inf)}, r"joint 'j1' point must be finite"),
        ({"point": (0, 0)}, r"joint 'j1' point must have shape \(3,\)"),
        ({"name": ""}, r"joint name must be a non-empty string"),
        ({"name": "a b"}, r"joint name must be a non-empty string without whitespace"),
        ({"name": 3}, r"joint name must be a non-empty string"),
        (
            {"kind": "ball"},
            r"joint 'j1' kind must be one of \['revolute', 'prismatic', 'continuous'\], got 'ball'",
        ),
        (
            {"lower": 1.0, "upper": -1.0},
            r"joint 'j1' limits must satisfy lower < upper",
        ),
        ({"lower": -np.inf}, r"joint 'j1' lower limit must be finite"),
        (
            {"upper": "high"},
            r"joint 'j1' upper limit must be a number, got 'high'",
        ),
        (
            {"kind": "continuous", "lower": -1.0},
            r"joint 'j1' is continuous and takes no lower/upper",
        ),
        ({"velocity": 0.0}, r"joint 'j1' velocity limit must be > 0"),
        ({"effort": -1.0}, r"joint 'j1' effort limit must be > 0"),
    ],
)
def test_bad_joint_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        ScrewJoint(**{**GOOD, **kwargs})


def _joint(name: str = "j1") -> ScrewJoint:
    return ScrewJoint(name, axis=(0, 0, 1))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joints": ()}, r"arm must have at least one joint, got 0"),
        (
            {"joints": _joint()},
            r"joints must be a sequence of ScrewJoint, got ScrewJoint",
        ),
        ({"joints": (_joint(), "j2")}, r"joints\[1\] must be a ScrewJoint, got str"),
        (
            {"joints": (_joint(), _joint())},
            r"duplicate name 'j1', used as a joint name and as a joint name",
        ),
        (
            {"joints": (_joint("ee"),)},
            r"duplicate name 'ee', used as ee_frame and as a joint name",
        ),
        (
            {"joints": (_joint("link1"),)},
            r"duplicate name 'link1', used as a joint name and as a generated link name",
        ),
        (
            {"ee_frame": "base_link"},
            r"duplicate name 'base_link', used as base_link and as ee_frame",
        ),
        ({"ee_frame": ""}, r"ee_frame must be a non-empty string"),
        ({"base_link": None}, r"base_link must be a non-empty string"),
        (
            {"home_ee": (0, 0)},
            r"home_ee must have shape \(3,\) or \(4, 4\), got shape \(2,\)",
        ),
        ({"home_ee": (0, 0, np.nan)}, r"home_ee must be finite"),
        ({"home_ee": np.zeros((4, 4))}, r"home_ee bottom row must be \[0, 0, 0, 1\]"),
        (
            {"home_ee": np.diag([1.0, 1.0, -1.0, 1.0])},
            r"home_ee rotation block must be a rotation matrix",
        ),
        (
            {"home_ee": np.diag([2.0, 1.0, 1.0, 1.0])},
            r"home_ee rotation block must be a rotation matrix",
        ),
        ({"link_radius": 0.0}, r"link_radius must be > 0 \[m\], got 0.0"),
        ({"link_radius": np.nan}, r"link_radius must be finite"),
    ],
)
def test_bad_arm_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        ScrewArm(**{"joints": (_joint(),), "home_ee": (0, 0, 1), **kwargs})


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: build_urdf("arm", "x"), r"arm must be a ScrewArm, got str"),
        (
            lambda: urdf_string(elbow3r_arm(), "my robot"),
            r"robot name must be a non-empty string",
        ),
        (
            lambda: elbow3r_arm(l1=-1.0),
            r"segment lengths must be > 0 \[m\], got l1=-1.0, l2=1.0",
        ),
        (lambda: elbow3r_arm(l2=np.inf), r"l2 must be finite"),
    ],
)
def test_bad_call_raises(call, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        call()


def test_invalid_argument_is_value_error_and_clik_error() -> None:
    assert issubclass(InvalidArgument, ValueError)
    assert issubclass(InvalidArgument, ClikError)


def test_dataclasses_are_frozen_and_normalised() -> None:
    joint = ScrewJoint("j", axis=np.array([0, 0, 1]), point=[1, 2, 3])
    assert joint.axis == (0.0, 0.0, 1.0) and joint.point == (1.0, 2.0, 3.0)
    assert (joint.lower, joint.upper) == (-math.pi, math.pi)
    with pytest.raises(AttributeError):
        joint.name = "k"  # type: ignore[misc]
    arm = ScrewArm(joints=[joint], home_ee=[0, 0, 1])
    assert isinstance(arm.joints, tuple)
    assert arm == ScrewArm(joints=(joint,), home_ee=np.array([0.0, 0.0, 1.0]))
    hash(arm)
