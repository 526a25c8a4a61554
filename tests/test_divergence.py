"""Runs that blow up stop at the first bad step, keep what came before, and say where and why."""

from __future__ import annotations

import re

import numpy as np
import pytest

import clik_pin
from clik_pin import StopRule, load_robot, straight_line
from clik_pin.tools.screw import ScrewArm, ScrewJoint, write_urdf
from clik_pin.paper import run_scenario


@pytest.fixture(scope="module")
def cartesian(tmp_path_factory) -> clik_pin.Robot:
    """Three prismatic joints along x, y, z: f(θ) = p(0) + θ, J = I, a linear test problem."""
    arm = ScrewArm(
        joints=(
            ScrewJoint("x", (1, 0, 0), kind="prismatic", lower=-10, upper=10),
            ScrewJoint("y", (0, 1, 0), kind="prismatic", lower=-10, upper=10),
            ScrewJoint("z", (0, 0, 1), kind="prismatic", lower=-10, upper=10),
        ),
        home_ee=(0.0, 0.0, 0.5),
    )
    return load_robot(write_urdf(arm, tmp_path_factory.mktemp("arm") / "cartesian.urdf"))


def test_explicit_euler_far_above_2_over_ts_explodes_and_stops(cartesian) -> None:
    """EE on e[k+1] = (1 − T_s α) e[k]: with α = 100, T_s = 0.1 the error is multiplied by −9 per step."""
    path = straight_line([0.1, 0.0, 0.5], [0.0, 0.0, 0.0], 30, 0.1)  # x_d constant, e[0] = 0.1 along x
    result = clik_pin.run(cartesian, "ee", path, [0.0, 0.0, 0.0], method="ee", alpha=100.0, limits=False)
    limit = StopRule().max_error
    first_bad = next(k for k in range(31) if 0.1 * 9.0**k > limit)  # the closed form says when
    assert result.diverged
    assert result.stop_step == first_bad
    assert re.search("exploded|exceeded", result.stop_reason)  # error and θ pass 1e6 together here
    assert result.q.shape == (first_bad + 1, 3)  # θ[0..stop] kept (the last one finite but too big)
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.error))
    np.testing.assert_allclose(np.abs(result.error[:, 0]), 0.1 * 9.0 ** np.arange(first_bad + 1), rtol=1e-9)
    assert result.iterations.shape == (first_bad,)
    assert "STOPPED at step" in result.summary()


def test_custom_stop_rule_on_paper_scenario() -> None:
    """EE at α = 25 > 2/T_s leaves the line; a strict StopRule stops it where the error passes 0.5 m."""
    full = run_scenario("paper", method="ee", alpha=25.0)
    norms = np.linalg.norm(full.error, axis=1)
    assert not full.diverged and norms.max() > 0.5
    first_bad = int(np.argmax(norms > 0.5))
    stopped = run_scenario("paper", method="ee", alpha=25.0, stop_rule=StopRule(max_error=0.5))
    assert stopped.diverged and stopped.stop_step == first_bad
    np.testing.assert_array_equal(stopped.q, full.q[: first_bad + 1])
    assert "0.5" in stopped.stop_reason


def test_diverged_result_round_trips(cartesian, tmp_path) -> None:
    path = straight_line([0.1, 0.0, 0.5], [0.0, 0.0, 0.0], 30, 0.1)
    result = clik_pin.run(cartesian, "ee", path, [0.0, 0.0, 0.0], method="ie", alpha=100.0, iterations=3, limits=False)
    loaded = clik_pin.load(result.save(tmp_path / "div.npz"))
    assert loaded.equals(result)
    assert loaded.diverged == result.diverged and loaded.stop_step == result.stop_step


def test_singular_stop_marks_the_step() -> None:
    path = straight_line([0.0, 0.0, 2.0], [0.0, 0.1, 0.0], 10, 0.1)
    with pytest.raises(clik_pin.SingularJacobian, match="k=0"):
        clik_pin.run("elbow3r", "ee", path, [0.0, 0.0, 0.0])
    result = clik_pin.run("elbow3r", "ee", path, [0.0, 0.0, 0.0], on_singular="stop")
    assert not result.diverged and result.status == "singular"  # a singular stop is not a divergence
    assert result.stop_step == 0 and "singular" in result.stop_reason
    assert result.q.shape == (1, 3)
