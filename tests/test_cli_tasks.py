"""``clik-pin run/margins --tasks FILE``: the shipped example stacks, checked with Pinocchio's own kinematics.

Issue 22's targets: each example ends ``ok``, every task within 1e-6 m / 1e-5 rad of its target
and no joint past its limits, read from the saved result through Pinocchio's forward kinematics
(not the result's own x); talos's feet move less than 1e-9 m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_stack import assert_feet_held

import clik_pin
from clik_pin.cli import main
from clik_pin.limits import JointLimits
from clik_pin.stacking import build_stack
from clik_pin.taskfile import load_task_file

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "tasks"


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", ["talos", "baxter", "tiago_pro"])
def test_the_example_stacks_reach_every_target_within_the_limits(capsys, tmp_path, name):
    out = tmp_path / f"{name}.npz"
    code, stdout, stderr = cli(capsys, "run", "--tasks", str(EXAMPLES / f"{name}.toml"), "--out", str(out), "-q")
    assert code == 0, stderr
    result = clik_pin.load_result(out)
    assert result.status == "ok"
    task_file = load_task_file(EXAMPLES / f"{name}.toml")
    robot = clik_pin.load_robot(task_file.robot)
    model = robot.model
    assert [entry["name"] for entry in result.params["stack"]] == [
        member.name for member in build_stack(task_file.tasks, model).members]
    stack = build_stack(task_file.tasks, model)
    target = np.asarray(result.params["target"])
    final = stack.error(target, stack.value(model.createData(), result.q[-1]))  # Pinocchio's kinematics of θ[N]
    for member in stack.members:
        units = np.array(member.task.axis_units)
        errors = np.abs(final[member.rows])
        assert errors[units == "m"].max(initial=0.0) < 1e-6, member.name
        assert errors[units == "rad"].max(initial=0.0) < 1e-5, member.name
    limits = JointLimits.from_model(model)  # the joints' limits (a floating base has none)
    bounded = limits.bounded
    assert bounded.sum() >= 7
    for q in result.q:
        assert np.all(q[bounded] >= limits.lower[bounded] - 1e-12)
        assert np.all(q[bounded] <= limits.upper[bounded] + 1e-12)
    if name == "talos":
        assert_feet_held(model, result.q[0], result.q[-1])
        assert np.linalg.norm(result.q[-1][:3] - result.q[0][:3]) > 1e-3  # the free base moved


def test_a_bad_task_file_exits_2_naming_file_table_and_key(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('robot = "panda"\n[[task]]\nkind = "position"\nframe = "panda_hand"\nweigth = 2\n')
    code, _, err = cli(capsys, "run", "--tasks", str(bad))
    assert code == 2
    assert "bad.toml" in err and "[[task]] 1" in err and "weigth" in err


def test_single_task_options_are_refused_with_a_task_file(capsys):
    code, _, err = cli(capsys, "run", "--tasks", str(EXAMPLES / "talos.toml"), "--frame", "left_sole_link")
    assert code == 2 and "--frame" in err and "--tasks" in err


def test_a_missing_frame_lists_the_frames(capsys, tmp_path):
    bad = tmp_path / "frames.toml"
    bad.write_text('robot = "panda"\n[[task]]\nkind = "position"\nframe = "panda_hnd"\n')
    code, _, err = cli(capsys, "run", "--tasks", str(bad))
    assert code == 2 and "panda_hnd" in err and "panda_hand" in err


def test_margins_of_a_stack_from_its_task_file(capsys, tmp_path):
    """Algorithm 1's implicit Euler on a stack stops contracting at α·T_s = 1, as on one task (the paper's bound)."""
    import json

    stack = tmp_path / "panda.toml"
    stack.write_text('robot = "panda"\n'
                     '[[task]]\nname = "hand"\nkind = "position"\nframe = "panda_hand"\noffset = [0.05, 0, 0]\n'
                     '[[task]]\nname = "wrist"\nkind = "orientation"\nframe = "panda_link7"\nweight = 0.5\n')
    out = tmp_path / "margins"
    code, _, err = cli(capsys, "margins", "--tasks", str(stack), "--methods", "ie", "--steps", "20", "--dt", "0.1",
                       "--alpha-max", "15", "--out", str(out), "-q")
    assert code == 0, err
    margins = json.loads((out / "margins.json").read_text())
    assert margins["problem"] == f"tasks {stack}"
    low, high = margins["margins"]["ie"]["contraction_bracket"]
    assert low <= 10.0 <= high and high - low <= 0.2
