"""Messages that name the real cause (issue 21, item 7).

α·T_s past the method's bound is named against that bound, with step numbers that agree; a
target out of reach says so with the distance; advice already followed is not repeated; no
"-0"; a singular stop is not a divergence; a start on its joint limits is called limited, not
singular.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import ENGINES, run_on

import clik_pin
from clik_pin.cli import main
from clik_pin.paths import geodesic
from clik_pin.status import _limit_warnings, arm_reach
from clik_pin.tasks import make_task

UR_Q0 = (0.0, -1.2, 1.5, -1.9, -0.3, 0.0)
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0)


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("argv", "method", "bound"), [
    (["--task", "planar-position", "--offset", "0.1", "0", "0"], "it", 2.0),  # the issue's: stops singular
    (["--robot", "ur5", "--task", "position", "--offset", "0.1", "0", "0"], "it", 2.0),
    (["--robot", "panda", "--task", "position", "--offset", "0.05", "0", "0", "--method", "ie"], "ie", 1.0),
])
def test_dt_1_names_alpha_ts_against_the_bound(capsys, argv, method, bound):
    code, _, err = cli(capsys, "run", *argv, "--dt", "1", "-q")
    reason = err.strip().splitlines()[-1]
    assert code == 1 and f"α·T_s = 5·1 s = 5 is past {bound:g}" in reason and f"of {method}" in reason
    assert "start posture" not in reason  # the start is not the cause
    stop = re.search(r"stopped in step k=(\d+) \(θ\[(\d+)\] → θ\[(\d+)\]\)", reason)
    if stop:  # every step number of the stop agrees
        assert int(stop[1]) == int(stop[2]) == int(stop[3]) - 1
        assert "stopped at step" not in reason and f"k={int(stop[1]) + 1}" not in reason


@pytest.mark.parametrize(("name", "frame", "q0"), [("ur5", "tool0", UR_Q0), ("panda", "panda_hand", PANDA_Q0),
                                                     ("ur10", "tool0", UR_Q0), ("elbow3r", "ee", (0.3, 0.9, 1.2))])
@pytest.mark.parametrize("solver", ["fixed-point", "newton"])
def test_a_target_out_of_reach_says_so_with_the_distance(name, frame, q0, solver):
    """1 cm past the farthest the arm gets along that direction (found by a damped run without limits)."""
    robot = clik_pin.load_robot(name)
    model, q0 = robot.model, np.array(q0, dtype=float)
    task = make_task("position", model, frame)
    origin, reach = arm_reach(model, task.frame_id, q0)
    x0 = task.value(model.createData(), q0)
    u = (x0 - origin) / np.linalg.norm(x0 - origin)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        probe = clik_pin.run(robot, frame, geodesic(x0, origin + u * (reach + 0.3), 300, 0.01, ops=task), q0,
                             task=task, limits="off", inverse=clik_pin.SingularityRobust())
        farthest = max(float(u @ (x - origin)) for x in probe.x)
        target = origin + u * (farthest + 0.01)
        samples = [task.value(model.createData(), pin.randomConfiguration(model)) for _ in range(500)]
        assert max(float(u @ (x - origin)) for x in samples) < farthest + 0.01  # no sampled posture gets there
        result = clik_pin.run(robot, frame, geodesic(x0, target, 300, 0.01, ops=task), q0, task=task,
                              solver=solver, on_singular="stop")
    assert result.status != "ok"
    (message,) = [w["message"] for w in result.warnings if w["kind"] == "out-of-reach"]
    assert "out of reach" in message
    short = re.search(r"([0-9.]+) m short of it", message) or re.search(r"frame ended ([0-9.]+) m from it", message)
    assert float(short[1]) == pytest.approx(np.linalg.norm(target - result.x[-1]), rel=0.01)


@pytest.mark.parametrize(("name", "frame", "q0"), [("ur5", "tool0", UR_Q0), ("panda", "panda_hand", PANDA_Q0)])
def test_a_target_beyond_every_link_says_how_far(name, frame, q0):
    robot = clik_pin.load_robot(name)
    task = make_task("position", robot.model, frame)
    q0 = np.array(q0, dtype=float)
    origin, reach = arm_reach(robot.model, task.frame_id, q0)
    samples = [task.value(robot.model.createData(), pin.randomConfiguration(robot.model)) for _ in range(500)]
    assert reach >= max(np.linalg.norm(x - origin) for x in samples)  # a bound indeed
    x0 = task.value(robot.model.createData(), q0)
    target = origin + (x0 - origin) / np.linalg.norm(x0 - origin) * (reach + 0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = clik_pin.run(robot, frame, geodesic(x0, target, 100, 0.01, ops=task), q0, task=task,
                              on_singular="stop")
    (message,) = [w["message"] for w in result.warnings if w["kind"] == "out-of-reach"]
    assert message.startswith("the target is out of reach: 0.01 m beyond the arm's longest reach")


def test_advice_already_followed_is_not_repeated(capsys):
    argv = ["run", "--robot", "ur5", "--q0", *["0"] * 6, "--offset", "-0.1", "0", "0.1"]
    _, _, plain = cli(capsys, *argv)
    assert "--inverse singularity-robust" in plain  # the singular start, with the minimum-norm inverse
    _, _, damped = cli(capsys, *argv, "--inverse", "singularity-robust")
    assert "near-singular" in damped and "--inverse singularity-robust" not in damped


def test_no_negative_zero_scale():
    (warning,) = _limit_warnings(np.zeros((3, 2), dtype=bool), np.array([1.0, -0.0, 0.5]), ("a", "b"))
    assert "down to 0 at k=1" in warning["message"] and "-0" not in warning["message"]


def test_a_singular_stop_at_step_0_is_not_a_divergence(tmp_path):
    path = clik_pin.straight_line([0.0, 0.0, 2.0], [0.0, 0.1, 0.0], 10, 0.1)
    for engine in ENGINES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = run_on(engine, "elbow3r", "ee", path, [0.0, 0.0, 0.0], on_singular="stop")
        assert result.stop_step == 0 and result.status == "singular" and not result.diverged
        assert not clik_pin.load(result.save(tmp_path / f"{engine}.npz")).diverged


@pytest.mark.parametrize(("name", "frame", "q0"), [
    ("ur5", "tool0", (0.0, -1.2, np.pi, -2 * np.pi, -1.57, 0.0)),  # elbow and wrist 1 on their limits
    ("ur5", "tool0", (0.0, -1.2, np.pi, -1.9, -2 * np.pi, 0.0)),
    ("panda", "panda_hand", (0.0, -0.785, 0.0, -0.0698, 0.0, 3.7525, 0.785, 0.0, 0.0)),
])
def test_a_start_on_its_limits_is_limited_not_singular(name, frame, q0):
    robot = clik_pin.load_robot(name)
    task = make_task("position", robot.model, frame)
    q0 = np.array(q0, dtype=float)
    x0 = task.value(robot.model.createData(), q0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        path = geodesic(x0, x0 + rng.normal(size=3) * 0.03, 60, 0.01, ops=task)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = clik_pin.run(robot, frame, path, q0, task=task, on_singular="stop")
        assert result.status != "singular", result.warnings
        if result.status == "limited":
            start = [w["message"] for w in result.warnings if w["kind"] == "limit" and w["step"] == 0]
            assert any("the start has" in m and "on their limits" in m for m in start)
