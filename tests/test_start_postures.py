"""Start postures: the SRDF's reference posture where the robot has one, neutral with a hint otherwise.

The truth for an SRDF posture is the SRDF file itself, read here with ElementTree: each of the
model's scalar joints must start at the value the file's ``group_state`` gives it by joint name
(turned by whole turns where the file's angle lies outside the URDF limits).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import ROBOTS

import clik_pin
from clik_pin.arms import ARMS, home_configuration
from clik_pin.cli import main
from clik_pin.defaults import named_postures, start_configuration, start_posture
from clik_pin.exceptions import UnknownName
from clik_pin.robot import load_robot

#: Robots with an SRDF reference posture (arms, a sub-model, humanoids and a quadruped).
SRDF_ROBOTS = ("talos_arm", "z1", "bravo7_no_ee", "finger_edu", "pr2", "talos_legs", "go1")
#: Robots without any: they start at pin.neutral, which for these arms is singular.
NO_SRDF_ROBOTS = ("ur10", "ur3", "tiago_pro")


def srdf_values(path, posture: str) -> dict[str, list[float]]:
    """Joint name to values of ``posture`` in the SRDF file at ``path``."""
    root = ET.parse(path).getroot()
    for state in root.iter("group_state"):
        if state.get("name") == posture:
            return {j.get("name"): [float(v) for v in j.get("value").split()] for j in state.iter("joint")}
    raise AssertionError(f"{posture!r} not in {path}")


def same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) < 1e-9


@pytest.mark.parametrize("name", SRDF_ROBOTS)
def test_the_default_start_is_the_srdf_posture_the_package_designates(name):
    robot = load_robot(name)
    designated = ROBOTS[name].ref_posture
    posture = start_posture(robot)
    assert (posture.name, posture.origin) == (designated, "srdf")
    assert robot.srdf_path.name in posture.describe() and designated in posture.describe()
    values = srdf_values(robot.srdf_path, designated)
    model, q = robot.model, start_configuration(robot)
    checked = 0
    for joint_id in range(1, model.njoints):
        joint, joint_name = model.joints[joint_id], model.names[joint_id]
        if joint.nq != 1 or joint_name not in values:
            continue
        value, got = values[joint_name][0], q[joint.idx_q]
        assert same_angle(got, value) if joint.shortname().startswith("JointModelR") else got == value
        assert model.lowerPositionLimit[joint.idx_q] <= got <= model.upperPositionLimit[joint.idx_q]
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("name", NO_SRDF_ROBOTS)
def test_without_a_reference_posture_the_start_is_neutral_and_the_hint_names_q0(name):
    robot = load_robot(name)
    posture = start_posture(robot)
    assert posture.origin == "neutral" and posture.available == ("neutral",)
    np.testing.assert_array_equal(posture.q, pin.neutral(robot.model))
    assert f"--q0 and {robot.model.nq} values" in posture.hint(robot.model.nq)


def test_known_arms_keep_their_tested_home_and_list_the_srdf_postures_beside_it():
    for name in ARMS:
        robot = load_robot(name)
        np.testing.assert_array_equal(start_configuration(robot), home_configuration(robot.model, name))
        assert start_posture(robot).origin == "home"
    assert "default" in named_postures(load_robot("panda"))


def test_an_srdf_angle_outside_the_limits_is_turned_inside():
    """kinova's SRDF arm_up has -π/2 for a joint limited to [0.33, 5.95]: the hand-checked home has 3π/2."""
    robot = load_robot("kinova")
    arm_up, origin = named_postures(robot)["arm_up"]
    assert origin == "srdf"
    np.testing.assert_allclose(arm_up, home_configuration(robot.model, "kinova"), atol=1e-4)


