"""Non-convergence of the implicit step is reported, and runaway speeds count as divergence (issue 21, item 4).

The bounds are the methods' own on the linear error dynamics ė = −α·e: the fixed-point
iteration of a ϑ-method contracts for α·T_s·ϑ < 1, i.e. α < 1/T_s for IE and α < 2/T_s for IT
(Theorem 1's leading term); past them the steps cannot converge, and the status must say
``not-converged`` (or ``diverged`` when joints run away), never ``ok``, ``limited`` or ``missed``.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.paths import geodesic
from clik_pin.status import Gain
from clik_pin.study.points import Problem, StudyPoint, evaluate_point
from clik_pin.tasks import make_task

UR5_Q0 = (0.0, -1.2, 1.5, -1.9, -0.3, 0.0)
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0)
#: (robot, frame, task, q0, offset): the paper's arm and two real ones.
ARMS = [
    ("elbow3r", "ee", "planar-position", (0.3, 0.9, 1.2), (0.1, 0.05, 0.0)),
    ("ur5", "tool0", "position", UR5_Q0, (0.1, 0.0, 0.0)),
    ("panda", "panda_hand", "position", PANDA_Q0, (0.05, 0.05, -0.05)),
]


def _run(name, frame, kind, q0, offset, *, dt=0.01, steps=100, **options):
    robot = clik_pin.load_robot(name)
    task = make_task(kind, robot.model, frame)
    x0 = task.value(robot.model.createData(), np.array(q0, dtype=float))
    target = x0 + np.array(offset)[: x0.size]
    path = geodesic(x0, target, steps, dt, ops=task)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return clik_pin.run(robot, frame, path, np.array(q0, dtype=float), task=task, on_singular="stop", **options)


@pytest.mark.parametrize(("method", "weight", "bound"), [("ie", 1.0, 1.0), ("it", 0.5, 2.0), ("theta", 0.8, 1.25)])
def test_fixed_point_bound_is_one_over_weight(method, weight, bound):
    assert Gain(1.0, method, weight, True).bound(0.01)[0] == pytest.approx(bound)
    assert Gain(1.0, method, weight, True, "newton").bound(0.01) is None  # Newton solves it at any gain
    assert Gain(1.0, "ee", 0.0, False).bound(0.01)[0] == 2.0
    assert Gain(1.0, "theta", 0.0, True).bound(0.01)[0] == 2.0  # ϑ = 0 is explicit Euler's step


@pytest.mark.parametrize(("name", "frame", "kind", "q0", "offset"), ARMS)
@pytest.mark.parametrize(("method", "factor"), [("ie", 1.1), ("ie", 1.5), ("it", 1.1), ("it", 1.5)])
@pytest.mark.parametrize("limits", ["saturate", "off"])
def test_past_the_bound_is_never_ok(name, frame, kind, q0, offset, method, factor, limits):
    bound = {"ie": 1.0, "it": 2.0}[method] / 0.01
    result = _run(name, frame, kind, q0, offset, method=method, alpha=factor * bound, limits=limits)
    assert not result.all_converged  # the premise: past the contraction bound the steps do not converge
    assert result.status in ("not-converged", "diverged"), result.warnings
    kinds = [w["kind"] for w in result.warnings]
    assert "gain" in kinds
    (gain,) = [w["message"] for w in result.warnings if w["kind"] == "gain"]
    assert f"α·T_s = {factor * bound:g}·0.01 s" in gain and f"past {bound * 0.01:.3g}" in gain
    (unsolved,) = [w for w in result.warnings if w["kind"] == "not-converged"]
    failed = np.flatnonzero(~result.converged)
    count = re.search(r"did not converge in (\d+) of (\d+) steps \(first k=(\d+), largest residual ([0-9.e+-]+)",
                      unsolved["message"])
    assert count and int(count[1]) == failed.size and int(count[2]) == result.n_steps
    assert int(count[3]) == failed[0] == unsolved["step"]
    assert float(count[4]) == pytest.approx(np.nanmax(result.residual[failed]), rel=1e-2)


@pytest.mark.parametrize(("name", "frame", "kind", "q0", "offset"), ARMS)
def test_below_the_bound_converges_and_is_ok(name, frame, kind, q0, offset):
    result = _run(name, frame, kind, q0, offset, method="ie", alpha=50.0, iterations="tol:1e-10,cap:200")
    assert result.all_converged and result.status == "ok", result.warnings
    assert not any(w["kind"] in ("gain", "not-converged") for w in result.warnings)


def test_on_its_path_but_unconverged_is_not_ok():
    """The issue's --dt 0.3: the path is kept, but most steps were never solved."""
    result = _run("ur5", "tool0", "position", UR5_Q0, (0.1, 0.0, 0.0), dt=0.3, steps=300, method="it", alpha=5.0)
    assert not result.all_converged and result.status == "not-converged"


def test_runaway_joint_speeds_are_divergence():
    """The issue's ur5 IE α = 110, limits off, paper iterations: thousands of rad/s were called 'missed'."""
    result = _run("ur5", "tool0", "position", UR5_Q0, (0.1, 0.0, 0.0), method="ie", alpha=110.0, limits="off",
                  iterations="paper")
    speeds = np.max(np.abs(np.diff(result.q, axis=0)), axis=0) / 0.01
    assert np.max(speeds / 3.15) > 100  # the premise: far past UR5's 3.15 rad/s
    assert result.status == "diverged"
    (speed,) = [w["message"] for w in result.warnings if w["kind"] == "joint-speed"]
    assert "ran away" in speed


def test_cli_names_non_convergence(capsys):
    code = main(["run", "--robot", "ur5", "--task", "position", "--q0", *map(str, UR5_Q0), "--offset", "0.1", "0",
                 "0", "--steps", "100", "--method", "ie", "--alpha", "110", "-q"])
    err = capsys.readouterr().err
    assert code == 1 and "not-converged: the implicit step did not converge in 100 of 100 steps" in err
    assert "α·T_s = 110·0.01 s = 1.1 is past 1" in err and "limits" not in err.split("not-converged:")[1][:80]


def test_study_verdict_is_not_converged():
    problem = Problem(robot="ur5", frame="tool0", task="position", offset=(0.1, 0.0, 0.0), steps=60, q0=UR5_Q0,
                      limits=True)
    row = evaluate_point(StudyPoint(problem, "ie", 110.0, iterations="tol:1e-10,cap:50"), bound=False)
    assert row["verdict"] == "not-converged" and row["converged_steps"] < 60
