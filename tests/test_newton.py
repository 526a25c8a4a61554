"""Tests of the Newton and quasi-Newton implicit solvers and of the law derivative (eq. 26).

Independent truths: the closed-form implicit-Euler factor 1/(1 + T_sα) of a scalar linear
law; finite differences of the law for its derivative; Algorithm 1 run to a tight tolerance
where it is a contraction (α = 5, Theorem 1); and a problem whose implicit equation has no
root, for failure reporting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.cli import main as cli_main
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import (
    SOLVERS,
    FixedPoint,
    Newton,
    PinocchioSpace,
    QuasiNewton,
    VectorSpace,
    get_method,
    make_solver,
)
from clik_pin.reference.integrator import Integrator
from clik_pin.reference.law import ClikLaw
from clik_pin.paths import DesiredPath, straight_line
from clik_pin.tools.screw import ScrewArm, ScrewJoint, elbow3r_arm, ur5_arm, urdf_string
from clik_pin.tasks import make_task
from clik_pin.paper import get_scenario, run_scenario
from conftest import Kinematics, LinearLaw

DT = 0.1  # [s], the paper's T_s
ROUND_OFF = 1e-14  # relative: a handful of ulps of the closed form
AGREE_TOL = 1e-9  # [rad], the agreement between solvers at α = 5
FD_STEP = 1e-6  # [rad] central differences
FD_TOL = 1e-6  # O(h²)·‖∂³f‖ + O(eps/h)·‖Δθ‖ ~ 1e-9 here; generous
TIGHT = "tol:1e-14,cap:2000"  # Algorithm 1 to round-off (contraction factor ~0.5 at α = 5)


# -- an analytic scalar law on ℝ (f(θ) = θ, J = 1) -----------------------------------------


class RootlessLaw(LinearLaw):
    """Δθ(z) = (z − 1 − z²)/T_s: implicit Euler from θ[k] = 0 gives R(z) = 1 + z², no real root."""

    def velocity(self, kinematics: Kinematics, k: int) -> np.ndarray:
        z = kinematics.x
        return (z - 1.0 - z**2) / DT

    def velocity_jacobian(self, kinematics, dtheta, k=None, *, exact=True, jacobian_derivatives=None):  # noqa: ANN001
        return np.atleast_2d((1.0 - 2.0 * kinematics.x) / DT)


@pytest.mark.parametrize("alpha", [1.0, 1e2, 1e4])
def test_newton_ie_scalar_linear_factor_is_exact(alpha: float) -> None:
    theta0 = np.array([0.7])
    law = LinearLaw(alpha)
    integrator = Integrator(get_method("ie"), law, VectorSpace(1), DT, solver=Newton())
    step = integrator.step(theta0, 0)
    np.testing.assert_allclose(step.q, theta0 / (1.0 + DT * alpha), rtol=ROUND_OFF, atol=0.0)
    assert step.converged
    assert step.iterations <= 2


def test_quasi_newton_is_exact_on_the_linear_problem() -> None:
    # With ∂J = 0 the quasi-Newton derivative is exact, so it too needs one step.
    alpha, theta0 = 1e4, np.array([-0.3])
    integrator = Integrator(get_method("ie"), LinearLaw(alpha), VectorSpace(1), DT, solver=QuasiNewton())
    step = integrator.step(theta0, 0)
    np.testing.assert_allclose(step.q, theta0 / (1.0 + DT * alpha), rtol=ROUND_OFF, atol=0.0)
    assert step.converged and step.iterations <= 2


def test_fixed_point_diverges_where_newton_does_not() -> None:
    # The contrast the issue is about: T_sα = 1000 ≫ 1 breaks Algorithm 1 (factor −T_sα).
    alpha, theta0 = 1e4, np.array([0.7])
    integrator = Integrator(get_method("ie"), LinearLaw(alpha), VectorSpace(1), DT, solver=FixedPoint("tol:1e-12,cap:20"))
    assert not integrator.step(theta0, 0).converged


def test_rootless_step_is_reported_not_converged() -> None:
    for solver in (Newton("tol:1e-12,cap:40"), QuasiNewton("tol:1e-12,cap:40")):
        integrator = Integrator(get_method("ie"), RootlessLaw(1.0), VectorSpace(1), DT, solver=solver)
        step = integrator.step(np.array([0.0]), 0)
        assert not step.converged
        assert step.iterations <= 40
        assert step.residual >= 1.0 - 1e-12  # R(z) = 1 + z² ≥ 1 everywhere


# -- the paper scenario --------------------------------------------------------------------


def _max_error(result: clik_pin.Result) -> float:
    return float(np.max(np.abs(result.error)))


@pytest.mark.parametrize("scenario", ["paper", "paper-consistent"])
@pytest.mark.parametrize(("method", "theta"), [("ie", None), ("it", None), ("theta", 0.65)])
def test_all_solvers_agree_where_fixed_point_converges(scenario: str, method: str, theta: float | None) -> None:
    runs = {
        name: run_scenario(scenario, method=method, theta=theta, alpha=5.0, solver=name, iterations=TIGHT)
        for name in SOLVERS
    }
    reference = runs["fixed-point"]
    assert reference.converged.all()
    for name, result in runs.items():
        assert result.converged.all(), name
        np.testing.assert_allclose(result.q, reference.q, rtol=0.0, atol=AGREE_TOL, err_msg=name)


def test_newton_respects_its_cap_and_reports_failure() -> None:
    result = run_scenario("paper", method="ie", alpha=50.0, solver=Newton("tol:1e-12,cap:1"))
    assert result.iterations.max() == 1
    assert not result.converged.any()  # one Newton step cannot verify a 1e-12 step size


def test_newton_ie_at_high_gain_beats_moderate_gain() -> None:
    errors = {alpha: _max_error(run_scenario("paper", method="ie", alpha=alpha, solver="newton")) for alpha in (15.0, 1000.0)}
    assert errors[1000.0] < errors[15.0]


@pytest.mark.parametrize("alpha", [25.0, 1e4])
def test_newton_it_stable_beyond_fixed_point_margin(alpha: float) -> None:
    result = run_scenario("paper-consistent", method="it", alpha=alpha, solver="newton")
    assert not result.diverged and result.converged.all()
    assert result.iterations.mean() <= 6
    assert _max_error(result) < 1e-3  # [m]; Algorithm 1 with M = ⌊5(1+α)⌋ blows up here


def test_options_give_the_same_solution() -> None:
    reference = run_scenario("paper", method="it", alpha=15.0, solver="newton")
    for solver in (Newton(residual="task"), Newton(guess="predictor")):
        result = run_scenario("paper", method="it", alpha=15.0, solver=solver)
        np.testing.assert_allclose(result.q, reference.q, rtol=0.0, atol=AGREE_TOL)


def test_bad_options_are_rejected() -> None:
    with pytest.raises(InvalidArgument, match="initial guess"):
        Newton(guess="explicit")
    with pytest.raises(InvalidArgument, match="residual space"):
        Newton(residual="cartesian")
    with pytest.raises(InvalidArgument, match="joint-space residual only"):
        QuasiNewton(residual="task")


def test_make_solver_and_cli_know_the_solvers() -> None:
    assert isinstance(make_solver("newton", "tol:1e-10,cap:7"), Newton)
    solver = make_solver("quasi-newton", 12)
    assert (solver.cap, solver.tol) == (12, 1e-12)
    assert cli_main(["run", "--scenario", "paper", "--method", "ie", "--alpha", "100", "--solver", "newton", "--quiet"]) == 0


# -- the law derivative and nq ≠ nv ---------------------------------------------------------


def _arm_model(arm: ScrewArm) -> pin.Model:
    return pin.buildModelFromXML(urdf_string(arm))


def _continuous_elbow() -> ScrewArm:
    base = elbow3r_arm()
    first = base.joints[0]
    joints = (ScrewJoint(first.name, axis=first.axis, point=first.point, kind="continuous"), *base.joints[1:])
    return ScrewArm(joints=joints, home_ee=base.home_pose, ee_frame=base.ee_frame)


def _redundant_arm() -> ScrewArm:
    base = elbow3r_arm()
    extra = ScrewJoint("joint4", axis=(0.0, 1.0, 0.0), point=(0.0, 0.0, 1.5))
    return ScrewArm(joints=(*base.joints, extra), home_ee=base.home_pose, ee_frame=base.ee_frame)


@pytest.mark.parametrize("arm", [elbow3r_arm, _continuous_elbow, _redundant_arm], ids=["square", "continuous", "wide"])
def test_velocity_jacobian_matches_finite_differences(arm) -> None:  # noqa: ANN001
    model = _arm_model(arm())
    rng = np.random.default_rng(4)
    space = PinocchioSpace(model)
    task = make_task("position", model, "ee")
    q = pin.integrate(model, pin.neutral(model), rng.uniform(-1.0, 1.0, model.nv) + np.r_[0.0, 0.5, 1.2, np.zeros(model.nv - 3)])
    path = straight_line(task.value(model.createData(), q) + rng.normal(0.0, 0.1, 3), (0.1, 0.0, -0.1), 4, DT)
    law = ClikLaw(task, path, alpha=7.0)
    kinematics = law.evaluate(q)
    analytic = law.velocity_jacobian(kinematics, law.velocity(kinematics, 2), 2)
    np.testing.assert_allclose(analytic, _numeric_velocity_jacobian(law, space, q, 2), rtol=0.0, atol=FD_TOL)


def _numeric_velocity_jacobian(law: ClikLaw, space: PinocchioSpace, q: np.ndarray, k: int) -> np.ndarray:
    """∂Δθ/∂θ at step k by central differences along θ ⊕ ±h e_i."""
    nv = space.model.nv
    numeric = np.empty((nv, nv))
    for i in range(nv):
        offset = np.zeros(nv)
        offset[i] = FD_STEP
        plus = law.velocity(law.evaluate(space.integrate(q, offset)), k)
        minus = law.velocity(law.evaluate(space.integrate(q, -offset)), k)
        numeric[:, i] = (plus - minus) / (2.0 * FD_STEP)
    return numeric


def test_newton_on_a_continuous_joint_model() -> None:
    model = _arm_model(_continuous_elbow())
    assert model.nq == model.nv + 1
    scenario = get_scenario("paper-consistent")
    q0 = np.r_[1.0, 0.0, scenario.q0[1:]]  # (cos, sin) of joint 1 at angle 0
    for method in ("ie", "it"):
        result = clik_pin.run(model, "ee", scenario.path, q0, method=method, alpha=1000.0, solver="newton")
        assert not result.diverged and result.converged.all()
        reference = run_scenario(scenario.name, method=method, alpha=1000.0, solver="newton")
        np.testing.assert_allclose(result.x, reference.x, rtol=0.0, atol=AGREE_TOL)


def test_task_residual_needs_a_square_jacobian() -> None:
    model = _arm_model(_redundant_arm())
    task = make_task("position", model, "ee")
    q0 = np.array([0.0, 0.0, np.pi / 2, 0.1])
    path = straight_line(task.value(model.createData(), q0), (0.0, 0.1, -0.1), 3, DT)
    with pytest.raises(InvalidArgument, match="square task Jacobian"):
        clik_pin.run(model, "ee", path, q0, method="ie", alpha=5.0, solver=Newton(residual="task"))


def test_bench_script_quick(tmp_path) -> None:  # noqa: ANN001
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("bench_newton", Path(__file__).resolve().parent.parent / "scripts" / "bench_newton.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "bench_newton.json").is_file() and (tmp_path / "bench_newton.md").is_file()


# -- Newton's derivative for every task kind (issue 11, bug 3) ------------------------------

#: A large task error: the desired value is the current one moved by a twist of this size.
LARGE_ERROR = 0.3  # [m] and [rad]


def _law_at_large_error(kind: str, mask: list[int] | None = None) -> tuple[ClikLaw, np.ndarray, PinocchioSpace]:
    """A law on a 6-dof arm (the UR5's screws) whose desired value at step 2 is ``LARGE_ERROR`` away."""
    model = _arm_model(ur5_arm())
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])
    task = make_task(kind, model, "tool0", mask=mask)
    inner = task.task if hasattr(task, "task") else task
    x = inner.value(model.createData(), q)
    offset = LARGE_ERROR * np.linspace(1.0, -0.5, inner.dim)  # every axis in error
    x_d = np.tile(inner.integrate(x, offset), (5, 1))
    dx_d = np.tile(np.linspace(0.1, 0.2, task.dim), (5, 1))
    law = ClikLaw(task, DesiredPath(x_d=x_d, dx_d=dx_d, dt=DT), alpha=7.0)
    return law, q, PinocchioSpace(model)


