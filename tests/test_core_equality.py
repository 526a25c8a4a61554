"""The compiled core against the Python reference: the same q, x, e and per-step records.

Every comparison runs one problem twice through the public ``clik_pin.run``, once on the compiled core and once on the reference numerics (``clik_pin.reference.run``).
Stable runs must agree to 1e-12 in q and in the records (the two implementations do the same
floating-point operations up to LAPACK-vs-Eigen round-off); unstable runs agree in their verdict.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import ENGINES, PANDA_Q0, assert_same, run_unconstrained

import clik_pin
from clik_pin import backend
from clik_pin.inverse import DampedLeastSquares, JointCentering, Posture, SingularityRobust, TaskPriority
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task


def paper_problem() -> dict:
    """The paper's scenario (Section 4) as run() arguments, wherever the package keeps it."""
    try:
        from clik_pin.paper import get_scenario  # type: ignore[attr-defined]  # after the package split
    except ImportError:
        from clik_pin import get_scenario  # type: ignore[attr-defined,no-redef]
    scenario = get_scenario("paper")
    return {"robot": scenario.robot, "frame": scenario.frame, "task": scenario.task, "path": scenario.path,
            "q0": scenario.q0}


def run_both(**kwargs):
    python = run_unconstrained(**kwargs, engine="reference")
    core = run_unconstrained(**kwargs, engine="core")
    assert python.meta["engine"] == "reference" and "engine" not in core.meta
    return python, core


# ------------------------------------------------------------------ the paper's arm, every method and rule


@pytest.mark.parametrize("alpha", [1.0, 5.0, 9.0])
@pytest.mark.parametrize("method", ["ee", "et", "ie", "it", "theta"])
@pytest.mark.parametrize("iterations", ["paper", "7", "tol:1e-10,cap:50"])
def test_fixed_point_matches_on_the_paper_scenario(method, alpha, iterations):
    python, core = run_both(**paper_problem(), method=method, alpha=alpha, iterations=iterations,
                            theta=0.65 if method == "theta" else None)
    assert not python.diverged  # a stable run: the digits must agree
    assert_same(python, core)


@pytest.mark.parametrize("solver", ["newton", "quasi-newton"])
@pytest.mark.parametrize("method", ["ie", "it", "theta"])
@pytest.mark.parametrize("alpha", [2.0, 20.0])
def test_newton_solvers_match_on_the_paper_scenario(solver, method, alpha):
    python, core = run_both(**paper_problem(), method=method, alpha=alpha, solver=solver,
                            theta=0.3 if method == "theta" else None)
    assert_same(python, core)


@pytest.mark.parametrize("method", ["ee", "it"])
def test_unstable_runs_agree_in_verdict(method):
    """Far above the stability bound (α = 60 at T_s = 0.1 s) the runs are chaotic: compare verdicts."""
    python, core = run_both(**paper_problem(), method=method, alpha=60.0, iterations="paper", on_singular="stop")
    assert python.diverged == core.diverged
    assert bool(np.all(python.converged)) == bool(np.all(core.converged))


def test_singular_start_is_the_same_error():
    """θ = 0 stretches the elbow arm: J loses rank at step 0 on the core and the reference."""
    problem = {**paper_problem(), "q0": np.zeros(3)}
    messages = []
    for name in ENGINES:
        with pytest.raises(clik_pin.SingularJacobian) as raised:
            run_unconstrained(**problem, method="it", alpha=5.0, engine=name)
        messages.append(str(raised.value))
    assert messages[0] == messages[1] and "k=0" in messages[0]
    python, core = run_both(**problem, method="it", alpha=5.0, on_singular="stop")
    assert not python.diverged and python.status == "singular" and python.stop_reason == messages[0]
    assert_same(python, core)


