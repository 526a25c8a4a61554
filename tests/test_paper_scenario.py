"""The paper's benchmark (Section 4) and a redundant arm, run end to end through the API.

Expectations come from the paper, not from our own output: at α = 5 every method tracks the
line (Fig. 1 shows errors of order 1e-2 and below); at α = 12 > 9.3 implicit Euler's
fixed-point iteration no longer converges (Section 4; eq. 38 bounds it below 1/T_s = 10) and its
error is orders of magnitude above α = 5's; the explicit methods stay stable below 2/T_s = 20.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin import PositionTask, load_robot, straight_line
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paper import run_scenario
from clik_pin.status import Tolerance

SMALL_ERROR = 0.1  # [m]: the line is 1.1 m long; Fig. 1's errors at α = 5 are ≲ 1e-1
UNSTABLE_FACTOR = 10.0  # "orders of magnitude": at least one decade above α = 5's error


def run_paper(method: str, alpha: float, **kwargs) -> clik_pin.Result:
    theta = 0.35 if method == "theta" else None
    return run_scenario("paper", method=method, theta=theta, alpha=alpha, **kwargs)


@pytest.mark.parametrize("scenario", ["paper", "paper-consistent"])
@pytest.mark.parametrize("method", METHOD_NAMES)
def test_every_method_tracks_at_alpha_5(method: str, scenario: str) -> None:
    theta = 0.35 if method == "theta" else None
    result = run_scenario(scenario, method=method, theta=theta, alpha=5.0)
    assert not result.diverged and result.n_steps == 30
    assert result.all_converged
    assert result.max_error_norm < SMALL_ERROR
    assert np.all(np.isfinite(result.q))
    np.testing.assert_allclose(result.t, np.arange(31) * 0.1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.x_desired[-1], [0.0, -0.5, 0.0], rtol=0, atol=1e-15)  # eq. (50), k = N


def test_implicit_euler_fails_at_alpha_12() -> None:
    stable = run_paper("ie", 5.0)
    unstable = run_paper("ie", 12.0)
    assert stable.all_converged
    assert not unstable.all_converged
    assert not unstable.converged[0]  # T_s·α = 1.2 > 1: the very first step cannot converge
    # The last alteration of each step stays large: the iterate wanders instead of settling.
    assert np.all(unstable.alteration > 1e-6)
    assert np.median(unstable.alteration) > 1e-2
    assert np.max(stable.alteration) < 1e-8
    assert unstable.max_error_norm > UNSTABLE_FACTOR * stable.max_error_norm
    assert unstable.max_error_norm > 1.0  # [m]: the arm left the line


@pytest.mark.parametrize("method", ["ee", "et", "it"])
def test_other_methods_stay_stable_at_alpha_12(method: str) -> None:
    result = run_paper(method, 12.0)
    assert result.all_converged
    assert result.max_error_norm < SMALL_ERROR


def test_a_scenario_run_off_its_line_is_diverged_not_ok() -> None:
    """Implicit Euler at α = 12 (Section 4's failure) runs away from the line: its status says so.

    α·T_s = 1.2 is past the fixed-point iteration's bound 1, no step converges and the joints
    reach hundreds of rad/s (elbow3r's limit is 3 rad/s): the status is ``diverged`` (the run was
    not stopped; it ran all its steps), with the gain named. The paper's large errors are the
    point of its scenarios, but a result never calls them ``ok``.
    """
    tolerance = Tolerance()
    result = run_paper("ie", 12.0, warn=False)
    final = float(np.linalg.norm(result.error[-1]))  # e[N], recomputed from the error rows
    assert not result.diverged and final > 100 * tolerance.linear  # [m]: not stopped, not a near miss
    assert result.status == "diverged" and result.final_error_norm == final
    kinds = [w["kind"] for w in result.warnings]
    assert "gain" in kinds and "not-converged" in kinds
    assert "ran away" in next(w["message"] for w in result.warnings if w["kind"] == "joint-speed")
    with pytest.warns(clik_pin.ClikWarning, match="gain"):  # warned like any run's
        run_paper("ie", 12.0)


def test_a_scenario_is_judged_against_the_tolerance_it_is_given() -> None:
    """Newton keeps implicit Euler at α = 12 near the consistent line, a little over 1 mm off."""
    result = run_scenario("paper-consistent", method="ie", alpha=12.0, solver="newton", warn=False)
    final = float(np.linalg.norm(result.error[-1]))
    assert Tolerance().linear < final < 2 * Tolerance().linear  # precondition of the case
    assert result.status == "missed"
    looser = run_scenario("paper-consistent", method="ie", alpha=12.0, solver="newton", tolerance=2e-3, warn=False)
    assert looser.status == "ok" and looser.warnings == () and looser.params["tolerance"]["linear"] == 2e-3
    assert run_scenario("paper-consistent", method="it", alpha=5.0).status == "ok"  # the paper's good case


def test_implicit_trapezoid_beats_euler_in_singular_directions_on_consistent_path() -> None:
    """Fig. 1's claim, checked on the paper-consistent reading where the feed-forward is exact."""
    errors = {}
    for method in ("ee", "it"):
        result = run_scenario("paper-consistent", method=method, alpha=5.0)
        errors[method] = result.max_error_norm
    assert errors["it"] < errors["ee"]


def test_result_records_parameters_and_provenance() -> None:
    result = run_paper("theta", 7.5, iterations="tol:1e-9,cap:80")
    params = result.params
    assert params["method"] == "theta" and params["theta"] == 0.35 and params["weight"] == 0.35
    assert params["alpha"] == 7.5 and params["dt"] == 0.1 and params["n_steps"] == 30
    assert params["robot"] == "elbow3r" and params["frame"] == "ee" and params["task"] == "position"
    assert params["scenario"] == "paper" and params["solver"] == "fixed-point"
    assert params["iterations"] == "tol:1e-09,cap:80"
    np.testing.assert_allclose(params["q0"], [0, 0, math.pi / 2])
    meta = result.meta
    assert meta["clik_pin_version"] == clik_pin.__version__
    assert meta["created"].endswith("+00:00")
    urdf = clik_pin.robot.bundled_urdf_path()
    import hashlib

    assert meta["robot"]["urdf_sha256"] == hashlib.sha256(urdf.read_bytes()).hexdigest()


def test_redundant_panda_tracks_a_short_line() -> None:
    """Panda reduced to its 7 arm joints (a pin.Model from the caller), position of panda_hand."""
    full = load_robot("panda").model
    fingers = [full.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, fingers, pin.neutral(full))
    assert model.nq == 7
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # [rad], the ready pose
    data = model.createData()
    start = PositionTask(model, "panda_hand").value(data, q0)
    displacement = np.array([0.1, -0.15, 0.05])  # [m]
    path = straight_line(start, displacement, 40, 0.01)
    for method in ("ee", "it"):
        result = clik_pin.run(model, "panda_hand", path, q0, method=method, alpha=20.0)
        assert not result.diverged and result.all_converged
        assert result.max_error_norm < 1e-3 * np.linalg.norm(displacement) * 10  # < 1 % of the line
        np.testing.assert_allclose(result.x[-1], start + displacement, rtol=0, atol=1e-3)
        assert result.params["robot"] == "<pin.Model>"


def test_scenario_warnings_point_at_the_caller():
    """A run's ClikWarnings name the line that called run_scenario (or run), not clik_pin's internals."""
    import warnings

    from clik_pin.exceptions import ClikWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ClikWarning)
        run_scenario("paper", method="ie", alpha=12.0)
    assert caught and {entry.filename for entry in caught} == {__file__}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ClikWarning)
        run_scenario("paper", method="ie", alpha=12.0, warn=False)  # warn=False is silent
