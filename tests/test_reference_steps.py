"""The plain reference's update law and Algorithm 1 against closed-form truths, and its plainness.

What ``tests/test_fast_paths.py`` checked that is not about a fast path: the update law (11) of an
implicit step, Algorithm 1 reaching the analytic implicit step of a linear law with the contraction
factor of eq. (32), a non-finite alteration stopping the iteration, and the layout of the position
task's ∂J/∂θ_i. The core's one step of each method and solver is held to the reference in
``tests/test_core_components.py``.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import Kinematics, LinearLaw

from clik_pin.integrators import FixedPoint, IterationRule, VectorSpace
from clik_pin.reference.integrator import ImplicitProblem, solve, update_law

PACKAGE = Path(__file__).resolve().parents[1] / "clik_pin"
#: The modules of the plain reference (docs/core.md, "The plain reference").
REFERENCE_MODULES = sorted((PACKAGE / "reference").glob("*.py"))


def make_problem(law: LinearLaw, q_k: np.ndarray, weight: float, dt: float) -> ImplicitProblem:
    dq_k = law.velocity(law.evaluate(q_k), 0)
    guess = update_law(VectorSpace(q_k.size), q_k, dt, weight, dq_k, dq_k)
    return ImplicitProblem(law=law, space=VectorSpace(q_k.size), dt=dt, weight=weight, k=0, q_k=q_k, dq_k=dq_k,
                           q_guess=guess, evaluations=1)


@pytest.mark.parametrize("weight", [0.0, 0.3, 0.5, 1.0])
def test_the_implicit_step_update_is_the_update_law(weight: float) -> None:
    rng = np.random.default_rng(3)
    problem = make_problem(LinearLaw(2.0), rng.normal(size=5), weight, 0.1)
    for _ in range(3):
        dq_next = rng.normal(size=5)
        expected = update_law(problem.space, problem.q_k, problem.dt, weight, problem.dq_k, dq_next)
        np.testing.assert_array_equal(problem.update(dq_next), expected)
        # eq. (11) with ψ of eq. (44), written out
        by_hand = problem.q_k + problem.dt * ((1.0 - weight) * problem.dq_k + weight * dq_next)
        np.testing.assert_allclose(problem.update(dq_next), by_hand, rtol=0, atol=1e-15)


@pytest.mark.parametrize("weight", [0.5, 1.0])
def test_fixed_point_reaches_analytic_implicit_step(weight: float) -> None:
    a, dt, q_k = 3.0, 0.1, np.array([1.0, -2.0, 0.5])
    record = solve(FixedPoint(IterationRule.tolerance(1e-14)), make_problem(LinearLaw(a), q_k, weight, dt))
    # θ⁺ = θ + T_s((1−ϑ)(−aθ) + ϑ(−aθ⁺))  ⇒  θ⁺ = θ(1 − (1−ϑ)aT_s) / (1 + ϑaT_s)
    expected = q_k * (1.0 - (1.0 - weight) * a * dt) / (1.0 + weight * a * dt)
    np.testing.assert_allclose(record.q, expected, rtol=1e-12)
    assert record.converged
    assert record.ratio == pytest.approx(weight * a * dt, rel=1e-2)  # the contraction factor, eq. (32)
    assert record.alteration <= 1e-14


class NonFiniteLaw(LinearLaw):
    """A law whose velocity turns non-finite, at one coordinate, after the first evaluation."""

    def __init__(self, bad: np.ndarray) -> None:
        super().__init__(1.0)
        self.bad = bad

    def velocity(self, kinematics: Kinematics, k: int) -> np.ndarray:
        return self.bad if self.evaluations > 1 else np.ones(self.bad.size)


@pytest.mark.parametrize(
    "bad", [[1.0, math.nan], [math.nan, 1.0], [math.inf, 1.0], [1.0, -math.inf, math.nan], [math.inf, -math.inf]]
)
def test_fixed_point_stops_on_non_finite_alteration(bad: list[float]) -> None:
    """The alteration ‖·‖∞ keeps a NaN wherever it is (Python's max would skip one not first)."""
    law = NonFiniteLaw(np.array(bad))
    problem = make_problem(law, np.zeros(len(bad)), 0.5, 0.1)
    record = solve(FixedPoint(IterationRule.fixed(10)), problem)
    assert record.iterations == 1
    assert not math.isfinite(record.alteration) and not record.converged
    change = problem.q_guess - record.q
    assert math.isnan(record.alteration) == bool(np.any(np.isnan(change)))


@pytest.mark.parametrize("engine", ["core", "reference"])
@pytest.mark.parametrize("robot_name, frame", [("elbow3r", "ee"), ("panda", "panda_hand")])
def test_position_jacobian_derivatives_layout(robot_name: str, frame: str, engine: str) -> None:
    # [i] must be ∂J/∂θ_i: compare with central finite differences of the task Jacobian, on the
    # task's own methods (the core's) and on the reference's
    from clik_pin.reference import tasks as plain
    from clik_pin.robot import load_robot
    from clik_pin.tasks import make_task

    robot = load_robot(robot_name)
    task = make_task("position", robot.model, frame)
    data = robot.model.createData()
    kinematics = task.kinematics if engine == "core" else lambda data, q: plain.kinematics(task, data, q)
    derivatives_of = task.jacobian_derivatives if engine == "core" else \
        lambda data, q: plain.jacobian_derivatives(task, data, q)
    q = pin.neutral(robot.model) + 0.3
    derivatives = derivatives_of(data, q)
    assert derivatives.shape == (robot.model.nv, 3, robot.model.nv) and derivatives.flags.c_contiguous
    step = 1e-6
    for i in range(robot.model.nv):
        dq = np.zeros(robot.model.nv)
        dq[i] = step
        plus = kinematics(data, pin.integrate(robot.model, q, dq))[1].copy()
        minus = kinematics(data, pin.integrate(robot.model, q, -dq))[1].copy()
        np.testing.assert_allclose(derivatives[i], (plus - minus) / (2 * step), atol=1e-7)


def test_the_reference_does_its_arithmetic_in_numpy() -> None:
    """No numerics on Python floats through ``tolist()`` (only ``describe``'s JSON uses it), no Cramer helpers."""
    found = []
    for path in REFERENCE_MODULES:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for function in ast.walk(tree):
            if not isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            if function.name in ("_small_gram", "_solve_small", "max_abs"):
                found.append(f"{path.name}: {function.name}")
            if function.name == "describe":
                continue
            for node in ast.walk(function):
                if isinstance(node, ast.Attribute) and node.attr == "tolist":
                    found.append(f"{path.name}:{node.lineno} in {function.name}: tolist()")
    assert not found, found