@pytest.mark.parametrize(("kind", "mask"), [("position", None), ("orientation", None), ("pose", None),
                                            ("position", [1, 0, 1])])
def test_velocity_jacobian_of_every_task_matches_finite_differences(kind: str, mask: list[int] | None) -> None:
    law, q, space = _law_at_large_error(kind, mask)
    kinematics = law.evaluate(q)
    assert np.linalg.norm(law.task.error(law.path.x_d[2], kinematics.x)) > 0.1  # a large error indeed
    analytic = law.velocity_jacobian(kinematics, law.velocity(kinematics, 2), 2)
    numeric = _numeric_velocity_jacobian(law, space, q, 2)
    scale = max(1.0, float(np.max(np.abs(numeric))))
    np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=FD_TOL * scale)


def test_newton_converges_fast_on_a_pose_task() -> None:
    # With the exact derivative Newton's iteration converges quadratically: 5 iterations to a 1e-12 step
    # here, against 9 with the old −J error Jacobian (linear convergence).
    law, q, space = _law_at_large_error("pose")
    integrator = Integrator(get_method("ie"), law, space, DT, solver=Newton("tol:1e-12,cap:20"))
    step = integrator.step(q, 0)
    assert step.converged and step.iterations <= 6


@pytest.mark.parametrize(("kind", "mask"), [("pose", [1, 1, 1, 0, 0, 1]), ("planar-position", None)])
def test_newton_refuses_tasks_without_an_exact_derivative(kind: str, mask: list[int] | None) -> None:
    model = _arm_model(ur5_arm())
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])
    task = make_task(kind, model, "tool0", mask=mask)
    x = task.value(model.createData(), q)
    path = DesiredPath(x_d=np.tile(x, (3, 1)), dx_d=np.zeros((3, task.dim)), dt=DT)
    with pytest.raises(InvalidArgument, match="quasi-newton or fixed-point"):
        clik_pin.run(model, "tool0", path, q, task=task, method="ie", alpha=5.0, solver="newton")
    result = clik_pin.run(model, "tool0", path, q, task=task, method="ie", alpha=5.0, solver="quasi-newton")
    assert result.converged.all()
