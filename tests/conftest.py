"""Shared test laws with closed forms: the scalar/vector linear CLIK problem and its step factors."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pytest


class Kinematics(NamedTuple):
    """What :class:`LinearLaw.evaluate` returns: f(θ) = θ and J = I."""

    q: np.ndarray
    x: np.ndarray
    jacobian: np.ndarray


class LinearLaw:
    """Δθ = Δx_d[k] + α(x_d[k] − θ): the CLIK law (eqs. 8-9) of f(θ) = θ, J = I, ∂J = 0, on ℝⁿ.

    ``x_d`` and ``dx_d`` are scalars (the same at every step) or per-step arrays of shape (N+1,).
    With x_d = Δx_d = 0 it is Δθ = −αθ, whose implicit Euler step is θ/(1 + αT_s) exactly.
    """

    def __init__(self, alpha: float, x_d: npt.ArrayLike = 0.0, dx_d: npt.ArrayLike = 0.0) -> None:
        self.alpha = float(alpha)
        self.x_d = np.asarray(x_d, dtype=float)
        self.dx_d = np.asarray(dx_d, dtype=float)
        self.evaluations = 0

    def evaluate(self, q: np.ndarray) -> Kinematics:
        self.evaluations += 1
        q = np.array(q, dtype=float)
        return Kinematics(q=q, x=q.copy(), jacobian=np.eye(q.size))

    def _step_values(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        x_d = self.x_d[k] if self.x_d.ndim == 1 else self.x_d
        dx_d = self.dx_d[k] if self.dx_d.ndim == 1 else self.dx_d
        return x_d, dx_d

    def velocity(self, kinematics: Kinematics, k: int) -> np.ndarray:
        x_d, dx_d = self._step_values(k)
        return dx_d + self.alpha * (x_d - kinematics.x)

    def jacobian_derivatives(self, kinematics: Kinematics) -> np.ndarray:
        n = kinematics.q.size
        return np.zeros((n, n, n))

    def velocity_jacobian(self, kinematics, dtheta, k, *, exact=True, jacobian_derivatives=None):  # noqa: ANN001
        return -self.alpha * np.eye(kinematics.q.size)


def resting_law(alpha: float, n: int = 10) -> LinearLaw:
    """The linear law at rest on a path of N = ``n`` steps: x_d = Δx_d = 0."""
    return LinearLaw(alpha, np.zeros(n + 1), np.zeros(n + 1))


#: Panda's usual ready pose with the two finger joints, shape (9,) [rad, m].
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])


#: The engines a run is compared on: the compiled core (``clik_pin.run``) and the plain-Python
#: reference numerics (``clik_pin.reference.run``), the tests' oracle.
ENGINES = ("reference", "core")


def run_on(engine: str, *args, **kwargs):
    """``clik_pin.run`` on ``engine``: ``"core"`` (clik_pin's only engine) or ``"reference"``."""
    import clik_pin
    from clik_pin import reference

    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}")
    return (reference.run if engine == "reference" else clik_pin.run)(*args, **kwargs)


def run_unconstrained(*args, engine: str = "core", **kwargs):
    """:func:`run_on` with the joint limits off unless given: the unconstrained law, as the
    engine comparisons of tests/test_core_equality.py run it (the saturation, on by default on
    arms with limits, has its own in tests/test_core_saturation.py)."""
    kwargs.setdefault("limits", False)
    return run_on(engine, *args, **kwargs)


#: The compiled core and the reference agree to this in q and the per-step records [rad].
SAME_RUN_TOL = 1e-12


def assert_same(python, core, tol: float = SAME_RUN_TOL) -> None:
    """Equal runs on the core and the reference: the same length, stop, q, x, e, iteration counts, records,
    limit records and verdict (the two do the same floating-point operations up to
    LAPACK-vs-Eigen round-off)."""
    assert (python.diverged, python.stop_step, python.stop_reason) == (core.diverged, core.stop_step, core.stop_reason)
    assert python.q.shape == core.q.shape
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=tol)
    np.testing.assert_allclose(core.x, python.x, rtol=0, atol=tol)
    np.testing.assert_allclose(core.error, python.error, rtol=0, atol=tol)
    np.testing.assert_array_equal(core.iterations, python.iterations)
    np.testing.assert_array_equal(core.evaluations, python.evaluations)
    np.testing.assert_array_equal(core.converged, python.converged)
    for name in ("alteration", "residual"):  # [rad]: absolute, as q
        np.testing.assert_allclose(getattr(core, name), getattr(python, name), rtol=0, atol=tol, equal_nan=True)
    # the ratio of two alterations is ill-conditioned near round-off: compare it where they are not
    clear = python.alteration > 1e-8
    np.testing.assert_allclose(core.ratio[clear], python.ratio[clear], rtol=1e-6, equal_nan=True)
    np.testing.assert_array_equal(np.isnan(core.ratio), np.isnan(python.ratio))
    np.testing.assert_array_equal(core.saturated, python.saturated)
    np.testing.assert_allclose(core.task_scale, python.task_scale, rtol=0, atol=tol)
    # the verdict: the core records σ_min/σ_max in its pass, the reference recomputes it from q
    assert (core.status, core.warnings) == (python.status, python.warnings)


#: Issue 13's limit case: Panda with q7 starting at 2.8 rad (limit 2.8973), shape (9,) [rad, m].
PANDA_Q7_AT_LIMIT = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 2.8, 0.0, 0.0])


@pytest.fixture(scope="session")
def panda():
    """The Panda of example-robot-data, loaded once."""
    import clik_pin

    return clik_pin.load_robot("panda")


@pytest.fixture(scope="session")
def panda_q7_case(panda):
    """The pose task of ``panda_hand`` and a path turning the hand −60° about world z from
    :data:`PANDA_Q7_AT_LIMIT` (300 steps of 10 ms): the other joints keep the pose with q7 held."""
    from clik_pin.paths import geodesic, offset_target
    from clik_pin.tasks import make_task

    task = make_task("pose", panda.model, "panda_hand")
    x0 = task.value(panda.model.createData(), PANDA_Q7_AT_LIMIT)
    return task, geodesic(x0, offset_target("pose", x0, rotate_deg=[0, 0, -60]), 300, 0.01, ops=task)


#: UR5's home posture, shape (6,) [rad].
UR5_HOME = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])


def ur5_limit_case(robot, case: str):
    """``(model, task, path)`` of issue 13's UR5 cases from :data:`UR5_HOME`, 300 steps of 10 ms.

    ``"elbow"``: the elbow's upper limit 0.05 rad above its start (an installation limit), the
    tool moved 0.1 m down (position task; the other joints can follow). ``"pan"``: the shoulder
    pan at its upper limit and the tool moved 0.1 m along +y (pose task; no joint set can follow).
    """
    import pinocchio as pin

    from clik_pin.paths import geodesic, offset_target
    from clik_pin.tasks import make_task

    model = pin.Model(robot.model)
    if case == "elbow":
        model.upperPositionLimit[2] = UR5_HOME[2] + 0.05
        kind, offset = "position", [0.0, 0.0, -0.1]
    else:
        model.upperPositionLimit[0] = UR5_HOME[0]
        kind, offset = "pose", [0.0, 0.1, 0.0]
    task = make_task(kind, model, "tool0")
    x0 = task.value(model.createData(), UR5_HOME)
    return model, task, geodesic(x0, offset_target(kind, x0, offset), 300, 0.01, ops=task)
