"""Tests of clik_pin.study.theorem1 against finite differences and the theorem's algebra."""

from __future__ import annotations

import math

import numpy as np
import pytest

import clik_pin
from clik_pin.reference.law import ClikLaw
from clik_pin.paper import run_scenario
from clik_pin.paper.margins import margins
from clik_pin.paper.scenarios import get_scenario
from clik_pin.paper.sweep import evaluate_point, grid, sweep
from clik_pin.robot import load_robot
from clik_pin.study.theorem1 import inf_norm, run_bound
from clik_pin.tasks import make_task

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
    quantities = run_bound(result, law.spec)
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
    quantities = run_bound(result, law.spec)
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
    q = run_bound(result, law.spec)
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


# ------------------------------------------------------------------ the compiled core's run_bound


def _bounds_on_both(result, law):
    from clik_pin import reference

    return reference.run_bound(result, law), run_bound(result, law.spec)


def _assert_same_bound(python, core) -> None:
    for name in ("eta", "nu", "dtheta_next"):
        assert getattr(core, name) == pytest.approx(getattr(python, name), rel=1e-12, abs=0), name
    np.testing.assert_allclose(core.derivative_norm, python.derivative_norm, rtol=1e-12, atol=0, equal_nan=True)
    # eigenvalues (LAPACK against Eigen) of a 3×3 non-symmetric matrix: agreement to round-off of ρ
    np.testing.assert_allclose(core.derivative_radius, python.derivative_radius, rtol=1e-9, atol=0, equal_nan=True)


@pytest.mark.parametrize(("scenario", "method", "alpha"), [("paper", "it", 5.0), ("paper-consistent", "ie", 8.0),
                                                            ("paper-consistent", "it", 30.0), ("paper", "ee", 40.0)])
def test_the_core_gives_the_python_bound_on_the_paper_arm(scenario, method, alpha) -> None:
    """Stable and unstable runs (the last two diverge or go singular, making η or ‖Δθ‖ infinite)."""
    law = _law(scenario, alpha)
    result = run_scenario(scenario, method=method, alpha=alpha, on_singular="stop", warn=False)
    python, core = _bounds_on_both(result, law)
    assert np.isfinite(python.derivative_radius).any()
    _assert_same_bound(python, core)


@pytest.mark.parametrize(("kind", "mask", "inverse"), [("position", None, None), ("pose", None, None),
                                                       ("pose", (1, 1, 1, 1, 1, 0), None), ("position", None, "damped")])
def test_the_core_gives_the_python_bound_on_panda(kind, mask, inverse) -> None:
    """A wide J (the null-space term of ∂J#), a masked pose and a damped inverse (no exact D: NaN)."""
    from clik_pin.inverse import DampedLeastSquares
    from clik_pin.paths import geodesic, offset_target

    panda = load_robot("panda")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])
    task = make_task(kind, panda.model, "panda_hand", mask=mask)
    x0 = task.value(panda.model.createData(), q0)
    target = offset_target(kind, x0, [0.05, 0.0, -0.05], [0, 0, 20] if kind == "pose" else [0, 0, 0])
    path = geodesic(x0, target, 20, 0.01, ops=task)
    inverse_obj = DampedLeastSquares(0.05) if inverse == "damped" else None
    result = clik_pin.run(panda, "panda_hand", path, q0, task=task, method="it", limits=False, inverse=inverse_obj,
                          warn=False)
    python, core = _bounds_on_both(result, ClikLaw(task, path, 5.0, inverse=inverse_obj))
    if inverse or mask:
        assert np.isnan(python.derivative_radius).all()
    _assert_same_bound(python, core)
