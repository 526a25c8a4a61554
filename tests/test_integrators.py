"""The integration methods on the scalar linear test problem, against closed forms.

The test problem is f(θ) = θ, J = 1, so the CLIK law (eqs. 8-9) is the linear ODE
Δθ = Δx_d[k] + α (x_d[k] − θ). With x_d ≡ 0 and c = T_s·α every method is a linear map
θ[k+1] = g·θ[k] whose factor g follows from the update law (43) by hand:

- EE (eq. 5): g = 1 − c.
- ET (eq. 39, Algorithm 1 step 1 only): eq. (13) evaluates Δθ[k+1] at θ[k] with the path at
  k+1; for a constant path that equals Δθ[k], so ET is EE: g = 1 − c. On a moving path ET
  adds the feed-forward of step k+1, θ⁺ = (1 − c)θ + T_s/2·(Δx_d[k] + Δx_d[k+1]) +
  c/2·(x_d[k] + x_d[k+1]), which differs from Heun's method (that evaluates at the EE point).
- ϑ-method solved exactly: g = (1 − (1−ϑ)c) / (1 + ϑc), i.e. IE 1/(1+c), IT (1−c/2)/(1+c/2).
- Algorithm 1 starts at θ̃⁽⁰⁾ = (1 − c)θ (eqs. 12-13 into 11) and each iteration maps the
  error to the fixed point θ* by −ϑc, so after M iterations θ̃⁽ᴹ⁾ = θ* + (−ϑc)ᴹ(θ̃⁽⁰⁾ − θ*),
  the alteration is (ϑc)ᴹ⁻¹(1 + ϑc)|θ̃⁽⁰⁾ − θ*| and the ratio of alterations is ϑc: the
  iteration diverges when T_sϑα > 1 (Theorem 1 with ν = 0, eq. 46).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import clik_pin
from clik_pin.integrators import METHOD_NAMES, FixedPoint, IterationRule, VectorSpace, get_method
from clik_pin.reference.integrator import Integrator
from clik_pin.paper import run_scenario
from conftest import LinearLaw, resting_law

DT = 0.1  # [s]
ROUND_OFF = 1e-13  # relative: a few dozen flops on O(1) numbers
RATIO_TOL = 1e-7  # ratio of alterations that are ~1e-6 and larger, so ~1e-10 relative noise
THETA_FOR_THETA_METHOD = 0.3


def make_method(name: str):
    return get_method(name, THETA_FOR_THETA_METHOD if name == "theta" else None)


def integrator(name: str, law: LinearLaw, rule: str | int = "tol:1e-15,cap:500", dt: float = DT) -> Integrator:
    return Integrator(make_method(name), law, VectorSpace(1), dt, solver=FixedPoint(rule))


def exact_factor(name: str, c: float) -> float:
    """Per-step factor g of the converged method (see the module docstring)."""
    if name in ("ee", "et"):
        return 1.0 - c
    weight = make_method(name).weight
    return (1.0 - (1.0 - weight) * c) / (1.0 + weight * c)


def iterate_steps(stepper: Integrator, q0: float, n: int) -> list:
    q, records = np.array([q0]), []
    for k in range(n):
        record = stepper.step(q, k)
        records.append(record)
        q = record.q
    return records


@pytest.mark.parametrize("name", METHOD_NAMES)
@pytest.mark.parametrize("alpha", [0.5, 3.0, 8.0])
def test_converged_error_factor_per_step(name: str, alpha: float) -> None:
    law = resting_law(alpha)
    records = iterate_steps(integrator(name, law), 1.0, 6)
    g = exact_factor(name, DT * alpha)
    for k, record in enumerate(records, start=1):
        np.testing.assert_allclose(record.q, [g**k], rtol=ROUND_OFF * k, atol=1e-300)
        assert record.converged


def test_factors_are_the_textbook_ones() -> None:
    """The formula used above gives the issue's IE and IT factors."""
    c = DT * 4.0
    assert exact_factor("ie", c) == pytest.approx(1.0 / (1.0 + c), rel=1e-15)
    assert exact_factor("it", c) == pytest.approx((1.0 - c / 2) / (1.0 + c / 2), rel=1e-15)
    assert exact_factor("ee", c) == pytest.approx(1.0 - c, rel=1e-15)


