"""The status and warnings of a run (clik_pin.status), on constructed trajectories.

Real cases (out of reach, a wrist singularity, a singular start, a joint limit) are in
``tests/test_honest_runs.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin.exceptions import InvalidArgument
from clik_pin.status import NEAR_SINGULAR, Tolerance, assess, axis_units, off_path, relative_singular_measures
from clik_pin.tasks import make_task

DT = 0.01  # [s]


@pytest.fixture(scope="module")
def ur5():
    return clik_pin.load_robot("ur5")


def test_tolerance_forms():
    assert Tolerance.parse(None) == Tolerance(1e-3, 1e-2)
    assert Tolerance.parse(1e-4) == Tolerance(1e-4, 1e-4)
    assert Tolerance.parse([1e-4, 1e-3]) == Tolerance(1e-4, 1e-3)
    with pytest.raises(InvalidArgument, match="positive number"):
        Tolerance.parse(-1.0)


def test_units_of_the_error_axes(ur5):
    assert axis_units(make_task("pose", ur5.model, "tool0")) == ("m",) * 3 + ("rad",) * 3
    assert axis_units(make_task("pose", ur5.model, "tool0", mask=[1, 0, 0, 0, 0, 1])) == ("m", "rad")
    error = np.array([[9e-4, 0, 0, 0, 0, 9e-3], [1.1e-3, 0, 0, 0, 0, 0], [0, 0, 0, 0.011, 0, 0]])
    assert off_path(error, ("m",) * 3 + ("rad",) * 3, Tolerance()).tolist() == [False, True, True]


def test_relative_measure_is_the_inverse_condition_number(ur5):
    task = make_task("pose", ur5.model, "tool0")
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, size=(4, 6))
    data = ur5.model.createData()
    expected = [1.0 / np.linalg.cond(task.kinematics(data, row)[1]) for row in q]
    np.testing.assert_allclose(relative_singular_measures(task, q), expected, rtol=1e-10)
    assert relative_singular_measures(task, np.zeros((1, 6)))[0] < 1e-12  # stretched arm, aligned wrist


def _trajectory(ur5, rows):
    q = np.tile(np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0]), (rows, 1))
    return make_task("position", ur5.model, "tool0"), q


def test_ok_missed_and_a_path_left_midway(ur5):
    task, q = _trajectory(ur5, 5)
    small = np.full((5, 3), 1e-5)
    assert assess(task, q, small, DT).status == "ok"
    ended_off = small.copy()
    ended_off[-1] = 0.01
    verdict = assess(task, q, ended_off, DT)
    assert verdict.status == "missed" and verdict.warnings[-1]["kind"] == "missed" and verdict.warnings[-1]["step"] == 4
    midway = small.copy()
    midway[2] = 0.01
    verdict = assess(task, q, midway, DT)
    assert verdict.status == "missed" and "left its path at k=2" in verdict.warnings[-1]["message"]
    start_off = small.copy()
    start_off[0] = 0.1  # converging from an off-path start is not leaving the path
    assert assess(task, q, start_off, DT).status == "ok"


def test_stops_and_scaled_limits(ur5):
    task, q = _trajectory(ur5, 5)
    error = np.full((5, 3), 0.01)
    assert assess(task, q, error, DT, stopped="exploded").status == "diverged"
    assert assess(task, q, error, DT, stopped="singular", stopped_singular=True).status == "singular"
    saturated = np.zeros((4, 6), dtype=bool)
    saturated[1:, 2] = True
    verdict = assess(task, q, error, DT, saturated=saturated, task_scale=np.array([1.0, 1.0, 0.4, 0.5]))
    assert verdict.status == "limited"
    kinds = [(w["kind"], w["step"]) for w in verdict.warnings]
    assert ("limit", 1) in kinds and ("limit", 2) in kinds
    limits = [w["message"] for w in verdict.warnings if w["kind"] == "limit"]
    assert "elbow_joint" in limits[0] and "0.4 at k=2" in limits[1]
    assert verdict.warnings[0] == {"step": 0, "kind": "missed", "message": verdict.warnings[0]["message"]}
    assert "starts off its path" in verdict.warnings[0]["message"]


def test_joint_speed_warning_names_joint_and_step(ur5):
    task, q = _trajectory(ur5, 4)
    q[2:, 1] += 0.5  # 0.5 rad in one step of 10 ms: 50 rad/s against UR5's 3.15 rad/s
    verdict = assess(task, q, np.zeros((4, 3)), DT)
    (warning,) = [w for w in verdict.warnings if w["kind"] == "joint-speed"]
    assert warning["step"] == 1 and "'shoulder_lift_joint' moved 0.5" in warning["message"]


def test_singular_start_and_stretches(ur5):
    task = make_task("pose", ur5.model, "tool0")
    home = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    q = np.array([np.zeros(6), home, home, np.zeros(6), home])
    measures = relative_singular_measures(task, q)
    assert measures[0] < NEAR_SINGULAR < measures[1]
    verdict = assess(task, q, np.zeros((5, 6)), DT, max_speed=np.full(6, np.inf))
    kinds = [(w["kind"], w["step"]) for w in verdict.warnings if w["kind"] != "joint-speed"]  # (jumps of 1.57 rad)
    assert kinds == [("near-singular-start", 0), ("near-singular", 3)]
    assert "--q0" in verdict.warnings[0]["message"] and verdict.status == "ok"  # on its path: only warned


@pytest.mark.parametrize("name", ["panda", "ur5", "kinova", "tiago_no_hand"])
def test_joint_steps_are_pinocchios_difference_step_by_step(name):
    """The one-subtraction form of scalar-joint models and the general one agree with pin.difference."""
    import pinocchio as pin

    from clik_pin.status import joint_steps

    model = clik_pin.load_robot(name).model
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) for _ in range(6)])
    expected = np.array([pin.difference(model, q[k], q[k + 1]) for k in range(5)])
    np.testing.assert_array_equal(joint_steps(model, q), expected)
    assert joint_steps(model, q[:1]).shape == (0, model.nv)


def test_speed_and_crossing_checks_see_past_a_nan_row(ur5):
    """A NaN row fails the one-reduction shortcut of both checks; the full check still finds the rest."""
    from clik_pin.limits import JointLimits
    from clik_pin.status import _crossed_limits, _speed_warnings, joint_names, speed_limits

    _, q = _trajectory(ur5, 6)
    names, speeds = joint_names(ur5.model), speed_limits(ur5.model)
    assert _speed_warnings(ur5.model, q, DT, speeds, names) == ([], False)  # the shortcut
    limits = JointLimits.from_model(ur5.model)
    assert _crossed_limits(limits, q) == []
    q[2, 0] = np.nan  # a non-finite step counts as too fast (not ≤ its bound), and crosses no limit
    (warning,), _ = _speed_warnings(ur5.model, q, DT, speeds, names)
    assert warning["step"] == 1 and "'shoulder_pan_joint'" in warning["message"]
    assert _crossed_limits(limits, q) == []
    q[4, 1] = limits.upper[1] + 0.25  # and a crossing past the NaN row is found, at its row
    (crossing,) = _crossed_limits(limits, q)
    assert crossing["step"] == 4 and "'shoulder_lift_joint'" in crossing["message"]


@pytest.mark.parametrize("columns", [0, 1, 2, 3, 6, 7, 8, 12])
def test_row_norms_are_numpys_bit_for_bit(columns):
    from clik_pin.status import row_norms

    rng = np.random.default_rng(columns)
    values = rng.standard_normal((500, columns)) * 10.0 ** rng.uniform(-12, 6, size=(500, 1))
    if columns:
        values[7, 0], values[9, -1], values[11] = np.nan, np.inf, 0.0
    np.testing.assert_array_equal(row_norms(values), np.linalg.norm(values, axis=1))
