"""Real arms from example-robot-data track a pose path (10 cm, 30° over 3 s) with every integrator."""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin.arms import ARMS, home_configuration
from clik_pin.cli import main
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

N, DT, ALPHA = 300, 0.01, 5.0  # 3 s
#: Issue 5's acceptance thresholds for the final pose error.
POSITION_TOL = 1e-3  # [m]
ROTATION_TOL = 1e-3  # [rad]
ITERATIONS = "tol:1e-10,cap:60"
ROBOTS = ("panda", "ur5", "kinova")  # kinova: three continuous joints, nq = 9 ≠ nv = 6


@pytest.fixture(scope="module", params=ROBOTS)
def arm(request):
    robot = clik_pin.load_robot(request.param)
    frame = ARMS[robot.name].frame
    task = make_task("pose", robot.model, frame)
    q0 = home_configuration(robot.model, robot.name)
    x0 = task.value(robot.model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.1, 0.0, 0.0], [0.0, 0.0, 30.0]), N, DT, ops=task)
    return robot, frame, task, q0, path


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_pose_path_is_tracked(arm, method):
    robot, frame, task, q0, path = arm
    result = clik_pin.run(robot, frame, path, q0, method=method, theta=0.65 if method == "theta" else None,
                          alpha=ALPHA, task=task, iterations=ITERATIONS)
    assert result.n_steps == N and not result.diverged
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.error))
    final = result.error[-1]
    assert np.linalg.norm(final[:3]) < POSITION_TOL and np.linalg.norm(final[3:]) < ROTATION_TOL
    # The motion is really 10 cm and 30°: the error of standing still would be far larger.
    still = task.error(path.x_d[-1], path.x_d[0])
    assert np.linalg.norm(still[:3]) > 0.09 and np.linalg.norm(still[3:]) == pytest.approx(np.deg2rad(30), abs=1e-9)


def test_cli_lists_robots_and_frames(capsys):
    assert main(["robots"]) == 0
    listing = capsys.readouterr().out
    assert "elbow3r" in listing and "panda" in listing and "ur5" in listing
    assert main(["robots", "panda"]) == 0
    assert "panda_hand" in capsys.readouterr().out


def test_cli_runs_a_pose_offset_on_panda(tmp_path, capsys):
    out = tmp_path / "panda.npz"
    code = main(["run", "--robot", "panda", "--frame", "panda_hand", "--task", "pose", "--offset", "0.1", "0", "0",
                 "--rotate-deg", "0", "0", "30", "--steps", "100", "--dt", "0.03", "--method", "it",
                 "--iterations", ITERATIONS, "--out", str(out), "-q"])
    assert code == 0
    result = clik_pin.load_result(out)
    assert result.params["task"] == "pose" and result.x.shape == (101, 7)
    assert np.linalg.norm(result.error[-1]) < 1e-3


def test_cli_names_a_bad_q0(capsys):
    code = main(["run", "--robot", "elbow3r", "--offset", "0.1", "0", "0", "--task", "position", "--q0", "0", "0"])
    assert code == 2
    assert "--q0 needs 3 values" in capsys.readouterr().err


def test_cli_inverse_and_damping_are_used(tmp_path):
    out = tmp_path / "elbow.npz"
    code = main(["run", "--robot", "elbow3r", "--task", "position", "--offset", "0", "0.2", "-0.2", "--steps", "50",
                 "--inverse", "damped", "--damping", "0.01", "--method", "ee", "--tolerance", "0.01", "--out", str(out),
                 "-q"])
    assert code == 0
    params = clik_pin.load_result(out).params
    assert params["inverse"] == "damped" and params["damping"] == 0.01