def test_explicit_trapezoid_uses_eq13_at_theta_k() -> None:
    """ET on a moving path: Δθ[k+1] from θ[k] with the path at k+1 (eq. 13), not Heun."""
    alpha, n = 4.0, 6
    rng = np.random.default_rng(39)
    x_d = rng.normal(size=n + 1)
    dx_d = rng.normal(size=n + 1)
    law = LinearLaw(alpha, x_d, dx_d)
    c = DT * alpha
    q = 0.7
    for k, record in enumerate(iterate_steps(integrator("et", law), q, n)):
        expected = (1 - c) * q + DT / 2 * (dx_d[k] + dx_d[k + 1]) + c / 2 * (x_d[k] + x_d[k + 1])
        q_ee = q + DT * (dx_d[k] + alpha * (x_d[k] - q))
        heun = q + DT / 2 * (dx_d[k] + alpha * (x_d[k] - q) + dx_d[k + 1] + alpha * (x_d[k + 1] - q_ee))
        np.testing.assert_allclose(record.q, [expected], rtol=ROUND_OFF, atol=ROUND_OFF)
        assert abs(expected - heun) > 1e-3  # the test can tell the two apart
        assert record.iterations == 0 and record.evaluations == 1
        q = expected


@pytest.mark.parametrize("name", ["ie", "it", "theta"])
@pytest.mark.parametrize("count", [1, 2, 5])
def test_fixed_count_iteration_matches_closed_form(name: str, count: int) -> None:
    """M iterations of Algorithm 1: θ̃⁽ᴹ⁾, the alteration and the ratio in closed form."""
    alpha = 6.0
    c, weight = DT * alpha, make_method(name).weight
    q = 1.3
    law = resting_law(alpha)
    record = integrator(name, law, rule=count).step(np.array([q]), 0)
    fixed = exact_factor(name, c) * q
    start = (1.0 - c) * q  # eqs. (12)-(13) into (11)
    expected = fixed + (-weight * c) ** count * (start - fixed)
    np.testing.assert_allclose(record.q, [expected], rtol=ROUND_OFF, atol=0)
    assert record.iterations == count
    alteration = (weight * c) ** (count - 1) * (1.0 + weight * c) * abs(start - fixed)
    assert record.alteration == pytest.approx(alteration, rel=1e-12)
    if count >= 2:
        assert record.ratio == pytest.approx(weight * c, rel=RATIO_TOL)
    else:
        assert math.isnan(record.ratio)
    assert record.evaluations == 1 + count
    assert law.evaluations == 1 + count


def test_paper_iteration_count_is_eq52() -> None:
    for alpha in (0.0, 1.0, 2.3, 9.3):
        law = resting_law(alpha)
        record = integrator("ie", law, rule="paper").step(np.array([1.0]), 0)
        assert record.iterations == math.floor(5 * (1 + alpha))


@pytest.mark.parametrize(("name", "alpha"), [("ie", 15.0), ("ie", 11.0), ("theta", 40.0), ("it", 25.0)])
def test_iteration_diverges_when_contraction_factor_exceeds_one(name: str, alpha: float) -> None:
    """T_s·ϑ·α > 1: alterations grow by T_s·ϑ·α per iteration, the step is not converged."""
    weight = make_method(name).weight
    factor = DT * weight * alpha
    assert factor > 1.0
    law = resting_law(alpha)
    record = integrator(name, law, rule="tol:1e-10,cap:40").step(np.array([1.0]), 0)
    assert not record.converged
    assert record.iterations == 40
    assert record.ratio == pytest.approx(factor, rel=RATIO_TOL)
    fixed = exact_factor(name, DT * alpha)
    start_gap = abs(1.0 - DT * alpha - fixed)
    assert abs(record.q[0] - fixed) == pytest.approx(factor**40 * start_gap, rel=1e-9)  # pushed away from θ*


@pytest.mark.parametrize(("name", "alpha"), [("ie", 9.0), ("it", 15.0), ("theta", 30.0)])
def test_iteration_converges_below_the_bound(name: str, alpha: float) -> None:
    weight = make_method(name).weight
    assert DT * weight * alpha < 1.0
    record = integrator(name, resting_law(alpha), rule="tol:1e-12,cap:2000").step(np.array([1.0]), 0)
    assert record.converged
    assert record.ratio == pytest.approx(DT * weight * alpha, rel=1e-3)  # last alterations ~1e-12
    np.testing.assert_allclose(record.q, [exact_factor(name, DT * alpha)], rtol=1e-10)


