"""The command line says why, exits honestly, refuses what it would ignore, and speaks CLI.

Exit codes of the real cases (out of reach, singular start, limits) and each message fix of the
issue, in-process through ``clik_pin.cli.main``.
"""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.exceptions import OutputError
from clik_pin.result import check_writable

PANDA_Q0 = ["0", "-0.785", "0", "-2.356", "0", "1.571", "2.8", "0", "0"]
TWO_LINK = """<robot name="threelink">
  <link name="base"/><link name="upper"/><link name="fore"/><link name="hand"/><link name="tip"/>
  <joint name="waist" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="3"/></joint>
  <joint name="shoulder" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="fore"/><child link="hand"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="3"/></joint>
  <joint name="tool" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0.25 0 0"/></joint>
</robot>
"""

def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_out_of_reach_exits_1_and_says_why_even_quietly(capsys):
    argv = ["run", "--robot", "ur5", "--task", "position", "--offset", "0.5", "0", "0", "--method", "it"]
    code, out, err = cli(capsys, *argv)
    assert code == 1 and "status: singular" in out and "near-singular" in err
    code, out, err = cli(capsys, *argv, "-q")
    assert code == 1 and out == ""
    (line,) = err.strip().splitlines()
    assert line.startswith("clik-pin run: singular: ") and "final ‖e‖ = 0.2" in line


def test_a_singular_start_exits_1_with_the_fix(capsys):
    code, _, err = cli(capsys, "run", "--robot", "ur5", "--q0", *["0"] * 6, "--offset", "-0.1", "0", "0.1")
    assert code == 1 and "near-singular-start" in err and "--inverse singularity-robust" in err
    assert "clik-pin run: singular: the run stopped in step k=0 (θ[0] → θ[1])" in err


def test_limits_saturated_clamped_and_off_on_the_panda_case(capsys):
    base = ["run", "--robot", "panda", "--q0", *PANDA_Q0, "--offset", "0", "0", "0", "--rotate-deg", "0", "0", "-60"]
    code, out, err = cli(capsys, *base)
    assert code == 0 and "status: ok" in out and "panda_joint7" in err  # held at its limit, the pose kept
    code, _, err = cli(capsys, *base, "--limits", "clamp", "-q")
    assert code == 1 and err.startswith("clik-pin run: limited: ")
    code, _, err = cli(capsys, *base, "--no-limits")
    assert code == 0 and "kept no joint limits" in err and "'panda_joint7' reached" in err


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["run", "--robot", "ur5", "--rotate-deg", "0", "0", "30"], "add --offset 0 0 0 to only rotate"),
        (["run", "--robot", "ur5"], "no path for robot 'ur5': give --offset"),
        (["run", "--robot", "ur5", "--task", "position", "--target-pose", "0.4", "0.3", "0.4", "0", "0", "30"],
         "angles .* would be ignored by the position task"),
        (["run", "--robot", "ur5", "--target-pose", "0.4", "0.3", "0.4"], "the pose task needs the target's angles"),
        (["run", "--robot", "ur5", "--task", "orientation", "--target-pose", "0.4", "0.3", "0.4", "0", "0", "30"],
         "position .* would be ignored by the orientation task"),
        (["run", "--steps", "50"], "--steps shape a path of --offset or --target-pose"),
        (["run", "--scenario", "paper", "--robot", "ur5", "--offset", "0", "0", "0.1"], "either --scenario or a path"),
        (["run", "--no-limits", "--limits", "clamp"], "contradict"),
    ],
)
def test_options_that_would_be_dropped_are_usage_errors(capsys, argv, match):
    import re

    code, _, err = cli(capsys, *argv)
    assert code == 2 and re.search(match, err), err
    assert "unknown frame" not in err


def test_existing_output_speaks_cli_and_the_library_speaks_python(capsys, tmp_path):
    target = tmp_path / "run.npz"
    target.write_bytes(b"keep")
    code, _, err = cli(capsys, "run", "--out", str(target))
    assert code == 2 and "pass --force" in err and "overwrite=True" not in err
    with pytest.raises(OutputError, match="pass overwrite=True") as caught:
        check_writable(target)
    assert "--force" not in str(caught.value)


def test_replay_html_needs_force_to_overwrite(capsys, tmp_path):
    result = tmp_path / "r.npz"
    assert cli(capsys, "run", "--method", "ee", "-q", "--out", str(result))[0] == 0
    page = tmp_path / "page.html"
    page.write_text("mine")
    code, _, err = cli(capsys, "replay", str(result), "--html", str(page))
    assert code == 2 and "pass --force" in err and page.read_text() == "mine"
    code, out, _ = cli(capsys, "replay", str(result), "--html", str(page), "--force")
    assert code == 0 and "wrote" in out and page.read_text() != "mine"


def test_replay_takes_the_same_robot_by_name_and_by_path(capsys, tmp_path):
    from clik_pin.viewer.replay import Replay

    panda = clik_pin.load_robot("panda")
    by_name = tmp_path / "name.npz"
    by_path = tmp_path / "path.npz"
    offset = ["--offset", "0.02", "0", "0", "--steps", "20", "-q"]
    assert cli(capsys, "run", "--robot", "panda", *offset, "--out", str(by_name))[0] == 0
    assert cli(capsys, "run", "--robot", str(panda.urdf_path), *offset, "--out", str(by_path))[0] == 0
    first, second = clik_pin.load(by_name), clik_pin.load(by_path)
    assert first.params["robot"] != second.params["robot"]
    np.testing.assert_array_equal(first.q, second.q)  # by path, the same home posture as by name
    assert Replay([first, second]).robot.model.nq == 9


def test_a_pin_model_result_says_what_it_needs(capsys, tmp_path):
    import pinocchio as pin

    model = pin.buildSampleModelManipulator()
    q0 = pin.neutral(model) + 0.3
    task = clik_pin.make_task("position", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    result = clik_pin.run(model, "effector_body", clik_pin.geodesic(x0, x0 + [0.02, 0, 0], 20, 0.01), q0)
    saved = result.save(tmp_path / "model.npz")
    code, _, err = cli(capsys, "replay", str(saved), "--html", str(tmp_path / "m.html"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "pass that model" in err


def test_a_robot_without_geometry_is_drawn_as_a_skeleton(capsys, tmp_path):
    urdf = tmp_path / "threelink.urdf"
    urdf.write_text(TWO_LINK)
    result = tmp_path / "two.npz"
    code, _, err = cli(capsys, "run", "--robot", str(urdf), "--frame", "tip", "--task", "position",
                       "--q0", "0.3", "-0.5", "0.8", "--offset", "0.02", "0", "0.02", "--out", str(result), "-q")
    assert code == 0, err
    page = tmp_path / "two.html"
    code, _, err = cli(capsys, "replay", str(result), "--html", str(page))
    assert code == 0 and "drawn as a skeleton" in err
    assert page.read_text().count("Cylinder") >= 1