def test_tall_task_needs_a_damped_inverse_on_both():
    """A pose task (dim 6) on the 3-joint arm has no exact inverse: the same InvalidArgument."""
    robot = clik_pin.load_robot("elbow3r")
    task = make_task("pose", robot.model, "ee")
    q0 = np.array([0.0, 0.3, 1.5])
    x0 = task.value(robot.model.createData(), q0)
    path = geodesic(x0, x0, 5, 0.1, ops=task)
    messages = []
    for name in ENGINES:
        with pytest.raises(clik_pin.InvalidArgument) as raised:
            run_unconstrained(robot, "ee", path, q0, task=task, engine=name)
        messages.append(str(raised.value))
    assert messages[0] == messages[1]
    python, core = run_both(robot=robot, frame="ee", path=path, q0=q0, task=task, inverse=DampedLeastSquares(0.1))
    assert_same(python, core)


# ------------------------------------------------------------------ panda: pose, masks, inverses, limits


@pytest.fixture(scope="module")
def panda():
    return clik_pin.load_robot("panda")


def panda_path(panda, kind: str, mask=None, n: int = 200) -> tuple:
    task = make_task(kind, panda.model, "panda_hand", mask=mask)
    x0 = task.value(panda.model.createData(), PANDA_Q0)
    target = offset_target(kind, x0, [0.08, 0.05, -0.04], [10.0, -5.0, 15.0])
    return task, geodesic(x0, target, n, 0.01, ops=task)


@pytest.mark.parametrize("kind, mask", [("position", None), ("orientation", None), ("pose", None),
                                        ("pose", [1, 1, 1, 0, 0, 1])])
@pytest.mark.parametrize("method", ["ee", "it"])
def test_panda_tasks_match(panda, kind, mask, method):
    task, path = panda_path(panda, kind, mask)
    python, core = run_both(robot=panda, frame="panda_hand", path=path, q0=PANDA_Q0, task=task, method=method,
                            alpha=5.0, iterations="tol:1e-11,cap:40")
    assert not python.diverged
    assert_same(python, core)


@pytest.mark.parametrize("inverse", ["damped", "singularity-robust", "posture", "centering", "robust-centering"])
def test_panda_inverses_match(panda, inverse):
    task, path = panda_path(panda, "pose")
    q_ref = PANDA_Q0.copy()
    q_ref[0] = 0.5
    objects = {
        "damped": lambda: DampedLeastSquares(0.05),
        "singularity-robust": lambda: SingularityRobust(threshold=0.2, max_damping=0.05),
        "posture": lambda: TaskPriority(Posture(panda.model, q_ref, gain=2.0)),
        "centering": lambda: TaskPriority(JointCentering(panda.model, gain=2.0)),
        "robust-centering": lambda: TaskPriority(JointCentering(panda.model, gain=1.0), SingularityRobust()),
    }
    python, core = run_both(robot=panda, frame="panda_hand", path=path, q0=PANDA_Q0, task=task, method="it",
                            alpha=5.0, inverse=objects[inverse](), iterations="tol:1e-11,cap:40")
    assert_same(python, core)


@pytest.mark.parametrize("position, velocity", [(True, False), (False, True), (True, True)])
@pytest.mark.parametrize("method", ["ee", "it"])
def test_limits_match(panda, position, velocity, method):
    """Joint 1 held in ±0.01 rad and/or every joint slowed to 0.08 rad/s: clamped and scaled alike."""
    model = pin.Model(panda.model)  # the clamp keeps the model's own limits: narrow joint 1's
    if position:
        model.lowerPositionLimit[0], model.upperPositionLimit[0] = -0.01, 0.01
    task, path = panda_path(panda, "position")
    task = make_task("position", model, "panda_hand")
    python, core = run_both(robot=model, frame="panda_hand", path=path, q0=PANDA_Q0, task=task, method=method,
                            alpha=5.0, limits="clamp", velocity_limits=[0.08] * 9 if velocity else None,
                            iterations="tol:1e-11,cap:40")
    summary, core_summary = dict(python.meta["limits"]), dict(core.meta["limits"])
    assert summary["clamped_steps"] > 50 if position else summary["velocity_scaled_steps"] > 50
    assert core_summary.pop("min_velocity_scale") == pytest.approx(summary.pop("min_velocity_scale"), rel=1e-12)
    summary.pop("message"), core_summary.pop("message")  # it prints the scale
    assert summary == core_summary
    assert_same(python, core)


