"""Tests of clik_pin.study.theorem1 against finite differences and the theorem's algebra."""

from __future__ import annotations

import math

import numpy as np
import pytest

import clik_pin
from clik_pin.paper.margins import margins
from clik_pin.paper.sweep import evaluate_point, grid, sweep
from clik_pin.study.theorem1 import inf_norm, run_bound
from clik_pin.law import ClikLaw
from clik_pin.robot import load_robot
from clik_pin.paper.scenarios import get_scenario
from clik_pin.tasks import make_task
from clik_pin.paper import run_scenario

FD_STEP = 1e-6  # [rad] central differences
FD_TOL = 1e-6  # central differences of smooth kinematics: O(h²) + O(ε/h) ≈ 1e-10, with margin


def _law(scenario: str, alpha: float) -> ClikLaw:
    chosen = get_scenario(scenario)
    robot = load_robot(chosen.robot)
    return ClikLaw(make_task(chosen.task, robot.model, chosen.frame), chosen.path, alpha)


def test_inf_norm_is_the_largest_row_sum() -> None:
    assert inf_norm(np.array([[1.0, -2.0], [0.5, 0.5]])) == 3.0


def test_nu_matches_finite_differences_of_the_jacobian() -> None:
    law = _law("paper", 5.0)
    result = run_scenario("paper", method="it", alpha=5.0)
    quantities = run_bound(result, law)
    nu = 0.0
    for q in result.q:
        for i in range(3):
            step = np.zeros(3)
            step[i] = FD_STEP
            plus = law.task.kinematics(law.data, q + step)[1]
            minus = law.task.kinematics(law.data, q - step)[1]
            nu = max(nu, inf_norm((plus - minus) / (2 * FD_STEP)))
    assert quantities.nu == pytest.approx(nu, abs=FD_TOL)


def test_map_derivative_matches_finite_differences() -> None:
    """ρ and ‖·‖∞ of eq. (26)'s D against D from differencing Δθ(θ) = J#(θ) t(θ, k+1)."""
    alpha = 8.0
    law = _law("paper-consistent", alpha)
    result = run_scenario("paper-consistent", method="ie", alpha=alpha)
    quantities = run_bound(result, law)
    k = 10
    q = result.q[k + 1]
    columns = []
    for i in range(3):
        step = np.zeros(3)
        step[i] = FD_STEP
        plus = law.velocity(law.evaluate(q + step), k + 1)
        minus = law.velocity(law.evaluate(q - step), k + 1)
        columns.append((plus - minus) / (2 * FD_STEP))
    derivative = np.column_stack(columns)
    assert quantities.derivative_norm[k] == pytest.approx(inf_norm(derivative), abs=1e-4)
    assert quantities.derivative_radius[k] == pytest.approx(
        float(np.max(np.abs(np.linalg.eigvals(derivative)))), abs=1e-4
    )


def test_bound_is_the_formula_of_eq_46() -> None:
    law = _law("paper", 3.0)
    result = run_scenario("paper", method="theta", theta=0.65, alpha=3.0)
    q = run_bound(result, law)
    assert q.bound(0.65) == pytest.approx(1 / (0.1 * 0.65) - 3 * q.nu * q.eta * q.dtheta_next)
    assert q.bound(1.0) == pytest.approx(10.0 - 3 * q.nu * q.eta * q.dtheta_next)
    assert q.bound(0.0) == math.inf


def test_contraction_factor_is_close_to_ts_theta_alpha() -> None:
    """Eq. (32): ‖∂φ‖ ≈ T_s ϑ (α + nνη‖Δθ‖); the spectral radius is near T_s ϑ α."""
    row = evaluate_point(grid(["it"], [10.0], scenarios=["paper"])[0])
    assert 0.5 <= row["spectral_radius"] < 0.5 * (1 + 0.1)
    assert row["lipschitz"] <= 0.1 * 0.5 * (10.0 + 3 * row["nu"] * row["eta"] * row["dtheta_next"])


def test_theorem1_lies_below_the_contraction_loss() -> None:
    """On a coarse grid through both margins of IE, the bound fails no later than contraction."""
    points = grid(["ie"], [0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 9.5, 10.0, 10.5], scenarios=["paper"])
    rows = sweep(points, executor=None)
    entry = margins(rows)["ie"]
    assert entry["theorem1"] is not None and entry["contraction"] is not None
    assert entry["theorem1"] <= entry["contraction"]
    assert entry["theorem1_le_contraction"] is True
