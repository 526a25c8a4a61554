"""Runs that do not follow their path never look like success: status and warnings from real cases.

Each case is one the issue found passing for success: out of reach, through the UR5 wrist
singularity, from a singular start, against a joint limit (the last in ``tests/test_limits.py``).
The command line's exit codes for the same cases are in ``tests/test_cli_messages.py``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import clik_pin
from clik_pin.exceptions import ClikWarning, SingularJacobian
from clik_pin.inverse import SingularityRobust
from clik_pin.paths import from_samples, geodesic, offset_target
from clik_pin.status import NEAR_SINGULAR, relative_singular_measures
from clik_pin.tasks import make_task

UR5_HOME = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
#: The issue's wrist-singularity path: frame poses sampled along this joint line.
WRIST_A = np.array([0.0, -1.2, 1.5, -1.9, -0.3, 0.0])
WRIST_B = np.array([0.3, -1.0, 1.3, -1.7, 0.3, 0.5])
N, DT = 300, 0.01


def quiet_run(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)
        return clik_pin.run(*args, **kwargs)


def kinds(result):
    return [item["kind"] for item in result.warnings]


@pytest.fixture(scope="module")
def ur5():
    return clik_pin.load_robot("ur5")


def wrist_path(ur5):
    task = make_task("pose", ur5.model, "tool0")
    data = ur5.model.createData()
    samples = np.array([task.value(data, WRIST_A + (WRIST_B - WRIST_A) * k / N) for k in range(N + 1)])
    return task, from_samples(samples, DT, ops=task)


@pytest.mark.parametrize("limits", ["saturate", "off"])
def test_out_of_reach_ends_singular_with_its_shortfall(ur5, limits):
    task = make_task("position", ur5.model, "tool0")
    x0 = task.value(ur5.model.createData(), UR5_HOME)
    path = geodesic(x0, offset_target("position", x0, [0.5, 0.0, 0.0]), N, DT, ops=task)
    result = quiet_run(ur5, "tool0", path, UR5_HOME, task=task, limits=limits, on_singular="stop")
    assert result.status == "singular" and result.final_error_norm > 0.15  # [m]
    assert "near-singular" in kinds(result) and kinds(result)[-1] == "missed"
    assert str(result.warnings[-1]["step"]) == str(N) and "final ‖e‖" in result.warnings[-1]["message"]
    if limits == "off":  # the 2.6 rad jump in one step
        (speed,) = [w for w in result.warnings if w["kind"] == "joint-speed"]
        assert "more than its velocity limit" in speed["message"]
    else:  # the speed limits keep the arm at the true shortfall (the damped inverse's 0.20 m)
        assert result.final_error_norm == pytest.approx(0.20, abs=0.01)


def test_the_wrist_path_is_measured_near_singular(ur5):
    task, path = wrist_path(ur5)
    data = ur5.model.createData()
    line = np.array([WRIST_A + (WRIST_B - WRIST_A) * k / N for k in range(N + 1)])
    assert np.min(relative_singular_measures(task, line, data)) < 1e-12  # the path crosses the singularity


@pytest.mark.parametrize("limits", ["saturate", "off"])
def test_through_the_wrist_singularity_is_singular_not_success(ur5, limits):
    task, path = wrist_path(ur5)
    result = quiet_run(ur5, "tool0", path, WRIST_A, task=task, method="ee", limits=limits, on_singular="stop")
    assert not result.diverged and result.status == "singular"
    near = [w for w in result.warnings if w["kind"] == "near-singular"]
    assert near and 100 < near[0]["step"] < 150  # before the singular sample, k = 150
    missed = [w for w in result.warnings if w["kind"] == "missed"]
    assert missed and ("left its path" in missed[0]["message"] or "ended off" in missed[0]["message"])
    if limits == "off":
        rates = np.abs(np.diff(result.q, axis=0)) / DT
        assert np.max(rates) > 1000  # [rad/s]: the 13 386 rad/s, now warned about
        assert "joint-speed" in kinds(result)


def test_a_singular_start_is_named_and_stops_or_warns(ur5):
    task = make_task("pose", ur5.model, "tool0")
    q0 = np.zeros(6)  # the stretched arm with the wrist aligned: UR5's neutral posture
    assert relative_singular_measures(task, q0[None, :])[0] < NEAR_SINGULAR
    x0 = task.value(ur5.model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [-0.1, 0.0, 0.1]), N, DT, ops=task)
    with pytest.raises(SingularJacobian, match="k=0"):
        quiet_run(ur5, "tool0", path, q0, task=task)
    stopped = quiet_run(ur5, "tool0", path, q0, task=task, on_singular="stop")
    assert stopped.status == "singular" and kinds(stopped)[0] == "near-singular-start"
    assert "--q0" in stopped.warnings[0]["message"] and "singularity-robust" in stopped.warnings[0]["message"]
    with pytest.warns(ClikWarning, match="near-singular-start"):
        damped = clik_pin.run(ur5, "tool0", path, q0, task=task, inverse=SingularityRobust())
    assert damped.status != "ok"


def test_a_good_run_is_ok_and_quiet(ur5):
    task = make_task("pose", ur5.model, "tool0")
    x0 = task.value(ur5.model.createData(), UR5_HOME)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0.05, -0.05], [0, 0, 20]), N, DT, ops=task)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ClikWarning)
        result = clik_pin.run(ur5, "tool0", path, UR5_HOME, task=task)
    assert result.status == "ok" and result.warnings == ()
    assert "status: ok" in result.summary()


def test_ur5_by_path_starts_from_the_same_home_as_by_name(ur5):
    from clik_pin.defaults import start_configuration

    by_path = clik_pin.load_robot(str(ur5.urdf_path))
    assert by_path.name != "ur5"  # the file is ur5_robot.urdf: recognised by its SHA-256, not its name
    np.testing.assert_array_equal(start_configuration(by_path), start_configuration(ur5))
    task = make_task("pose", ur5.model, "tool0")
    assert relative_singular_measures(task, start_configuration(by_path)[None, :])[0] > NEAR_SINGULAR