# ------------------------------------------------------------------ nq != nv, planar tasks


def continuous_arm() -> pin.Model:
    """Six joints, the first continuous (RUBZ: nq 2, nv 1)."""
    model = pin.Model()
    parent = 0
    joints = [pin.JointModelRUBZ(), pin.JointModelRY(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelRY(),
              pin.JointModelRZ()]
    for index, (joint, length) in enumerate(zip(joints, [0.1, 0.3, 0.3, 0.1, 0.1, 0.1], strict=True)):
        parent = model.addJoint(parent, joint, pin.SE3(np.eye(3), np.array([0.0, 0.0, length])), f"j{index}")
        model.appendBodyToJoint(parent, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])), pin.FrameType.OP_FRAME))
    return model


@pytest.mark.parametrize("solver", ["fixed-point", "newton", "quasi-newton"])
@pytest.mark.parametrize("method", ["ee", "ie", "it"])
def test_continuous_joint_arm_matches(method, solver):
    model = continuous_arm()
    assert (model.nq, model.nv) == (7, 6)
    q0 = pin.integrate(model, pin.neutral(model), np.array([0.3, 0.8, 1.2, 0.2, 0.9, 0.1]))
    task = make_task("pose", model, "tool")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0.02, 0.0], [0.0, 0.0, 20.0]), 150, 0.01, ops=task)
    python, core = run_both(robot=model, frame="tool", path=path, q0=q0, task=task, method=method, alpha=5.0,
                            solver=solver, iterations="tol:1e-11,cap:40")
    assert not python.diverged
    assert_same(python, core)