@pytest.mark.parametrize("alpha", [0.2, 1.5, 3.0])
def test_tolerance_stops_early_when_alpha_is_small(alpha: float) -> None:
    """Algorithm 1 step 4: stop at the first m with alteration ≤ tol, before eq. (52)'s M."""
    tol, q = 1e-8, 1.0
    c = DT * alpha
    for name in ("ie", "it"):
        weight = make_method(name).weight
        fixed = exact_factor(name, c) * q
        gap = abs((1.0 - c) * q - fixed)
        alterations = [(weight * c) ** (m - 1) * (1.0 + weight * c) * gap for m in range(1, 200)]
        expected = next(m for m, a in enumerate(alterations, start=1) if a <= tol)
        assert not math.isclose(alterations[expected - 1], tol, rel_tol=1e-3)  # not a coin toss
        record = integrator(name, resting_law(alpha), rule=f"tol:{tol},cap:1000").step(np.array([q]), 0)
        assert record.converged
        assert record.iterations == expected
        assert record.iterations < math.floor(5 * (1 + alpha))
        assert record.alteration <= tol


@pytest.mark.parametrize(("weight", "twin"), [(0.0, "ee"), (0.5, "it"), (1.0, "ie")])
def test_theta_method_special_cases_on_linear_problem(weight: float, twin: str) -> None:
    rng = np.random.default_rng(43)
    x_d, dx_d = rng.normal(size=9), rng.normal(size=9)
    runs = []
    for method in (get_method("theta", weight), get_method(twin)):
        law = LinearLaw(5.0, x_d, dx_d)
        stepper = Integrator(method, law, VectorSpace(1), DT, solver=FixedPoint("paper"))
        runs.append(np.array([r.q[0] for r in iterate_steps(stepper, 0.4, 8)]))
    np.testing.assert_allclose(runs[0], runs[1], rtol=ROUND_OFF, atol=ROUND_OFF)


@pytest.mark.parametrize(("weight", "twin"), [(0.0, "ee"), (0.5, "it"), (1.0, "ie")])
@pytest.mark.parametrize("alpha", [5.0, 12.0])
def test_theta_method_special_cases_on_paper_scenario(weight: float, twin: str, alpha: float) -> None:
    theta_run = run_scenario("paper", method="theta", theta=weight)
    twin_run = run_scenario("paper", method=twin)
    np.testing.assert_allclose(theta_run.q, twin_run.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(theta_run.error, twin_run.error, rtol=0, atol=1e-12)


def test_tolerance_rule_on_paper_scenario_stops_before_eq52() -> None:
    alpha = 1.0
    result = run_scenario("paper", method="it", alpha=alpha, iterations="tol:1e-10,cap:100")
    assert result.all_converged
    assert np.all(result.iterations >= 1)
    assert np.all(result.iterations < math.floor(5 * (1 + alpha)))
    assert np.all(result.alteration <= 1e-10)


def test_observed_ratio_estimates_theorem1_factor_on_paper_scenario() -> None:
    """On the arm ν·η·‖Δθ‖ is small, so the ratio of alterations is close to T_s·ϑ·α (eq. 32)."""
    alpha = 5.0
    for name, weight in (("ie", 1.0), ("it", 0.5)):
        result = run_scenario("paper", method=name, alpha=alpha, iterations="tol:1e-11,cap:200")
        ratio = result.ratio[np.isfinite(result.ratio)]
        assert ratio.size > 0.8 * result.n_steps
        np.testing.assert_allclose(np.median(ratio), DT * weight * alpha, rtol=0.1)
        assert np.all(ratio < 1.0)


def test_iteration_rule_parse_forms() -> None:
    assert IterationRule.parse("paper").budget(2.0) == (15, None)
    assert IterationRule.parse("30").budget(2.0) == (30, None)
    assert IterationRule.parse(7).budget(100.0) == (7, None)
    assert IterationRule.parse("tol:1e-9,cap:50").budget(2.0) == (50, 1e-9)
    assert IterationRule.parse(IterationRule.parse("tol:1e-9").label).budget(0.0) == IterationRule.parse("tol:1e-9").budget(0.0)
