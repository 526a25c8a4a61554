"""Property-based tests (hypothesis) on random serial arms built by the screw-axis builder.

Random arms: 2 to 7 joints (mostly revolute, some prismatic) with random unit axes through
points along a random chain of links; the URDF is written to a temporary folder and loaded
like a user's file. Random reachable straight paths start at f(q0) with a small displacement;
α, T_s, ϑ and the method are random too. Properties:

- every run returns a Result whose values are finite up to its stop step, or raises one of the
  package's own exceptions (ClikError), never anything else;
- save then load gives an equal result;
- ϑ = 0 gives EE's trajectory and ϑ = 1 IE's.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import clik_pin
from clik_pin import ClikError, PositionTask, load_robot, straight_line
from clik_pin.integrators import METHOD_NAMES
from clik_pin.tools.screw import ScrewArm, ScrewJoint, write_urdf

settings.register_profile(
    "clik_pin",
    max_examples=40,
    deadline=None,
    derandomize=True,  # the same examples on every machine: CI is reproducible
    suppress_health_check=[HealthCheck.too_slow],
)
PROFILE = settings.get_profile("clik_pin")


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


@st.composite
def arms(draw) -> ScrewArm:
    n = draw(st.sampled_from((3, 4, 5, 6, 7, 2)))  # 2 joints < task dimension 3: always an error
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    joints, point = [], np.zeros(3)
    for i in range(n):
        axis = _unit(rng.normal(size=3))
        kind = "prismatic" if rng.random() < 0.15 else "revolute"
        joints.append(ScrewJoint(f"j{i}", tuple(axis), tuple(point), kind=kind))
        point = point + rng.uniform(0.1, 1.0) * _unit(rng.normal(size=3))
    return ScrewArm(joints=tuple(joints), home_ee=tuple(point))


@st.composite
def runs(draw) -> dict:
    method = draw(st.sampled_from(METHOD_NAMES))
    return {
        "arm": draw(arms()),
        "q0_seed": draw(st.integers(0, 2**32 - 1)),
        "method": method,
        "theta": draw(st.floats(0.0, 1.0)) if method == "theta" else None,
        "alpha": draw(st.floats(0.0, 40.0)),
        "dt": draw(st.floats(0.005, 0.3)),
        "n_steps": draw(st.integers(1, 12)),
        "size": draw(st.floats(0.0, 0.1)),
        "iterations": draw(st.sampled_from(["paper", "3", "tol:1e-10,cap:60"])),
        "on_singular": draw(st.sampled_from(["raise", "stop"])),
    }


def setup(case: dict, folder: Path):
    robot = load_robot(write_urdf(case["arm"], folder / "arm.urdf", name="random_arm"))
    rng = np.random.default_rng(case["q0_seed"])
    q0 = rng.uniform(-1.0, 1.0, size=robot.model.nq)
    start = PositionTask(robot.model, "ee").value(robot.model.createData(), q0)
    path = straight_line(start, case["size"] * _unit(rng.normal(size=3)), case["n_steps"], case["dt"])
    return robot, q0, path


def run_case(case: dict, robot, q0, path, **override) -> clik_pin.Result:
    args = {key: case[key] for key in ("method", "theta", "alpha", "iterations", "on_singular")}
    args.update(override)
    return clik_pin.run(robot, "ee", path, q0, **args)


def check_result(result: clik_pin.Result, n_steps: int) -> None:
    assert isinstance(result, clik_pin.Result)
    kept = result.q.shape[0]
    assert 1 <= kept <= n_steps + 1
    for name in ("t", "x", "x_desired", "error"):
        assert getattr(result, name).shape[0] == kept
    for name in ("iterations", "converged", "alteration", "ratio", "evaluations", "residual"):
        assert getattr(result, name).shape == (kept - 1,)
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.x)) and np.all(np.isfinite(result.error))
    if result.diverged:
        assert result.stop_reason and result.stop_step is not None and result.stop_step <= kept
    else:
        assert kept == n_steps + 1 and result.stop_step is None and result.stop_reason == ""


#: Outcomes of the drawn cases of the property below ("raised", "diverged", "completed").
OUTCOMES: Counter[str] = Counter()
#: At least this share of the drawn cases must reach the algorithm (not stop at a refused input).
MIN_REACHED = 0.5


@PROFILE
@given(runs())
def _finite_result_or_clik_error(case: dict) -> None:
    with tempfile.TemporaryDirectory() as folder:
        robot, q0, path = setup(case, Path(folder))
        try:
            result = run_case(case, robot, q0, path)
        except ClikError as error:
            event(f"raised {type(error).__name__}: {str(error)[:40]}")
            OUTCOMES["raised"] += 1
            return
        outcome = "diverged" if result.diverged else "completed"
        event(outcome)
        OUTCOMES[outcome] += 1
        check_result(result, path.n_steps)
        loaded = clik_pin.load(result.save(Path(folder) / "result.npz"))
        assert loaded.equals(result)


def test_run_returns_finite_result_or_raises_clik_error() -> None:
    """The property over random arms, and enough of its cases reach the algorithm to mean something."""
    OUTCOMES.clear()
    _finite_result_or_clik_error()
    drawn = sum(OUTCOMES.values())
    reached = OUTCOMES["completed"] + OUTCOMES["diverged"]
    assert drawn > 0 and reached >= MIN_REACHED * drawn, dict(OUTCOMES)


@PROFILE
@given(runs(), st.sampled_from([(0.0, "ee"), (1.0, "ie")]))
def test_theta_end_points_equal_euler_methods(case: dict, pair: tuple[float, str]) -> None:
    weight, twin = pair
    with tempfile.TemporaryDirectory() as folder:
        robot, q0, path = setup(case, Path(folder))
        outcomes = []
        for method, theta in (("theta", weight), (twin, None)):
            try:
                outcomes.append(run_case(case, robot, q0, path, method=method, theta=theta, on_singular="stop"))
            except ClikError as error:
                outcomes.append(type(error))
    theta_run, twin_run = outcomes
    if not isinstance(twin_run, clik_pin.Result):
        assert theta_run == twin_run  # the same error class for the same bad input
        return
    assert isinstance(theta_run, clik_pin.Result)
    if weight == 0.0 and theta_run.q.shape != twin_run.q.shape:
        # ϑ = 0 runs the (idle) iteration and so evaluates J at θ[k+1], which EE does not do
        # at its last step: only a singular J exactly there may end it one step earlier.
        assert "singular" in theta_run.stop_reason
        return
    np.testing.assert_allclose(theta_run.q, twin_run.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(theta_run.error, twin_run.error, rtol=0, atol=1e-12)
    assert theta_run.diverged == twin_run.diverged and theta_run.stop_step == twin_run.stop_step
