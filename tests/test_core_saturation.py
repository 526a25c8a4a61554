"""The joint-limit saturation (SNS) on the compiled core against the Python reference.

Each case runs one saturated problem through the public ``clik_pin.run`` (or a controller) once
per backend and asks for the same trajectory, per-step records, held joints, task scale and
verdict (:func:`conftest.assert_same`). The cases make the limits act: a joint that starts at
its bound, speed limits that scale the task, a path no joint set can follow, redundant arms
(the null-space term of the saturated law's derivative in Newton), nq ≠ nv models, and every
method, solver, iteration rule and inverse the core has.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_Q7_AT_LIMIT, UR5_HOME, assert_same, run_on, ur5_limit_case

import clik_pin
from clik_pin.defaults import start_configuration
from clik_pin.exceptions import ClikWarning
from clik_pin.integrators import METHOD_NAMES
from clik_pin.inverse import DampedLeastSquares, JointCentering, SingularityRobust, TaskPriority
from clik_pin.paths import geodesic, offset_target
from clik_pin.reference import ReferenceController
from clik_pin.tasks import make_task

N, DT = 300, 0.01


def run_both(*args, **kwargs):
    """The same saturated run on the core and the reference (warnings, compared in the verdict, kept quiet)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)
        python = run_on("reference", *args, **kwargs)
        core = run_on("core", *args, **kwargs)
    assert python.meta["engine"] == "reference" and "engine" not in core.meta
    assert python.params["limits"] == core.params["limits"] == "saturate"
    return python, core


SOLVERS = [*((m, "fixed-point") for m in METHOD_NAMES), ("ie", "newton"), ("it", "newton"), ("theta", "newton"),
           ("ie", "quasi-newton"), ("it", "quasi-newton")]


@pytest.mark.parametrize("speed", [None, 0.5], ids=["position-limit", "speed-limit"])
@pytest.mark.parametrize(("method", "solver"), SOLVERS)
def test_panda_with_q7_at_its_limit_matches(panda, panda_q7_case, method, solver, speed):
    """q7 held at its bound (the others keep the pose), and with 0.5 rad/s the turn scaled."""
    task, path = panda_q7_case
    python, core = run_both(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, method=method, solver=solver,
                            theta=0.65 if method == "theta" else None, alpha=5.0,
                            velocity_limits=None if speed is None else np.full(panda.model.nv, speed))
    assert python.saturated[:, 6].any()  # the limit acted
    if speed is not None:
        assert np.min(python.task_scale) < 1.0 and python.status == "limited"
    assert_same(python, core)


@pytest.mark.parametrize("iterations", ["paper", "7", "tol:1e-12,cap:60"])
def test_every_iteration_rule_matches(panda, panda_q7_case, iterations):
    task, path = panda_q7_case
    python, core = run_both(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, method="it",
                            iterations=iterations, velocity_limits=np.full(panda.model.nv, 0.5))
    assert_same(python, core)


@pytest.mark.parametrize("inverse", ["damped", "singularity-robust", "centering"])
def test_the_other_inverses_match(panda, panda_q7_case, inverse):
    """The re-solves with held joints use the primary inverse; the first velocity has the objective."""
    task, path = panda_q7_case
    objects = {
        "damped": lambda: DampedLeastSquares(0.02),
        "singularity-robust": lambda: SingularityRobust(0.05, 0.05),
        "centering": lambda: TaskPriority(JointCentering(panda.model, gain=2.0)),
    }
    python, core = run_both(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task, method="it",
                            inverse=objects[inverse]())
    assert python.saturated.any()
    assert_same(python, core)


@pytest.fixture(scope="module")
def ur5():
    return clik_pin.load_robot("ur5")


@pytest.mark.parametrize("solver", ["fixed-point", "newton", "quasi-newton"])
def test_ur5_position_task_with_the_elbow_held_matches(ur5, solver):
    """3 rows, 6 joints: the held elbow leaves a wide J_F (Newton's null-space term of ∂J_F#)."""
    model, task, path = ur5_limit_case(ur5, "elbow")
    python, core = run_both(model, "tool0", path, UR5_HOME, task=task, method="it", solver=solver)
    assert python.saturated[:, 2].sum() > 50 and python.status == "ok"
    assert_same(python, core)


@pytest.mark.parametrize("method", ["ee", "it"])
def test_ur5_path_no_joint_set_can_follow_matches_with_its_scale(ur5, method):
    model, task, path = ur5_limit_case(ur5, "pan")  # no joint set can follow
    python, core = run_both(model, "tool0", path, UR5_HOME, task=task, method=method)
    assert python.status == "limited" and np.min(python.task_scale) < 0.5
    assert_same(python, core)


@pytest.mark.parametrize("solver", ["fixed-point", "newton"])
def test_nq_different_from_nv_matches(solver):
    """TIAGo (nq = 14, nv = 12, continuous wheels) with its torso lift at its lower limit."""
    tiago = clik_pin.load_robot("tiago_no_hand")
    model = tiago.model
    q0 = pin.neutral(model)
    q0[1:8] = [0.4, -0.5, -1.0, 1.5, 0.0, 0.5, 0.0]
    task = make_task("pose", model, "arm_tool_link")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.0, 0.0, -0.1], [0, 0, 20]), 150, DT, ops=task)
    python, core = run_both(tiago, "arm_tool_link", path, q0, task=task, method="it", solver=solver)
    assert python.saturated[:, 0].all()
    assert_same(python, core)


def test_kinova_continuous_joints_match():
    kinova = clik_pin.load_robot("kinova")
    task = make_task("pose", kinova.model, "j2s6s200_end_effector")
    q0 = start_configuration(kinova)
    x0 = task.value(kinova.model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0.0, -0.05], [0, 0, 30]), 150, DT, ops=task)
    python, core = run_both(kinova, "j2s6s200_end_effector", path, q0, task=task, method="it", solver="newton",
                            velocity_limits=np.full(kinova.model.nv, 0.3))
    assert np.min(python.task_scale) < 1.0
    assert_same(python, core)


def test_auto_runs_a_saturated_run_on_the_core(panda, panda_q7_case):
    task, path = panda_q7_case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClikWarning)
        result = clik_pin.run(panda, "panda_hand", path, PANDA_Q7_AT_LIMIT, task=task)
    assert result.params["limits"] == "saturate"
    assert result.saturated[:, 6].any()


@pytest.mark.parametrize("limits", ["saturate", "clamp"])
def test_a_saturated_controller_matches_on_the_core_and_the_reference(panda, panda_q7_case, limits):
    """Cycle by cycle: the same θ[k+1], the same held joints and the same scale."""
    task, path = panda_q7_case
    controllers = {
        name: controller(panda, "panda_hand", path=path, method="it", limits=limits,
                         velocity_limits=np.full(panda.model.nv, 0.5))
        for name, controller in (("reference", ReferenceController), ("core", clik_pin.ClikController))
    }
    q = {name: PANDA_Q7_AT_LIMIT.copy() for name in controllers}
    held_any, scaled = False, False
    for _ in range(path.n_steps):
        for name, controller in controllers.items():
            q[name] = controller.step(q[name])
        python, core = controllers["reference"], controllers["core"]
        np.testing.assert_allclose(q["core"], q["reference"], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(core.last_saturated, python.last_saturated)
        assert core.last_scale == pytest.approx(python.last_scale, abs=1e-12)
        held_any |= bool(python.last_saturated.any())
        scaled |= python.last_scale < 1.0
    assert held_any and scaled  # the limits acted in this loop