def planar_arm() -> pin.Model:
    model = pin.Model()
    parent = 0
    for index in range(3):
        placement = pin.SE3(np.eye(3), np.array([0.0 if index == 0 else 0.4, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{index}")
        model.appendBodyToJoint(parent, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", parent, pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    return model


@pytest.mark.parametrize("kind", ["planar-position", "planar-pose"])
@pytest.mark.parametrize("method", ["ee", "it", "theta"])
def test_planar_tasks_match(kind, method):
    model = planar_arm()
    q0 = np.array([0.3, 0.9, -0.6])
    task = make_task(kind, model, "tip")
    if kind == "planar-pose":  # start at yaw 3.0 and turn by 30°: the yaw crosses ±π
        q0[0] += 3.0 - task.value(model.createData(), q0)[2]
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target(kind, x0, [0.05, -0.1, 0.0], [0.0, 0.0, 30.0]), 100, 0.01, ops=task)
    python, core = run_both(robot=model, frame="tip", path=path, q0=q0, task=task, method=method, alpha=5.0,
                            theta=0.7 if method == "theta" else None)
    assert not python.diverged
    if kind == "planar-pose":
        assert np.ptp(python.x[:, 2]) > math.pi  # the recorded yaw wrapped: the wrap is exercised
    assert_same(python, core)


@pytest.mark.parametrize("kind, mask", [("orientation", None), ("pose", None), ("position", None)])
@pytest.mark.parametrize("solver", ["newton", "quasi-newton"])
def test_panda_newton_solvers_match(panda, kind, mask, solver):
    """Newton's exact derivative uses each task's own error Jacobian (Jlog3/Jlog6 for rotations)."""
    task, path = panda_path(panda, kind, mask, n=60)
    python, core = run_both(robot=panda, frame="panda_hand", path=path, q0=PANDA_Q0, task=task, method="it",
                            alpha=20.0, solver=solver, iterations="tol:1e-12,cap:30")
    assert not python.diverged
    assert_same(python, core)


@pytest.mark.parametrize("engine", ENGINES)
def test_newton_on_a_masked_pose_is_refused_with_the_way_out(panda, engine):
    """No exact error Jacobian for a masked rotation task: both say so, and name the solvers that do without."""
    task, path = panda_path(panda, "pose", [1, 1, 1, 0, 0, 1], n=5)
    with pytest.raises(clik_pin.InvalidArgument, match="masked pose task needs the full inner Jacobian.*quasi-newton"):
        run_unconstrained(panda, "panda_hand", path, PANDA_Q0, task=task, method="it", solver="newton", engine=engine)


# ------------------------------------------------------------------ the verdict's singular measure


def core_measures(monkeypatch, **run_kwargs):
    """A core run and the σ_min/σ_max it handed to the verdict (spied on ``judge``)."""
    import importlib

    simulate_module = importlib.import_module("clik_pin.simulate")
    seen = {}
    real_judge = simulate_module.judge

    def spy(*args, **kwargs):
        seen["measures"] = kwargs.get("measures")
        return real_judge(*args, **kwargs)

    monkeypatch.setattr(simulate_module, "judge", spy)
    core = run_unconstrained(**run_kwargs, engine="core", warn=False)
    return core, seen["measures"]


def assert_recorded_measures(recorded, exact):
    """The core's recorded σ_min/σ_max against numpy's SVD: equal to 1e-12 where the value is below
    ``EXACT_MEASURE_BELOW`` (where the verdict reads it); at or above it, a lower bound of the value
    no smaller than the threshold, so that every comparison the verdict makes comes out the same."""
    threshold = backend.core.EXACT_MEASURE_BELOW
    exact_part = exact < threshold
    np.testing.assert_allclose(recorded[exact_part], exact[exact_part], rtol=0, atol=1e-12)
    bounded = recorded[~exact_part]
    assert np.all(bounded >= threshold - 1e-12) and np.all(bounded <= exact[~exact_part] + 1e-12)


@pytest.mark.parametrize(("kind", "mask"), [("position", None), ("orientation", None), ("pose", None),
                                            ("pose", [1, 1, 1, 0, 0, 1])])
def test_core_records_the_singular_measure_the_verdict_reads(panda, kind, mask, monkeypatch):
    """σ_min/σ_max of the task Jacobian at every θ[k], from the core's own kinematics pass, against
    :func:`clik_pin.status.relative_singular_measures` on the trajectory (numpy's SVD): exact below
    ``EXACT_MEASURE_BELOW``, a certified lower bound at or above it (:func:`assert_recorded_measures`),
    and the same verdict as the exact measures give."""
    from clik_pin.status import relative_singular_measures

    task, path = panda_path(panda, kind, mask, n=40)
    core, measures = core_measures(monkeypatch, robot=panda, frame="panda_hand", path=path, q0=PANDA_Q0, task=task,
                                   method="it", alpha=5.0)
    assert measures is not None and measures.shape == (core.q.shape[0],)
    expected = relative_singular_measures(task, core.q)
    assert_recorded_measures(measures, expected)
    assert np.all((measures > 0) & (measures <= 1))


def test_the_singular_measure_stays_exact_into_a_singularity(monkeypatch):
    """UR5 stretched towards a target 0.5 m out of reach: σ_min/σ_max falls from ~0.36 to ~1e-7,
    through the core's switch from its certified bound to the exact value (``EXACT_MEASURE_BELOW``)
    and from the Gram matrix's eigenvalues to the SVD (1e-3); numpy's SVD agrees to 1e-12 wherever
    the value is exact, and the bound is below the value wherever it stands for it."""
    from clik_pin.status import relative_singular_measures

    ur5 = clik_pin.load_robot("ur5")
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    task = make_task("position", ur5.model, "tool0")
    x0 = task.value(ur5.model.createData(), q0)
    path = geodesic(x0, offset_target("position", x0, [0.5, 0.0, 0.0]), 300, 0.01, ops=task)
    core, measures = core_measures(monkeypatch, robot=ur5, frame="tool0", path=path, q0=q0, task=task, method="ee",
                                   alpha=5.0, inverse=SingularityRobust(), on_singular="stop")
    exact = relative_singular_measures(task, core.q)
    assert np.nanmin(exact) < 1e-3 < backend.core.EXACT_MEASURE_BELOW < np.nanmax(exact)  # each route ran
    assert_recorded_measures(measures, exact)