def test_a_reduced_model_takes_the_posture_by_joint_name():
    talos = load_robot("talos")
    full = talos.model
    keep = [f"arm_left_{i}_joint" for i in range(1, 8)]
    lock = [j for j in range(1, full.njoints) if full.names[j] not in keep]
    reduced = pin.buildReducedModel(full, lock, pin.neutral(full))
    posture = start_posture(load_robot(reduced))
    assert posture.name == "half_sitting"
    half_sitting = srdf_values(talos.srdf_path, "half_sitting")
    for joint_id in range(1, reduced.njoints):
        name = reduced.names[joint_id]
        assert posture.q[reduced.joints[joint_id].idx_q] == pytest.approx(half_sitting[name][0])


def urdf_with_srdf(tmp_path, postures: dict[str, tuple[float, float]]):
    urdf = tmp_path / "two.urdf"
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>'
        for i in range(2)
    )
    links = "".join(f'<link name="l{i}"/>' for i in range(3))
    urdf.write_text(f'<robot name="two">{links}{joints}</robot>')
    states = "".join(
        f'<group_state name="{name}" group="all"><joint name="j0" value="{a}"/><joint name="j1" value="{b}"/>'
        "</group_state>" for name, (a, b) in postures.items()
    )
    urdf.with_suffix(".srdf").write_text(f'<robot name="two">{states}</robot>')
    return urdf


def test_a_urdf_by_path_takes_the_srdf_beside_it_and_drops_postures_outside_the_limits(tmp_path):
    # "ready" (preferred by name) wins over "aaa"; "bad" is 3 rad on a ±2 rad joint: no turn mends it.
    robot = load_robot(urdf_with_srdf(tmp_path, {"aaa": (0.1, 0.2), "ready": (0.5, -1.0), "bad": (0.0, 3.0)}))
    posture = start_posture(robot)
    assert (posture.name, posture.origin, posture.srdf) == ("ready", "srdf", "two.srdf")
    np.testing.assert_array_equal(posture.q, [0.5, -1.0])
    assert posture.available == ("ready", "aaa", "neutral")
    np.testing.assert_array_equal(start_posture(robot, "aaa").q, [0.1, 0.2])
    with pytest.raises(UnknownName, match="'bad'.*aaa, neutral, ready"):
        start_posture(robot, "bad")


def test_the_cli_says_which_posture_it_started_from_and_takes_another(tmp_path, capsys):
    out = tmp_path / "z1.npz"
    args = ["run", "--robot", "z1", "--frame", "link06", "--task", "position", "--offset", "0.02", "0", "0",
            "--steps", "20"]
    assert main([*args, "--out", str(out)]) == 0
    assert "start posture: SRDF posture 'arm_up' (z1.srdf)" in capsys.readouterr().out
    result = clik_pin.load_result(out)
    assert result.params["start_posture"] == "SRDF posture 'arm_up' (z1.srdf)"
    robot = load_robot("z1")
    np.testing.assert_allclose(result.q[0], named_postures(robot)["arm_up"][0])
    main([*args, "--posture", "neutral", "--out", str(out), "--force", "-q"])
    np.testing.assert_array_equal(clik_pin.load_result(out).q[0], pin.neutral(robot.model))
    capsys.readouterr()
    assert main([*args, "--posture", "nope"]) == 2
    assert "unknown posture 'nope'; valid postures: arm_up, home, neutral" in capsys.readouterr().err
    assert main([*args, "--posture", "home", "--q0", *["0"] * 7]) == 2
    assert "either --q0 or --posture" in capsys.readouterr().err


def test_a_singular_neutral_start_tells_how_to_choose_another(capsys):
    code = main(["run", "--robot", "ur10", "--frame", "tool0", "--offset", "0.05", "0", "0", "--steps", "20"])
    assert code == 1
    out = capsys.readouterr().out
    assert "start posture: 'neutral' (pin.neutral: the robot has no reference posture)" in out
    assert "the start is near-singular: the robot has no reference posture" in out and "--q0 and 6 values" in out


def test_robots_lists_the_start_postures(capsys):
    assert main(["robots", "z1"]) == 0
    out = capsys.readouterr().out
    assert "start postures (run --posture NAME): arm_up, home, neutral" in out and "position at 'arm_up'" in out
