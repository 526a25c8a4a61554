"""The compiled core one component at a time, against the reference and against independent truths.

Each bound component (``_core.Task``, ``_core.Inverse`` and the kinds in them, ``_core.ClikLaw``
and ``_core.saturate``, through ``core_probe.CoreProbe``) is held against the
plain-Python reference (``clik_pin.tasks``, ``clik_pin.inverse``, ``clik_pin.reference.law``: the same
numerics, written to be read) to 1e-12, and against something that does not share its code:
central finite differences along the configuration space (θ ⊕ h·e_i) for J, E = ∂e/∂θ, ∂J/∂θ_i
and eq. (26)'s ∂Δθ/∂θ; ``np.linalg.pinv`` and the damped normal equations for the inverses;
⊖ undoing ⊕. The tolerances are tight enough that a wrong sign, a missing term or a swapped frame
fails them (a LOCAL/WORLD swap moves J by O(1); a dropped Hessian term moves eq. 26 by O(α·e)).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from core_probe import CoreProbe
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from test_core_equality import continuous_arm
from test_core_properties import JOINTS, serial_arm

import clik_pin
import clik_pin.inverse
from clik_pin.reference import inverse as plain
from clik_pin.reference import tasks as plain_tasks
from clik_pin import backend, tasks
from clik_pin.integrators import FixedPoint, IterationRule, Newton, PinocchioSpace, QuasiNewton, get_method
from clik_pin.integrators.newton import newton_budget
from clik_pin.inverse import (
    DampedLeastSquares,
    JointCentering,
    MinimumNorm,
    Posture,
    SingularityRobust,
    StackInverse,
    TaskPriority,
)
from clik_pin.reference.law import ClikLaw
from clik_pin.limits import JointClamp, JointLimits
from clik_pin.paths import DesiredPath
from clik_pin.saturation import VelocityBounds
from clik_pin.tasks import make_task

REFERENCE_TOL = 1e-12  # the same operations in C++ and numpy: round-off only
STEP = 1e-6  # [rad] central differences: truncation O(h²) ~ 1e-12, round-off O(ε/h) ~ 1e-10
FD_TOL = 2e-6


def panda_model():
    return clik_pin.load_robot("panda").model


ROBOTS = {
    # name: (model builder, frame, tasks it can run with a minimum-norm inverse)
    "elbow3r": (lambda: clik_pin.load_robot("elbow3r").model, "ee", ["position", "planar-position"]),
    "panda": (panda_model, "panda_hand", ["position", "orientation", "pose", "planar-pose"]),
    "continuous": (continuous_arm, "tool", ["position", "orientation", "pose"]),
}
CASES = [(robot, kind) for robot, (_, _, kinds) in ROBOTS.items() for kind in kinds] + [("panda", "masked-pose")]


def configurations(model: pin.Model, task=None, count: int = 3) -> list[np.ndarray]:
    """Reproducible configurations inside the limits, with a well-conditioned task Jacobian.

    Away from singularities (σ_min/σ_max ≥ 0.05) the core and the reference round alike to ~1e-12;
    nearer, κ(J) amplifies the LAPACK-vs-Eigen round-off (singular runs are tested in
    tests/test_core_equality.py).
    """
    rng = np.random.default_rng(7)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    data = model.createData()
    out = []
    bounded = (np.abs(lower) < 1e10) & (np.abs(upper) < 1e10)  # continuous joints say ±1.8e308
    middle = pin.neutral(model)
    middle[bounded] = 0.5 * (lower + upper)[bounded]
    for _ in range(500):
        q = pin.integrate(model, middle, rng.uniform(-1.2, 1.2, model.nv))
        q[bounded] = np.clip(q[bounded], lower[bounded], upper[bounded])
        if task is not None:
            values = np.linalg.svd(plain_tasks.kinematics(task, data, q)[1], compute_uv=False)
            if values[-1] < 0.05 * values[0]:
                continue
        out.append(q)
        if len(out) == count:
            return out
    raise AssertionError("no well-conditioned configuration found")


def build(robot: str, kind: str, inverse=None, alpha: float = 3.0):
    """The model, task and reference law of ``kind`` on ``robot`` (the core's are ``CoreProbe(law)``)."""
    make, frame, _ = ROBOTS[robot]
    model = make()
    task = make_task("pose", model, frame, mask=[1, 1, 1, 0, 0, 1]) if kind == "masked-pose" else make_task(
        kind, model, frame)
    x = task.value(model.createData(), pin.neutral(model))
    path = DesiredPath(x_d=np.stack([x, x]), dx_d=np.zeros((2, task.dim)), dt=0.01)
    law = ClikLaw(task, path, alpha, inverse=inverse)
    return model, task, law


def tangent_fd(model, function, q, step: float = STEP):
    """Central differences of ``function`` along θ ⊕ h·e_i, stacked along the last axis."""
    columns = [(function(pin.integrate(model, q, step * e)) - function(pin.integrate(model, q, -step * e)))
               / (2 * step) for e in np.eye(model.nv)]
    return np.stack(columns, axis=-1)


@pytest.mark.parametrize(("robot", "kind"), CASES)
def test_task_value_jacobian_error_and_integrate(robot, kind):
    model, task, law = build(robot, kind)
    probe = CoreProbe(law)
    data = model.createData()
    for q in configurations(model, task):
        x_core, jacobian_core = probe.task_kinematics(q)
        x_ref, jacobian_ref = plain_tasks.kinematics(task, data, q)
        np.testing.assert_allclose(x_core, x_ref, rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(jacobian_core, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
        # J against finite differences of the task value, read through ⊖ in the task's own tangent
        x0 = x_core
        fd = tangent_fd(model, lambda qq, x0=x0: probe.task_error(probe.task_kinematics(qq)[0], x0), q)
        np.testing.assert_allclose(jacobian_core, fd, rtol=0, atol=FD_TOL)
        # ⊖ undoes ⊕, and both agree with the reference
        v = np.linspace(-0.2, 0.3, task.dim)
        moved = probe.task_integrate(x_core, v)
        np.testing.assert_allclose(moved, plain_tasks.integrate(task, x_ref, v), rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(probe.task_error(moved, x_core), v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(probe.task_error(moved, x_core), plain_tasks.error(task, moved, x_ref), rtol=0,
                                   atol=REFERENCE_TOL)


def reference_task(kind: str, model: pin.Model, frame: str):
    """The plain-Python task of ``kind`` on ``frame`` (a relative kind on panda's hand relative to
    its link 1, which joint 1 moves; the centre of mass on no frame)."""
    if kind == "com":
        return tasks.CenterOfMassTask(model)
    if kind.startswith("relative-"):
        cls = tasks.RelativePoseTask if kind == "relative-pose" else tasks.RelativePositionTask
        return cls(model, frame, relative_to="panda_link1")
    return make_task(kind, model, frame)


BOUND_TASK_CASES = [("panda", kind) for kind in ("position", "orientation", "pose", "planar-position", "planar-pose",
                                                 "com", "relative-position", "relative-pose")] + [
    ("continuous", kind) for kind in ("position", "orientation", "pose")] + [("elbow3r", "position")]


@pytest.mark.parametrize(("robot", "kind"), BOUND_TASK_CASES)
def test_each_bound_task_kind_against_the_reference_and_finite_differences(robot, kind):
    """The core's task kinds as bound classes (``_core.PositionTask``, …, what a solver is built
    from: ``Task.core_function``), each in a ``_core.Task`` of its own (no mask): f(θ), J(θ), ⊖, ⊕,
    E = ∂e/∂θ and ∂J/∂θ_i against
    the plain class of the same kind to 1e-12, and J, E and ∂J/∂θ_i against central finite
    differences; a kind without derivatives says so; bad frames and shapes are refused."""
    make, frame, _ = ROBOTS[robot]
    model = make()
    task = reference_task(kind, model, frame)
    kind_object = task.core_function()
    assert (kind_object.kind, kind_object.dim, kind_object.value_size) == (kind, task.dim, task.value_size)
    bound = backend.core.Task(kind_object, [], model.nv)
    core_model = backend.core_model(model)
    data = model.createData()
    for q in configurations(model, task):
        x, jacobian = bound.kinematics(core_model, q)
        x_ref, jacobian_ref = plain_tasks.kinematics(task, data, q)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(jacobian, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq, x0=x: bound.error(bound.kinematics(core_model, qq)[0], x0), q)
        np.testing.assert_allclose(jacobian, fd, rtol=0, atol=FD_TOL)
        v = np.linspace(-0.2, 0.3, task.dim)
        x_d = bound.integrate(x, v)
        np.testing.assert_allclose(x_d, plain_tasks.integrate(task, x_ref, v), rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(bound.error(x_d, x), v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(bound.error(x_d, x), plain_tasks.error(task, x_d, x_ref), rtol=0, atol=REFERENCE_TOL)
        error_jacobian = bound.error_jacobian(core_model, q, x_d)
        np.testing.assert_allclose(error_jacobian, plain_tasks.error_jacobian(task, x_d, x, jacobian), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq, x_d=x_d: bound.error(x_d, bound.kinematics(core_model, qq)[0]), q)
        np.testing.assert_allclose(error_jacobian, fd, rtol=0, atol=FD_TOL)
        if not task.has_derivatives:
            with pytest.raises(clik_pin.InvalidArgument, match="do not provide Jacobian derivatives"):
                bound.jacobian_derivatives(core_model, q)
            continue
        derivatives = np.array(bound.jacobian_derivatives(core_model, q))  # [i] = ∂J/∂θ_i, (nv, dim, nv)
        np.testing.assert_allclose(derivatives, plain_tasks.jacobian_derivatives(task, data, q), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq: bound.kinematics(core_model, qq)[1], q)
        np.testing.assert_allclose(derivatives, np.moveaxis(fd, -1, 0), rtol=0, atol=FD_TOL)
    with pytest.raises(clik_pin.InvalidArgument, match=rf"q must have shape \({model.nq},\)"):
        bound.kinematics(core_model, np.zeros(model.nq + 1))
    with pytest.raises(clik_pin.InvalidArgument, match=rf"task value must have shape \({task.value_size},\)"):
        bound.error(np.zeros(task.value_size + 1), x)
    if kind != "com":
        with pytest.raises(clik_pin.InvalidArgument, match=rf"frame id {model.nframes} is not in the model"):
            backend.core.Task(type(kind_object)(*([model.nframes] * (2 if kind.startswith("relative-") else 1))), [],
                              model.nv).kinematics(core_model, pin.neutral(model))


def test_a_kinds_own_methods_are_the_cores_and_follow_its_model():
    """A built-in kind's ``kinematics``, ``error``, ``integrate``, ``error_jacobian`` and
    ``jacobian_derivatives`` are the core's (equal to the reference to 1e-12), through a bound task
    the task keeps: it follows a model that gains a frame, a task moved to another frame, and a
    pickled copy (which keeps no core object)."""
    import pickle

    model = pin.Model(panda_model())
    task = make_task("pose", model, "panda_hand")
    data = model.createData()
    q = configurations(model, task, count=1)[0]
    x, jacobian = task.kinematics(data, q)

    def assert_reference(task, q):
        x, jacobian = task.kinematics(None, q)
        x_ref, jacobian_ref = plain_tasks.kinematics(task, model.createData(), q)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(jacobian, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
        v = np.linspace(-0.2, 0.3, task.dim)
        x_d = task.integrate(x, v)
        np.testing.assert_allclose(x_d, plain_tasks.integrate(task, x, v), rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(task.error(x_d, x), plain_tasks.error(task, x_d, x), rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(task.error_jacobian(x_d, x, jacobian),
                                   plain_tasks.error_jacobian(task, x_d, x, jacobian), rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(task.jacobian_derivatives(None, q),
                                   plain_tasks.jacobian_derivatives(task, model.createData(), q), rtol=0,
                                   atol=REFERENCE_TOL)

    assert_reference(task, q)
    hand = model.frames[task.frame_id]
    offset = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.1), np.array([0.05, 0.0, 0.1]))
    model.addFrame(pin.Frame("tool", hand.parentJoint, task.frame_id, hand.placement * offset, pin.OP_FRAME))
    np.testing.assert_array_equal(task.kinematics(data, q)[1], jacobian)  # a new frame: the same hand
    task.frame_id, task.frame = model.getFrameId("tool"), "tool"
    assert not np.allclose(task.kinematics(data, q)[0], x)  # the task follows its new frame
    assert_reference(task, q)
    copied = pickle.loads(pickle.dumps(task))
    assert "_cached_core_task" not in vars(copied)
    np.testing.assert_array_equal(copied.kinematics(None, q)[0], task.kinematics(None, q)[0])


def test_the_bound_task_masks_and_stacks_as_the_reference():
    """``_core.Task``, what a solver runs (``backend.core_task``): a masked pose and a stack of a
    masked position, an orientation and the centre of mass on panda, against the plain
    ``MaskedTask`` and ``TaskStack`` to 1e-12 (f, J, ⊖, ⊕, E = ∂e/∂θ, ∂J/∂θ_i), J and E against
    finite differences; the masked pose refuses E as the reference does, and a task refuses a
    model of another size."""
    model = panda_model()
    masked = make_task("pose", model, "panda_hand", mask=[1, 1, 1, 0, 0, 1])
    stack = tasks.TaskStack([make_task("position", model, "panda_hand", mask=[1, 0, 1]),
                             make_task("orientation", model, "panda_link6"), tasks.CenterOfMassTask(model)])
    core_model = backend.core_model(model)
    data = model.createData()
    for task, stacked in ((masked, 0), (stack, 3)):
        bound = backend.core_task(task)
        assert (bound.dim, bound.value_size, bound.nv, bound.stack_size) == (task.dim, task.value_size, model.nv,
                                                                              stacked)
        for q in configurations(model):
            x, jacobian = bound.kinematics(core_model, q)
            x_ref, jacobian_ref = plain_tasks.kinematics(task, data, q)
            np.testing.assert_allclose(x, x_ref, rtol=0, atol=REFERENCE_TOL)
            np.testing.assert_allclose(jacobian, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
            fd = tangent_fd(model, lambda qq, x0=x, b=bound: b.error(b.kinematics(core_model, qq)[0], x0), q)
            np.testing.assert_allclose(jacobian, fd, rtol=0, atol=FD_TOL)
            v = np.linspace(-0.2, 0.3, task.dim)
            x_d = bound.integrate(x, v)
            np.testing.assert_allclose(x_d, plain_tasks.integrate(task, x_ref, v), rtol=0, atol=REFERENCE_TOL)
            np.testing.assert_allclose(bound.error(x_d, x), plain_tasks.error(task, x_d, x_ref), rtol=0, atol=REFERENCE_TOL)
            if task is masked:  # a mask on a Lie group keeps no exact E (Newton refuses it, as the reference)
                with pytest.raises(clik_pin.InvalidArgument, match="masked task needs the full inner Jacobian"):
                    bound.error_jacobian(core_model, q, x_d)
            else:
                error_jacobian = bound.error_jacobian(core_model, q, x_d)
                np.testing.assert_allclose(error_jacobian, plain_tasks.error_jacobian(task, x_d, x_ref, jacobian_ref), rtol=0,
                                           atol=REFERENCE_TOL)
                fd = tangent_fd(model, lambda qq, x_d=x_d, b=bound: b.error(x_d, b.kinematics(core_model, qq)[0]), q)
                np.testing.assert_allclose(error_jacobian, fd, rtol=0, atol=FD_TOL)
            np.testing.assert_allclose(np.array(bound.jacobian_derivatives(core_model, q)),
                                       plain_tasks.jacobian_derivatives(task, data, q), rtol=0, atol=REFERENCE_TOL)
    elbow = clik_pin.load_robot("elbow3r").model
    with pytest.raises(clik_pin.InvalidArgument, match=r"built for a model with nv = 9, not 3"):
        backend.core_task(masked).kinematics(backend.core_model(elbow), pin.neutral(elbow))


@pytest.mark.parametrize("name", ["minimum-norm", "damped", "singularity-robust"])
def test_each_bound_inverse_kind_against_the_reference(name):
    """The core's inverse kinds as bound classes (``_core.MinimumNorm``, …, what a solver is built
    from: ``clik_pin.inverse.core_inverse``) on their own: J#·t against the plain class of the same name, to
    1e-12, for square and wide J, well conditioned or nearly singular (σ_min/σ_max 1, 1e-2, 1e-6); the
    minimum-norm one also against ``np.linalg.pinv``; and a singular J raises as the reference does.
    Round-off grows with κ(J) in both (LAPACK there, Eigen here), so the tolerance does too."""
    reference = inverses(panda_model())[name]
    bound = clik_pin.inverse.core_inverse(reference)
    assert isinstance(bound, backend.core.GeneralizedInverse) and type(bound).__name__ == type(reference).__name__
    rng = np.random.default_rng(5)
    for rows, columns in ((3, 3), (3, 7), (6, 9), (2, 6)):
        for smallest in (1.0, 1e-2, 1e-6):
            u, _ = np.linalg.qr(rng.standard_normal((rows, rows)))
            v, _ = np.linalg.qr(rng.standard_normal((columns, rows)))
            jacobian = (u * np.r_[np.ones(rows - 1), smallest]) @ v.T
            t = rng.standard_normal(rows)
            conditioned = max(REFERENCE_TOL, 1e-14 / smallest)  # round-off grows with κ(J) = 1/smallest
            np.testing.assert_allclose(bound.apply(jacobian, t), plain.apply(reference, jacobian, t), rtol=conditioned,
                                       atol=REFERENCE_TOL)
            if name == "minimum-norm":
                np.testing.assert_allclose(bound.apply(jacobian, t), np.linalg.pinv(jacobian) @ t, rtol=0,
                                           atol=1e-9 / smallest)
    singular = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 1.0]])
    if name == "minimum-norm":
        with pytest.raises(clik_pin.SingularJacobian):
            plain.apply(reference, singular, np.ones(3))
        with pytest.raises(clik_pin.SingularJacobian):
            bound.apply(singular, np.ones(3))


@pytest.mark.parametrize("name", ["task-priority posture", "task-priority centring"])
def test_each_bound_objective_against_the_reference(name):
    """The core's null-space objective as a bound class (``_core.Posture``, what a solver is built
    from: ``clik_pin.inverse.core_objective``): z(θ) against the plain ``Posture`` / ``JointCentering``, to
    1e-12, on panda and on the continuous-joint arm (whose θ ⊖ θ_ref is an angle on the circle);
    and a q_ref of another model's size is refused with the reference's message."""
    for model in (panda_model(), continuous_arm()):
        reference = inverses(model)[name].objective
        bound = clik_pin.inverse.core_objective(reference)
        assert isinstance(bound, backend.core.NullSpaceObjective)
        core_model = backend.core_model(model)
        rng = np.random.default_rng(11)
        for _ in range(5):
            q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) if model.nq == model.nv else \
                pin.integrate(model, pin.neutral(model), rng.uniform(-2.0, 2.0, model.nv))
            np.testing.assert_allclose(bound.velocity(core_model, q), reference.velocity(q), rtol=0, atol=REFERENCE_TOL)
    wrong = backend.core.Posture(1.0, np.zeros(3), [True] * 3)
    with pytest.raises(clik_pin.InvalidArgument, match=r"q_ref must have shape \(9,\)"):
        wrong.velocity(backend.core_model(panda_model()), np.zeros(9))


def test_the_bound_joint_limits_carry_the_reference_limits_and_a_solver_checks_them():
    """The joint limits a solver is built with (``_core.ClampLimits``, ``_core.SaturationLimits``:
    ``backend.core_limits``) hold what the ``JointClamp`` and ``VelocityBounds`` hold; a
    solver refuses limits of another model's sizes, and a run keeps one kind of limits, not both.
    (What the clamp and the saturation do is held to the reference run by run in
    tests/test_core_equality.py and tests/test_core_saturation.py.)"""
    model = panda_model()
    limits = JointLimits.from_model(model)
    speeds = np.full(model.nv, 1.5)
    description = JointClamp.of(limits, model.nv, velocity_limits=speeds, dt=0.01)
    np.testing.assert_array_equal(description.max_step, speeds * 0.01)
    clamp = backend.core_limits(description, None)
    assert type(clamp) is backend.core.ClampLimits
    np.testing.assert_array_equal(clamp.lower, limits.lower)
    np.testing.assert_array_equal(clamp.upper, limits.upper)
    np.testing.assert_array_equal(clamp.max_step, description.max_step)
    bounds = VelocityBounds(model, speeds)
    saturation = backend.core_limits(None, bounds)
    assert type(saturation) is backend.core.SaturationLimits
    assert (saturation.q_index, saturation.v_index) == (list(bounds.q_index), list(bounds.v_index))
    for name in ("lower", "upper", "max_speed"):
        np.testing.assert_array_equal(getattr(saturation, name), getattr(bounds, name))
    assert backend.core_limits(None, None) is None
    with pytest.raises(clik_pin.InvalidArgument, match="either clamped or saturated, not both"):
        backend.core_limits(description, bounds)
    _, _, law = build("panda", "position")
    config = backend.core_config(law.spec, get_method("ee"), None, None, 0.01)
    core_model = backend.core_model(model)
    with pytest.raises(clik_pin.InvalidArgument, match=r"joint limits must have shape \(nq,\)"):
        backend.core.Solver(core_model, **{**config, "limits": backend.core.ClampLimits(np.zeros(3), np.ones(3),
                                                                                   np.zeros(0))})
    with pytest.raises(clik_pin.InvalidArgument, match="must index"):
        backend.core.Solver(core_model, **{**config, "limits": backend.core.SaturationLimits(
            [model.nq], [0], np.zeros(1), np.ones(1), np.full(model.nv, np.inf))})
    with pytest.raises(clik_pin.InvalidArgument, match="limits are a clik_pin._core.ClampLimits, a SaturationLimits"):
        backend.core.Solver(core_model, **{**config, "limits": "clamp"})


@pytest.mark.parametrize("text", ["paper", "7", "tol:1e-9,cap:40"])
def test_each_bound_iteration_rule_and_solver_against_the_reference(text):
    """The core's iteration rule and implicit solvers as bound classes (``_core.IterationRule``,
    ``_core.FixedPoint``, ``_core.Newton``, ``_core.QuasiNewton``: what a solver is built from,
    ``backend.core_solver``): Algorithm 1's budget (eq. 52 for the paper's rule) and a Newton
    solve's cap and tolerance against the plain classes, and bad arguments refused."""
    rule = IterationRule.parse(text)
    bound = backend.core_rule(rule)
    for alpha in (0.0, 0.3, 2.5, 9.6, 19.9):
        assert bound.budget(alpha) == rule.budget(alpha)
    assert bound.newton_budget() == newton_budget(rule)
    fixed_point = backend.core_solver(FixedPoint(rule))
    assert type(fixed_point) is backend.core.FixedPoint and fixed_point.rule.budget(3.0) == rule.budget(3.0)
    newton = backend.core_solver(Newton(rule, guess="predictor", residual="task"))
    assert (type(newton), newton.exact) == (backend.core.Newton, True)
    assert (newton.guess, newton.residual) == ("predictor", "task")
    assert (newton.cap, newton.tol) == newton_budget(rule)
    quasi = backend.core_solver(QuasiNewton(rule))
    assert (type(quasi), quasi.exact) == (backend.core.QuasiNewton, False)
    assert (quasi.guess, quasi.residual) == ("current", "joint")
    assert isinstance(quasi, backend.core.ImplicitSolver) and backend.core_solver(None) is None
    with pytest.raises(clik_pin.InvalidArgument, match="too many iterations per step"):
        backend.core.IterationRule.from_paper().budget(1e12)
    with pytest.raises(clik_pin.InvalidArgument, match="unknown Newton guess 'sideways'"):
        backend.core.Newton(bound, guess="sideways")
    with pytest.raises(clik_pin.InvalidArgument, match="unknown residual space 'cartesian'"):
        backend.core.Newton(bound, residual="cartesian")
    with pytest.raises(clik_pin.InvalidArgument, match="iteration count must be at least 1"):
        backend.core.IterationRule.fixed(0)


@pytest.mark.parametrize(("robot", "kind"), [case for case in CASES if case[1] in ("position", "orientation", "pose")])
def test_task_error_jacobian_and_jacobian_derivatives(robot, kind):
    """E = ∂e/∂θ at fixed x_d (Newton's eq. 26) and ∂J/∂θ_i (Theorem 1's ν, eq. 16)."""
    model, task, law = build(robot, kind)
    probe = CoreProbe(law)
    data = model.createData()
    for q in configurations(model, task):
        x, jacobian = probe.task_kinematics(q)
        x_d = probe.task_integrate(x, np.linspace(0.1, -0.15, task.dim))  # a target off the current value
        error_jacobian = probe.task_error_jacobian(q, x_d)
        np.testing.assert_allclose(error_jacobian, plain_tasks.error_jacobian(task, x_d, x, jacobian), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq, x_d=x_d: probe.task_error(x_d, probe.task_kinematics(qq)[0]), q)
        np.testing.assert_allclose(error_jacobian, fd, rtol=0, atol=FD_TOL)
        derivatives = np.array(probe.task_jacobian_derivatives(q))  # [i] = ∂J/∂θ_i, (nv, dim, nv)
        np.testing.assert_allclose(derivatives, plain_tasks.jacobian_derivatives(task, data, q), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq: probe.task_kinematics(qq)[1], q)  # (dim, nv, nv), [..., i]
        np.testing.assert_allclose(derivatives, np.moveaxis(fd, -1, 0), rtol=0, atol=FD_TOL)


def inverses(model):
    q_ref = pin.neutral(model)
    return {
        "minimum-norm": MinimumNorm(),
        "damped": DampedLeastSquares(0.05),
        "singularity-robust": SingularityRobust(),
        "task-priority posture": TaskPriority(Posture(model, q_ref, 2.0)),
        "task-priority centring": TaskPriority(JointCentering(model, 1.5), DampedLeastSquares(0.02)),
    }


@pytest.mark.parametrize("name", ["minimum-norm", "damped", "singularity-robust", "task-priority posture",
                                  "task-priority centring"])
def test_each_inverse_against_the_reference_and_its_closed_form(name):
    """J# as the law applies it (``_core.Inverse``: ``clik_pin.inverse.core_law_inverse``), with task
    priority's objective, against the reference and the closed forms."""
    model = panda_model()
    core_model = backend.core_model(model)
    for kind in ("position", "pose"):
        inverse = inverses(model)[name]
        _, task, law = build("panda", kind, inverse=inverse)
        probe = CoreProbe(law)
        bound = clik_pin.inverse.core_law_inverse(inverse)
        for q in configurations(model, task):
            _, jacobian = probe.task_kinematics(q)
            t = np.linspace(-0.3, 0.4, task.dim)
            core = bound.apply(core_model, jacobian, t, q)
            np.testing.assert_allclose(core, plain.apply_at(inverse, jacobian, t, q), rtol=REFERENCE_TOL, atol=REFERENCE_TOL)
            pinv = np.linalg.pinv(jacobian)
            z = np.zeros(model.nv)
            if name.startswith("task-priority"):
                z = inverse.objective.velocity(q)
            if name in ("minimum-norm", "task-priority posture"):
                expected = pinv @ t + (np.eye(model.nv) - pinv @ jacobian) @ z
                np.testing.assert_allclose(core, expected, rtol=0, atol=1e-9)
            elif name == "damped":
                expected = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 0.05**2 * np.eye(task.dim), t)
                np.testing.assert_allclose(core, expected, rtol=0, atol=1e-9)
            if name in ("minimum-norm", "task-priority posture"):  # the exact inverses follow the task
                np.testing.assert_allclose(jacobian @ core, t, rtol=0, atol=1e-9)


@pytest.mark.parametrize("levels", [(6,), (3, 3), (2, 3, 1)])
@pytest.mark.parametrize("weighted", [False, True])
def test_the_bound_stack_inverse_against_the_reference(levels, weighted):
    """A stack's J# (``_core.Inverse`` with row weights √w and priority levels) against the plain
    ``StackInverse`` to 1e-12 on random 6×9 Jacobians (σ_min/σ_max down to 1e-2), and the strict
    priority it promises: with an exact first level, J₁·Δθ = t₁."""
    rng = np.random.default_rng(3)
    model = panda_model()
    core_model = backend.core_model(model)
    row_scale = rng.uniform(0.5, 2.0, 6) if weighted else None
    reference = StackInverse(MinimumNorm(), levels, row_scale)
    bound = clik_pin.inverse.core_law_inverse(reference)
    for smallest in (1.0, 1e-1, 1e-2):
        u, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        v, _ = np.linalg.qr(rng.standard_normal((9, 6)))
        jacobian = (u * np.geomspace(1.0, smallest, 6)) @ v.T
        t = rng.standard_normal(6)
        q = pin.neutral(model)
        core = bound.apply(core_model, jacobian, t, q)
        np.testing.assert_allclose(core, plain.apply(reference, jacobian, t), rtol=0, atol=REFERENCE_TOL / smallest)
        first = levels[0]
        np.testing.assert_allclose(jacobian[:first] @ core, t[:first], rtol=0, atol=1e-9 / smallest)


@pytest.mark.parametrize(("robot", "kind"), [case for case in CASES if case[1] in ("position", "orientation", "pose")])
def test_the_law_and_its_derivative_eq_26(robot, kind):
    """Δθ = J#(Δx_d + α(x_d ⊖ f)) (eqs. 8-9) and its exact derivative ∂Δθ/∂θ (eq. 26) by finite differences."""
    alpha = 4.0
    model, task, law = build(robot, kind, alpha=alpha)
    probe = CoreProbe(law)
    for q in configurations(model, task):
        x, jacobian = probe.task_kinematics(q)
        x_d = probe.task_integrate(x, np.linspace(0.05, -0.08, task.dim))
        dx_d = np.linspace(0.2, -0.1, task.dim)
        velocity = probe.law_velocity(q, x_d, dx_d)
        expected = np.linalg.pinv(jacobian) @ (dx_d + alpha * probe.task_error(x_d, x))
        np.testing.assert_allclose(velocity, expected, rtol=0, atol=1e-9)
        law.path = DesiredPath(x_d=np.stack([x_d, x_d]), dx_d=np.stack([dx_d, dx_d]), dt=0.01)
        kinematics = law.evaluate(q)
        np.testing.assert_allclose(velocity, law.velocity(kinematics, 0), rtol=0, atol=REFERENCE_TOL)
        exact = probe.law_velocity_jacobian(q, x_d, dx_d, True)
        reference = law.velocity_jacobian(kinematics, law.velocity(kinematics, 0), 0)
        np.testing.assert_allclose(exact, reference, rtol=0, atol=1e-10)
        fd = tangent_fd(model, lambda qq, x_d=x_d, dx_d=dx_d: probe.law_velocity(qq, x_d, dx_d), q)
        np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-5)
        projector = np.linalg.pinv(jacobian) @ jacobian
        np.testing.assert_allclose(probe.law_velocity_jacobian(q, x_d, dx_d, False), -alpha * projector,
                                   rtol=0, atol=1e-9)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kinds=st.lists(st.sampled_from(sorted(JOINTS)), min_size=6, max_size=8), data=st.data(),
       kind=st.sampled_from(["position", "pose"]))
def test_random_arms_task_and_law_derivatives(kinds, data, kind):
    lengths = data.draw(st.lists(st.floats(0.05, 0.4), min_size=len(kinds), max_size=len(kinds)))
    model = serial_arm(kinds, lengths)
    task = make_task(kind, model, "tip")
    x = task.value(model.createData(), pin.neutral(model))
    law = ClikLaw(task, DesiredPath(x_d=np.stack([x, x]), dx_d=np.zeros((2, task.dim)), dt=0.01), 2.0)
    probe = CoreProbe(law)
    q = pin.integrate(model, pin.neutral(model), np.array(data.draw(
        st.lists(st.floats(-1.0, 1.0), min_size=model.nv, max_size=model.nv))))
    x, jacobian = probe.task_kinematics(q)
    if np.linalg.svd(jacobian, compute_uv=False)[-1] < 1e-2:
        return  # near a singularity finite differences of J# say little
    np.testing.assert_allclose(jacobian, plain_tasks.kinematics(task, model.createData(), q)[1], rtol=0, atol=REFERENCE_TOL)
    fd = tangent_fd(model, lambda qq: probe.task_error(probe.task_kinematics(qq)[0], x), q)
    np.testing.assert_allclose(jacobian, fd, rtol=0, atol=FD_TOL)
    x_d = probe.task_integrate(x, np.full(task.dim, 0.02))
    dx_d = np.zeros(task.dim)
    exact = probe.law_velocity_jacobian(q, x_d, dx_d, True)
    fd = tangent_fd(model, lambda qq: probe.law_velocity(qq, x_d, dx_d), q)
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-4 * max(1.0, np.abs(exact).max()))


def test_the_reference_is_what_the_tests_compare_and_nothing_at_run_time_imports_it():
    """A run (with its limits saturated) and a controller's cycle load neither the reference's runs nor
    its law, saturated law and stack derivative (their core is built from ``law_spec.LawSpec``)."""
    import subprocess
    import sys

    plain = ["clik_pin.reference", "clik_pin.reference.law", "clik_pin.reference.saturated", "clik_pin.reference.stack_derivative"]
    code = ("import sys, clik_pin, numpy as np\n"
            "clik_pin.run('elbow3r', 'ee', clik_pin.straight_line([0, -1, 1], [0, 0.1, 0], 5, 0.1), "
            "[0, 0, 1.57], warn=False)\n"
            "clik_pin.run('panda', 'panda_hand', np.array([0.35, 0.05, 0.55]), task='position', warn=False)\n"
            "c = clik_pin.ClikController('elbow3r', 'ee', task='position', method='et')\n"
            "x = c.value([0, 0.3, 1.5])\n"
            "c.step([0, 0.3, 1.5], x, np.zeros(3), x, np.zeros(3))\n"
            f"print([name for name in {plain!r} if name in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


# ------------------------------------------------------------------ one step of each method and solver


@pytest.mark.parametrize("method", ["ee", "ie", "et", "it", "theta"])
@pytest.mark.parametrize("solver", ["fixed-point", "newton", "quasi-newton"])
def test_one_step_of_each_method_and_solver(method, solver):
    """θ[k+1] of one control cycle against the reference, and against the update law (11) it must satisfy.

    Independent truth: with Δθ(θ, j) the law at sample j (the core's own law probe, itself held to
    the reference above), θ[k+1] = θ[k] ⊕ T_s·((1 − ϑ)·Δθ(θ[k], k) + ϑ·Δθ(θ[k+1], k+1)) for the
    implicit methods (ϑ = 1, ½, 0.6), solved to 1e-12; the explicit ones stop at Algorithm 1's step 1,
    eq. (13): Δθ[k+1] = J#(θ[k])·t(θ[k], k+1), the next sample's law at θ[k] itself (ET: ϑ = ½, eq. 39;
    EE: ϑ = 0).
    """
    from clik_pin.reference import ReferenceController

    model = panda_model()
    dt, alpha = 0.01, 5.0
    theta = 0.6 if method == "theta" else None
    weight = {"ee": 0.0, "ie": 1.0, "et": 0.5, "it": 0.5, "theta": 0.6}[method]
    options = dict(task="pose", method=method, theta=theta, alpha=alpha, solver=solver, dt=dt, limits="off",
                   iterations="tol:1e-13,cap:200")
    core = clik_pin.ClikController(model, "panda_hand", **options)
    plain = ReferenceController(model, "panda_hand", **options)
    _, task, law = build("panda", "pose", alpha=alpha)
    probe = CoreProbe(law)
    for q in configurations(model, task, count=2):
        x = probe.task_kinematics(q)[0]
        x_d = probe.task_integrate(x, np.linspace(0.02, -0.03, 6))
        dx_d = np.linspace(0.1, -0.05, 6)
        x_next = probe.task_integrate(x_d, dt * dx_d)
        q_core = core.step(q, x_d, dx_d, x_next, dx_d)
        q_plain = plain.step(q, x_d, dx_d, x_next, dx_d)
        np.testing.assert_allclose(q_core, q_plain, rtol=0, atol=1e-12)
        first = probe.law_velocity(q, x_d, dx_d)
        later = q if method in ("ee", "et") else q_core  # eq. (13) at θ[k]; the implicit solution
        second = probe.law_velocity(later, x_next, dx_d)
        expected = pin.integrate(model, q, dt * ((1.0 - weight) * first + weight * second))
        np.testing.assert_allclose(q_core, expected, rtol=0, atol=1e-11)


# ------------------------------------------------------------------ the SNS saturation


@pytest.mark.parametrize("kind", ["position", "pose", "stack of two levels"])
def test_the_saturation_against_the_reference_and_what_it_guarantees(kind):
    """SNS (Flacco et al. 2015, Alg. 1): Δθ inside the box, held joints on a bound, J·Δθ = s·t; same as the reference.

    Boxes of three widths: wide (nothing held, s = 1, Δθ = J#t), tight on a few joints (joints held,
    the task still followed, s = 1), tight on all (the task scaled, s < 1).
    """
    from clik_pin.reference.sns import saturate
    from clik_pin.tasks import OrientationTask, PositionTask, StackedTask, TaskStack

    model = panda_model()
    if kind == "stack of two levels":
        task = TaskStack([StackedTask(PositionTask(model, "panda_hand"), "hand", 1.0, 1),
                          StackedTask(OrientationTask(model, "panda_hand"), "grip", 1.0, 2)])
        x = np.tile(task.value(model.createData(), pin.neutral(model)), (2, 1))  # the grip's quaternion a unit one
        law = ClikLaw(task, DesiredPath(x_d=x, dx_d=np.zeros((2, 6)), dt=0.01), 3.0)
    else:
        _, task, law = build("panda", kind)
    inverse = law.inverse
    probe = CoreProbe(law)
    seen = {"free": 0, "held": 0, "scaled": 0}
    for q in configurations(model, task, count=3):
        _, jacobian = probe.task_kinematics(q)
        t = np.linspace(-0.6, 0.8, task.dim)
        free = plain.apply(inverse, jacobian, t)
        for width in (10.0 * np.abs(free).max(), 0.5 * np.abs(free).max(), 0.05 * np.abs(free).max()):
            upper = np.full(model.nv, 10.0 * np.abs(free).max())
            upper[:3] = width
            if width < 0.1 * np.abs(free).max():
                upper[:] = width
            lower = -upper
            velocity, held, scale, critical = probe.saturate(jacobian, t, lower, upper)
            levels = task.level_sizes() if isinstance(task, TaskStack) else ()
            reference = saturate(jacobian, t, lower, upper, lambda j, v: plain.apply(inverse, j, v), level_sizes=levels)
            np.testing.assert_allclose(velocity, reference.velocity, rtol=1e-10, atol=1e-11)
            assert np.array_equal(held.astype(bool), reference.saturated)
            assert scale == pytest.approx(reference.scale, abs=1e-12) and critical == reference.critical
            assert np.all(velocity >= lower - 1e-12) and np.all(velocity <= upper + 1e-12)
            held = held.astype(bool)
            on_bound = np.isclose(velocity[held], lower[held], atol=1e-12) | np.isclose(velocity[held], upper[held],
                                                                                         atol=1e-12)
            assert np.all(on_bound)
            if isinstance(task, TaskStack):
                # the first level's rows (the lower one is singularity-robust, damped where its
                # projected Jacobian is ill-conditioned): kept whole while the lower level is
                # scaled, or scaled themselves with the lower level dropped (lowest level first)
                # scaled themselves with the lower level dropped (lowest level first); with s = 0 and
                # neither fitting, only the held joints move (Δθ = Δθ_S)
                rows = task.member("hand").rows
                followed = jacobian[rows] @ velocity
                assert (np.allclose(followed, t[rows], atol=1e-9) or np.allclose(followed, scale * t[rows], atol=1e-9)
                        or (scale == 0.0 and np.all(velocity[~held] == 0.0)))
            else:
                np.testing.assert_allclose(jacobian @ velocity, scale * t, rtol=0, atol=1e-9)
            seen["scaled" if scale < 1 else "held" if held.any() else "free"] += 1
    assert all(count > 0 for count in seen.values()), seen


def _jacobian_with_singular_values(rng: np.random.Generator, values: np.ndarray, columns: int) -> np.ndarray:
    """A (len(values), columns) matrix with the given singular values and random singular vectors."""
    rows = len(values)
    u, _ = np.linalg.qr(rng.standard_normal((rows, rows)))
    v, _ = np.linalg.qr(rng.standard_normal((columns, rows)))
    return u @ np.diag(values) @ v.T


@settings(max_examples=200, deadline=None)
@given(rows=st.integers(1, 8), extra=st.integers(0, 3), seed=st.integers(0, 2**32 - 1),
       log_ratio=st.floats(-9.0, 0.0), clustered=st.booleans())
# two singular values at 1e-9 of the largest: J·Jᵀ's minors and determinant are all round-off, and
# their ratio looked like a well-conditioned λ_min (a bound of 0.073 for 1e-9) until the bound took
# tr(G⁻¹) from a backward-stable factorization instead
@example(rows=3, extra=0, seed=0, log_ratio=-9.0, clustered=True)
def test_the_recorded_singular_measure_is_exact_where_the_verdict_reads_it(rows, extra, seed, log_ratio, clustered):
    """The σ_min/σ_max a run records (``_core.recorded_singular_measure``) against numpy's SVD, on
    matrices of known singular values from ratio 1 down to 1e-9, spread or clustered at both ends:
    equal to 1e-12 below ``EXACT_MEASURE_BELOW``; at or above it, a lower bound of the value that is
    itself at or above the threshold and within a factor ``rows`` of the value (λ_min ≥ 1/tr(G⁻¹) ≥
    λ_min/m, λ_max ≤ tr G ≤ m·λ_max for the m×m Gram matrix G)."""
    rng = np.random.default_rng(seed)
    smallest = 10.0 ** log_ratio
    middle = np.full(max(rows - 2, 0), smallest) if clustered else 10.0 ** rng.uniform(log_ratio, 0.0, max(rows - 2, 0))
    values = np.sort(np.concatenate([[1.0], middle, [smallest]]))[::-1] if rows > 1 else np.ones(1)
    jacobian = 3.0 * _jacobian_with_singular_values(rng, values, rows + extra)
    exact = np.linalg.svd(jacobian, compute_uv=False)
    exact = exact[-1] / exact[0]
    recorded = backend.core.recorded_singular_measure(jacobian)
    threshold = backend.core.EXACT_MEASURE_BELOW
    if exact < threshold:
        assert recorded == pytest.approx(exact, rel=0, abs=1e-12)
    else:
        assert threshold <= recorded <= exact * (1 + 1e-12)
        assert recorded >= exact / rows * (1 - 1e-12)


def test_the_recorded_singular_measure_of_degenerate_jacobians():
    """J = 0 records 0, a non-finite J NaN, a tall J (more rows than joints) σ_min/σ_max of its
    rows' span as numpy computes it (exact: its Gram matrix is singular), a single row 1."""
    measure = backend.core.recorded_singular_measure
    assert measure(np.zeros((3, 7))) == 0.0
    assert np.isnan(measure(np.full((3, 7), np.nan)))
    tall = np.random.default_rng(3).standard_normal((6, 4))
    values = np.linalg.svd(tall, compute_uv=False)
    assert measure(tall) == pytest.approx(values[-1] / values[0], rel=0, abs=1e-12)
    assert measure(np.array([[0.3, -2.0, 1.0]])) == 1.0
