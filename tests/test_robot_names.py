"""A robot name loads that robot: every example-robot-data name is checked against the file it loads.

example-robot-data maps ``ur3`` to its UR5 loader (``ur5_robot.urdf``). The truths here are independent
of the name check: the loader classes' own file names, and for the Universal Robots their published
DH lengths (upper arm a2 + forearm a3: UR3 0.24365 + 0.21325 m, UR5 0.425 + 0.39225 m, UR10 0.612 +
0.5723 m), measured on the loaded model as the distance of the shoulder-lift and wrist-1 joint axes
at the neutral posture, where the arm is stretched.
"""

from __future__ import annotations

import re

import pinocchio as pin
import pytest
from example_robot_data import robots_loader

from clik_pin.cli import main
from clik_pin.exceptions import RobotLoadError
from clik_pin.robot import check_example_name, example_robot_names, load_robot, loader_file, names_other_robot

#: Universal Robots a2 + a3 [m] by model (the manufacturer's DH parameters).
UR_REACH = {"ur3": 0.24365 + 0.21325, "ur5": 0.425 + 0.39225, "ur10": 0.612 + 0.5723}


@pytest.mark.parametrize("name", example_robot_names())
def test_every_name_loads_a_file_of_the_robot_it_names(name):
    check = check_example_name(name)
    if check.loader is None:  # refused: the message says what the name loads and what to use
        assert check.file in check.note and "use" in check.note
        return
    file = loader_file(check.loader)
    assert names_other_robot(name, file) is None, f"{name!r} loads {file}"
    word = re.split(r"[_-]", name)[0]
    letters = re.match(r"[a-z]+", word).group(0)
    assert word in file.lower() or letters in file.lower()
    if check.loader is not robots_loader.ROBOTS[name]:
        assert check.note and check.file in check.note and file in check.note


@pytest.mark.parametrize("name", [n for n in example_robot_names() if re.match(r"ur\d+", n)])
def test_universal_robots_have_the_arm_lengths_of_their_name(name):
    robot = load_robot(name)
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    shoulder = data.oMi[model.getJointId("shoulder_lift_joint")].translation
    wrist = data.oMi[model.getJointId("wrist_1_joint")].translation
    reach = abs(wrist[0] - shoulder[0])  # stretched along x; the joint offsets are along y
    assert reach == pytest.approx(UR_REACH[re.match(r"ur\d+", name).group(0)], abs=2e-3)


@pytest.mark.parametrize(("name", "file", "other"), [
    ("ur3", "ur_description/urdf/ur5_robot.urdf", "ur5"),
    ("ur3", "ur_description/urdf/ur3_robot.urdf", None),
    ("ur3_limited", "ur_description/urdf/ur3_joint_limited_robot.urdf", None),
    ("solo8", "solo_description/robots/solo.urdf", None),  # Solo's 8-joint file has no number
    ("solo8", "solo_description/robots/solo12.urdf", "solo12"),
    ("talos_arm", "talos_data/robots/talos_left_arm.urdf", None),
    ("asr_twodof", "asr_twodof_description/urdf/TwoDofs.urdf", None),
    ("panda", "franka_description/urdf/fr3.urdf", "fr3"),
])
def test_a_name_and_a_file_of_another_robot_are_told_apart(name, file, other):
    assert names_other_robot(name, file) == other


def test_a_name_that_loads_another_robot_without_a_loader_of_its_own_is_refused(monkeypatch):
    monkeypatch.setitem(robots_loader.ROBOTS, "ur7", robots_loader.UR5Loader)
    with pytest.raises(RobotLoadError) as error:
        load_robot("ur7")
    message = str(error.value)
    assert "ur5_robot.urdf" in message and "a ur5" in message and "'ur5'" in message


def test_ur3_is_a_ur3_in_the_cli_and_the_listing_says_so(capsys):
    assert main(["robots", "ur3"]) == 0
    out = capsys.readouterr().out
    tool0 = [line for line in out.splitlines() if line.split()[1:2] == ["tool0"]][0]
    x = float(tool0.split()[-3])
    assert x == pytest.approx(0.457, abs=2e-3)  # the UR5 has tool0 at x = 0.817
    assert "ur5_robot.urdf" in out and "ur3_robot.urdf" in out
    assert main(["robots"]) == 0
    assert "ur3: example-robot-data's 'ur3' loads ur_description/urdf/ur5_robot.urdf" in capsys.readouterr().out
    assert load_robot("ur3").describe()["note"].startswith("example-robot-data's 'ur3'")
