"""Task stacks (issue 22): several tasks as one task function, weighted and prioritised.

Held against independent truths: a stack of one task runs bit for bit as that task; the
weighted level's step is the closed-form weighted least-squares solution (normal equations);
with priorities the higher level's task velocity is exactly its own whatever the lower level
asks; Newton's stack derivative (eq. 26) against central finite differences; the centre of mass
against Pinocchio's own functions and finite differences; a relative task unchanged when both
its frames move together; on talos, the feet held to 1e-9 m (Pinocchio's forward kinematics)
while the free base moves. The core and the plain reference agree to 1e-12 on each piece.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from core_probe import CoreProbe
from test_core_components import REFERENCE_TOL, configurations, tangent_fd

import clik_pin
from clik_pin.reference import inverse as plain
from clik_pin import defaults
from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import DampedLeastSquares, MinimumNorm, SingularityRobust, StackInverse
from clik_pin.reference.law import ClikLaw
from clik_pin.paths import DesiredPath
from clik_pin.reference.saturated import SaturatedLaw
from clik_pin.saturation import VelocityBounds
from clik_pin.tasks import (
    CenterOfMassTask,
    MaskedTask,
    OrientationTask,
    PlanarPoseTask,
    PoseTask,
    PositionTask,
    RelativePoseTask,
    RelativePositionTask,
    StackedTask,
    TaskStack,
)


def core_and_law(task, inverse=None, alpha: float = 3.0):
    """The reference law of ``task`` (its stack's inverse combined), at the task's neutral value."""
    model = task.model
    x = task.value(model.createData(), pin.neutral(model))
    path = DesiredPath(x_d=np.stack([x, x]), dx_d=np.zeros((2, task.dim)), dt=0.01)
    law = ClikLaw(task, path, alpha, inverse=inverse if inverse is not None else MinimumNorm())  # combined there
    return law


@pytest.fixture(scope="module")
def panda():
    return clik_pin.load_robot("panda").model


@pytest.fixture(scope="module")
def elbow():
    return clik_pin.load_robot("elbow3r").model


@pytest.mark.parametrize("method", ["ee", "ie", "et", "it", "theta"])
@pytest.mark.parametrize("solver", ["fixed-point", "newton", "quasi-newton"])
def test_a_stack_of_one_task_runs_bit_for_bit_as_the_task(panda, method, solver):
    target = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.0, 0.2), np.array([0.4, 0.1, 0.5]))
    theta = 0.6 if method == "theta" else None
    alone = clik_pin.run("panda", "panda_hand", target, method=method, theta=theta, solver=solver, warn=False)
    stack = TaskStack([PoseTask(panda, "panda_hand")])
    stacked = clik_pin.run("panda", None, alone.x_desired[-1], task=stack, method=method, theta=theta, solver=solver,
                           warn=False)
    assert stacked.status == alone.status == "ok"
    assert np.array_equal(stacked.q, alone.q)
    assert np.array_equal(stacked.error, alone.error)
    assert stacked.params["task"] == "stack" and stacked.params["stack"][0]["name"] == "pose:panda_hand"


def test_one_weighted_level_is_the_weighted_least_squares_step(elbow):
    """Two position tasks on a 3-joint arm (6 rows > 3): Δθ = (JᵀWJ)⁻¹JᵀWt, and the weights matter."""
    steps = {}
    for weight in (1.0, 9.0):
        stack = TaskStack([StackedTask(PositionTask(elbow, "ee"), "tip", weight),
                           StackedTask(PositionTask(elbow, "link3"), "elbow", 1.0)])
        law = core_and_law(stack, DampedLeastSquares(0.0))
        probe = CoreProbe(law)
        for q in configurations(elbow, count=3):
            _, jacobian = probe.task_kinematics(q)
            t = np.linspace(-0.3, 0.4, stack.dim)
            w = np.diag(np.repeat([weight, 1.0], 3))
            expected = np.linalg.solve(jacobian.T @ w @ jacobian, jacobian.T @ w @ t)
            core = probe.inverse_apply(jacobian, t, q)
            np.testing.assert_allclose(core, expected, rtol=0, atol=1e-9)
            np.testing.assert_allclose(core, plain.apply(law.inverse, jacobian, t), rtol=0, atol=REFERENCE_TOL)
            steps.setdefault(weight, []).append(core)
    assert np.abs(np.array(steps[9.0]) - np.array(steps[1.0])).max() > 1e-3  # the weight moves the step


def priority_stack(model, lower_kind="orientation"):
    lower = OrientationTask(model, "panda_hand") if lower_kind == "orientation" else PositionTask(model, "panda_link4")
    high = PositionTask(model, "panda_hand")
    return TaskStack([StackedTask(lower, "low", 1.0, 2), StackedTask(high, "high", 1.0, 1)])


def test_priorities_keep_the_higher_level_whatever_the_lower_asks(panda):
    stack = priority_stack(panda)
    assert [m.name for m in stack.members] == ["high", "low"] and stack.level_sizes() == (3, 3)
    law = core_and_law(stack)
    probe = CoreProbe(law)
    assert isinstance(law.inverse, StackInverse) and law.inverse.prioritized
    high, low = stack.member("high").rows, stack.member("low").rows
    tracked = 0
    for q in configurations(panda, stack, count=6):
        _, jacobian = probe.task_kinematics(q)
        t_high = np.array([0.1, -0.2, 0.05])
        for t_low in (np.array([0.3, 0.1, -0.2]), np.array([-2.0, 1.5, 0.7])):
            t = np.concatenate([t_high, t_low])
            core = probe.inverse_apply(jacobian, t, q)
            np.testing.assert_allclose(core, plain.apply(law.inverse, jacobian, t), rtol=1e-10, atol=REFERENCE_TOL)
            np.testing.assert_allclose(jacobian[high] @ core, t_high, rtol=0, atol=1e-12)
        # 7 joints, 6 rows: where the null space of the hand's position reaches the orientation well
        # (σ_min(J_low·P_high) ≥ ε, the singularity-robust threshold: no damping), it is tracked exactly
        projector = np.eye(panda.nv) - np.linalg.pinv(jacobian[high]) @ jacobian[high]
        if np.linalg.svd(jacobian[low] @ projector, compute_uv=False)[-1] >= 0.05:
            tracked += 1
            np.testing.assert_allclose(jacobian[low] @ probe.inverse_apply(jacobian, t, q), t_low, rtol=0, atol=1e-9)
    assert tracked >= 1


def test_a_conflicting_lower_level_is_damped_not_forced(elbow):
    """On 3 joints a second position task has no null space left: the tip is kept, the elbow waits."""
    stack = TaskStack([StackedTask(PositionTask(elbow, "ee"), "tip", 1.0, 1),
                       StackedTask(PositionTask(elbow, "link3"), "elbow", 1.0, 2)])
    law = core_and_law(stack)
    probe = CoreProbe(law)
    for q in configurations(elbow, PositionTask(elbow, "ee"), count=3):
        _, jacobian = probe.task_kinematics(q)
        t = np.array([0.1, -0.1, 0.05, 5.0, 5.0, 5.0])
        core = probe.inverse_apply(jacobian, t, q)
        np.testing.assert_allclose(jacobian[:3] @ core, t[:3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(core, plain.apply(law.inverse, jacobian, t), rtol=0, atol=1e-10)


def test_newton_stack_derivative_eq_26_against_finite_differences(panda):
    """A weighted level (position and orientation, 6 rows, 7 joints): the rows enter eq. (26) scaled by √w."""
    alpha = 4.0
    stack = TaskStack([StackedTask(PositionTask(panda, "panda_hand"), "hand", 4.0),
                       StackedTask(OrientationTask(panda, "panda_hand"), "grip", 0.25)])
    law = core_and_law(stack, alpha=alpha)
    probe = CoreProbe(law)
    for q in configurations(panda, stack, count=3):
        check_law_derivative(panda, law, probe, q, *sample(probe, stack, q), fd_tol=1e-5)


def check_law_derivative(model, law, probe, q, x_d, dx_d, fd_tol):
    """The core's ∂Δθ/∂θ at one sample against central differences of its Δθ(θ) and against the reference's.

    Returns the core's derivative and the reference law's kinematics at q.
    """
    exact = probe.law_velocity_jacobian(q, x_d, dx_d, True)
    fd = tangent_fd(model, lambda qq: probe.law_velocity(qq, x_d, dx_d), q)
    np.testing.assert_allclose(exact, fd, rtol=0, atol=fd_tol)
    law.path = DesiredPath(x_d=np.stack([x_d, x_d]), dx_d=np.stack([dx_d, dx_d]), dt=0.01)
    kinematics = law.evaluate(q)
    reference = law.velocity_jacobian(kinematics, law.velocity(kinematics, 0), 0)
    np.testing.assert_allclose(exact, reference, rtol=0, atol=1e-10)
    return exact, kinematics


def prioritized_case(model, case):
    """A prioritized stack on panda and its reference law, for Newton's derivative.

    ``two levels``: the hand's position over its orientation (3 + 3 rows, 7 joints). ``damped``:
    three weighted levels; the second's damping is active and varies with σ_min (ε = 3), so
    ∂(λ²) enters, and the third (the elbow, left one joint) is rank-deficient. ``rank-deficient``:
    the hand's pose over the elbow's position, which keeps one joint for 3 rows (σ_min ≡ 0,
    λ = λ_max).
    """
    hand, grip, elbow = PositionTask(model, "panda_hand"), OrientationTask(model, "panda_hand"), \
        PositionTask(model, "panda_link4")
    lower = None
    if case == "two levels":
        members = [StackedTask(hand, "hand", 1.0, 1), StackedTask(grip, "grip", 1.0, 2)]
    elif case == "damped":
        members = [StackedTask(hand, "hand", 4.0, 1), StackedTask(grip, "grip", 0.5, 2),
                   StackedTask(elbow, "elbow", 1.0, 3)]
        lower = SingularityRobust(threshold=3.0, max_damping=0.3)
    else:
        members = [StackedTask(PoseTask(model, "panda_hand"), "hand", 1.0, 1), StackedTask(elbow, "elbow", 1.0, 2)]
    stack = TaskStack(members)
    x = stack.value(model.createData(), pin.neutral(model))
    path = DesiredPath(x_d=np.stack([x, x]), dx_d=np.zeros((2, stack.dim)), dt=0.01)
    law = ClikLaw(stack, path, 3.0, inverse=MinimumNorm())
    if lower is not None:
        law.inverse.lower = lower
    return stack, law


def sample(probe, stack, q):
    """A desired value and velocity near f(q), of the stack's sizes (``probe``: the law's CoreProbe)."""
    x, _ = probe.task_kinematics(q)
    return probe.task_integrate(x, np.linspace(0.05, -0.08, stack.dim)), np.linspace(0.2, -0.1, stack.dim)


@pytest.mark.parametrize("case", ["two levels", "damped", "rank-deficient"])
def test_newton_prioritized_stack_derivative_against_finite_differences(panda, case):
    """∂Δθ/∂θ through the levels' recursion, projectors and damping included, against central differences.

    The core against finite differences of its own Δθ(θ) and against the reference's derivative;
    quasi-Newton's −αJ#J is far from it (the test would notice a derivative that fell back to it).
    """
    stack, law = prioritized_case(panda, case)
    probe = CoreProbe(law)
    for q in configurations(panda, stack.members[0].task, count=3):  # the first level well conditioned
        x_d, dx_d = sample(probe, stack, q)
        exact, kinematics = check_law_derivative(panda, law, probe, q, x_d, dx_d, fd_tol=1e-6)
        if case == "damped":  # level 2 full rank with 0 < σ_min < ε: λ varies with θ
            block = (law.inverse.row_scale[:, None] * kinematics.jacobian)[3:6]
            high = law.inverse.row_scale[:3, None] * kinematics.jacobian[:3]
            block = block @ (np.eye(panda.nv) - np.linalg.pinv(high) @ high)
            assert 1e-3 < np.linalg.svd(block, compute_uv=False)[-1] < 3.0, "∂(λ²) would go untested"
        assert np.abs(probe.law_velocity_jacobian(q, x_d, dx_d, False) - exact).max() > 1e-2


def held_box(velocity):
    """A velocity box that holds the joint moving fastest at half its speed and leaves the others free."""
    lower, upper = np.full(velocity.size, -1e3), np.full(velocity.size, 1e3)
    fastest = int(np.argmax(np.abs(velocity)))
    if velocity[fastest] > 0:
        upper[fastest] = 0.5 * velocity[fastest]
    else:
        lower[fastest] = 0.5 * velocity[fastest]
    return lower, upper


def test_newton_prioritized_derivative_with_held_joints_against_finite_differences(panda):
    """Under a velocity box that holds a joint (SNS, the whole stack still followed): the saturated law's derivative.

    Core against central differences of its saturated Δθ(θ) and against the reference's; then, in
    boxes tight enough that a level is scaled (s < 1, held set and s fixed in the derivative, as for
    one task), core against reference.
    """
    stack, law = prioritized_case(panda, "two levels")
    probe = CoreProbe(law)
    saturated = SaturatedLaw(law, VelocityBounds(panda), 1.0)
    turn = np.array([0.05, -0.04, 0.03, 1.5, -1.2, 0.9])  # a small hand motion, a large turn: levels get scaled
    checked, levels_scaled = 0, set()
    for q in configurations(panda, stack.members[0].task, count=4):
        near = sample(probe, stack, q)
        for fraction in (None, 0.4, 0.2, 0.1):
            x_d, dx_d = near if fraction is None else (probe.task_kinematics(q)[0], turn)
            law.path = DesiredPath(x_d=np.stack([x_d, x_d]), dx_d=np.stack([dx_d, dx_d]), dt=0.01)
            free_velocity = probe.law_velocity(q, x_d, dx_d)
            if fraction is None:
                lower, upper = held_box(free_velocity)
            else:
                upper = np.full(panda.nv, fraction * np.abs(free_velocity).max())
                lower = -upper
            saturated.set_box(lower, upper, 0)
            kinematics = law.evaluate(q)
            result = saturated.saturation(kinematics, 0)
            core = probe.law_velocity_jacobian(q, x_d, dx_d, True, lower, upper)
            reference = saturated.velocity_jacobian(kinematics, result.velocity, 0)
            np.testing.assert_allclose(probe.law_velocity(q, x_d, dx_d, lower, upper), result.velocity,
                                       rtol=0, atol=1e-11)
            np.testing.assert_allclose(core, reference, rtol=0, atol=1e-9)
            if fraction is None:
                assert result.saturated.any() and result.scale == 1.0
                fd = tangent_fd(panda, lambda qq, x_d=x_d, dx_d=dx_d, lower=lower, upper=upper:
                                probe.law_velocity(qq, x_d, dx_d, lower, upper), q)
                np.testing.assert_allclose(core, fd, rtol=0, atol=1e-6)
                assert np.all(core[result.saturated] == 0.0)  # a held joint's velocity is its bound's
                checked += 1
            elif 0.0 < result.scale < 1.0:
                levels_scaled.add(result.level)
    assert checked == 4
    assert levels_scaled == {0, 1}, "a scaled level's derivative went untested"


def test_newton_refuses_tasks_without_derivatives(panda):
    q0 = defaults.start_posture(clik_pin.load_robot("panda")).q
    stack = TaskStack([StackedTask(CenterOfMassTask(panda), "balance"),
                       StackedTask(PlanarPoseTask(panda, "panda_hand"), "flat", 1.0)])
    with pytest.raises(InvalidArgument, match="'flat'"):
        clik_pin.run("panda", None, stack.value(panda.createData(), q0), q0, task=stack, solver="newton")


def test_centre_of_mass_against_pinocchio_and_finite_differences(panda):
    task = CenterOfMassTask(panda)
    law = core_and_law(task)
    probe = CoreProbe(law)
    data = panda.createData()
    for q in configurations(panda, count=3):
        x, jacobian = probe.task_kinematics(q)
        np.testing.assert_allclose(x, pin.centerOfMass(panda, panda.createData(), q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(jacobian, pin.jacobianCenterOfMass(panda, panda.createData(), q), rtol=0, atol=1e-15)
        x_ref, jacobian_ref = task.kinematics(data, q)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(jacobian, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(panda, lambda qq: pin.centerOfMass(panda, panda.createData(), qq), q)
        np.testing.assert_allclose(jacobian, fd, rtol=0, atol=2e-9)
        derivatives = np.array(probe.task_jacobian_derivatives(q))  # (nv, 3, nv), [k] = ∂J/∂θ_k
        np.testing.assert_allclose(derivatives, task.jacobian_derivatives(data, q), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(panda, lambda qq: probe.task_kinematics(qq)[1], q)
        np.testing.assert_allclose(derivatives, np.moveaxis(fd, -1, 0), rtol=0, atol=2e-6)


@pytest.fixture(scope="module")
def talos():
    return clik_pin.load_robot("talos")


@pytest.mark.parametrize("kind", [RelativePoseTask, RelativePositionTask])
def test_relative_task_follows_both_frames(talos, kind):
    """Value, J and ∂J against the reference and finite differences; moving both frames (the base) changes nothing."""
    model = talos.model
    task = kind(model, "gripper_left_base_link", "gripper_right_base_link")
    law = core_and_law(task)
    probe = CoreProbe(law)
    data = model.createData()
    for q in configurations(model, count=2):
        x, jacobian = probe.task_kinematics(q)
        x_ref, jacobian_ref = task.kinematics(data, q)
        np.testing.assert_allclose(x, x_ref, rtol=0, atol=REFERENCE_TOL)
        np.testing.assert_allclose(jacobian, jacobian_ref, rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq, x=x: probe.task_error(probe.task_kinematics(qq)[0], x), q)
        np.testing.assert_allclose(jacobian, fd, rtol=0, atol=2e-6)
        base_move = np.zeros(model.nv)
        base_move[:6] = [0.3, -0.2, 0.1, 0.4, -0.3, 0.5]
        moved = pin.integrate(model, q, base_move)
        np.testing.assert_allclose(probe.task_error(probe.task_kinematics(moved)[0], x), 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacobian[:, :6], 0.0, rtol=0, atol=1e-12)
        derivatives = np.array(probe.task_jacobian_derivatives(q))
        np.testing.assert_allclose(derivatives, task.jacobian_derivatives(data, q), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq: probe.task_kinematics(qq)[1], q)
        np.testing.assert_allclose(derivatives, np.moveaxis(fd, -1, 0), rtol=0, atol=2e-6)
        x_d = probe.task_integrate(x, np.linspace(0.05, -0.04, task.dim))
        error_jacobian = probe.task_error_jacobian(q, x_d)
        np.testing.assert_allclose(error_jacobian, task.error_jacobian(x_d, x, jacobian), rtol=0, atol=REFERENCE_TOL)
        fd = tangent_fd(model, lambda qq, x_d=x_d: probe.task_error(x_d, probe.task_kinematics(qq)[0]), q)
        np.testing.assert_allclose(error_jacobian, fd, rtol=0, atol=2e-6)


def talos_stack(model, hand_level: int = 2) -> TaskStack:
    return TaskStack([
        StackedTask(PoseTask(model, "left_sole_link"), "left_foot", 1.0, 1),
        StackedTask(PoseTask(model, "right_sole_link"), "right_foot", 1.0, 1),
        StackedTask(MaskedTask(CenterOfMassTask(model), [1, 1, 0]), "com", 1.0, 1),
        StackedTask(PositionTask(model, "gripper_left_base_link"), "hand", 1.0, hand_level),
    ])


def assert_feet_held(model, q_first, q_last, tol: float = 1e-9):
    """talos's soles at q_last where they are at q_first, to ``tol`` m and rad (Pinocchio's forward kinematics).

    Returns the data at q_last.
    """
    first, last = model.createData(), model.createData()
    pin.framesForwardKinematics(model, first, q_first)
    pin.framesForwardKinematics(model, last, q_last)
    for foot in ("left_sole_link", "right_sole_link"):
        frame = model.getFrameId(foot)
        assert np.linalg.norm(last.oMf[frame].translation - first.oMf[frame].translation) < tol, foot
        assert np.linalg.norm(pin.log3(last.oMf[frame].rotation.T @ first.oMf[frame].rotation)) < tol, foot
    return last


def test_talos_feet_stay_put_while_the_free_base_moves(talos):
    model = talos.model
    stack = talos_stack(model)
    q0 = defaults.start_posture(talos).q
    start = stack.value(model.createData(), q0)
    target = start.copy()
    target[stack.member("hand").values] += [0.10, 0.0, 0.0]
    result = clik_pin.run(talos, None, target, q0, task=stack, free_base=True, warn=False)
    assert result.status == "ok"
    last = assert_feet_held(model, result.q[0], result.q[-1])
    hand = model.getFrameId("gripper_left_base_link")
    assert np.linalg.norm(last.oMf[hand].translation - target[stack.member("hand").values]) < 1e-6
    assert np.linalg.norm(result.q[-1][:3] - result.q[0][:3]) > 1e-3  # the base moved
    com = pin.centerOfMass(model, model.createData(), result.q[-1])
    np.testing.assert_allclose(com[:2], pin.centerOfMass(model, model.createData(), q0)[:2], rtol=0, atol=1e-6)


def test_a_stack_refuses_what_it_cannot_stack(panda):
    hand = PositionTask(panda, "panda_hand")
    with pytest.raises(InvalidArgument, match="at least one task"):
        TaskStack([])
    with pytest.raises(InvalidArgument, match="unique; repeated: a"):
        TaskStack([StackedTask(hand, "a"), StackedTask(hand, "a")])
    with pytest.raises(InvalidArgument, match="weight of 'a' must be a finite number > 0"):
        TaskStack([StackedTask(hand, "a", 0.0)])
    with pytest.raises(InvalidArgument, match="level of 'a' must be an integer >= 1"):
        TaskStack([StackedTask(hand, "a", 1.0, 0)])
    with pytest.raises(InvalidArgument, match="stack itself"):
        TaskStack([TaskStack([hand])])
    with pytest.raises(InvalidArgument, match="two frames"):
        RelativePoseTask(panda, "panda_hand", "panda_hand")


@pytest.mark.parametrize("hand_level", [1, 2])
@pytest.mark.parametrize("method", ["ie", "it"])
def test_newton_keeps_the_talos_stack_at_a_gain_where_algorithm_1_cannot(talos, method, hand_level):
    """α = 1000 (α·T_s = 10): Theorem 1's bound is far below, so Algorithm 1's iteration diverges; Newton converges.

    In one level (weights) and with the hand below the feet and the centre of mass (priorities).
    """
    model = talos.model
    stack = talos_stack(model, hand_level=hand_level)
    q0 = defaults.start_posture(talos).q
    target = stack.value(model.createData(), q0)
    target[stack.member("hand").values] += [0.10, 0.0, 0.0]
    path = clik_pin.paths.geodesic(stack.value(model.createData(), q0), target, 60, 0.01, ops=stack)
    newton = clik_pin.run(talos, None, path, q0, task=stack, free_base=True, method=method, alpha=1000.0,
                          solver="newton", warn=False)
    assert newton.status == "ok" and newton.all_converged
    fixed = clik_pin.run(talos, None, path, q0, task=stack, free_base=True, method=method, alpha=1000.0,
                         iterations="tol:1e-10,cap:50", warn=False, on_singular="stop")
    assert fixed.status != "ok" and not fixed.all_converged


def test_a_missed_stack_names_the_tasks_off_their_path_in_their_units(elbow):
    """Two position tasks a 3-joint arm cannot both meet: the warning names each one outside, in m."""
    stack = TaskStack([StackedTask(PositionTask(elbow, "ee"), "tip"),
                       StackedTask(PositionTask(elbow, "link3"), "elbow")])
    q0 = pin.neutral(elbow) + 0.3
    target = stack.value(elbow.createData(), q0)
    target[stack.member("tip").values] += [0.0, 0.05, -0.05]  # the tip moves, the elbow is asked to stay
    result = clik_pin.run("elbow3r", None, target, q0, task=stack, inverse=DampedLeastSquares(0.0), warn=False)
    assert result.status == "missed"
    message = next(w["message"] for w in result.warnings if w["kind"] == "missed")
    assert "off their path: " in message
    named = message.split("off their path: ")[1]
    assert "tip" in named and "elbow" in named and " m" in named


@pytest.mark.parametrize(("solver", "levels"),
                         [("newton", (1, 1)), ("newton", (1, 2)), ("quasi-newton", (1, 2)), ("fixed-point", (1, 2))])
def test_a_stack_with_held_joints_runs_as_the_reference(panda, solver, levels):
    """The core's whole run equals the plain reference's on a stack whose joints reach their limits (SNS holds them)."""
    from clik_pin import reference

    q0 = defaults.start_posture(clik_pin.load_robot("panda")).q
    stack = TaskStack([StackedTask(PositionTask(panda, "panda_hand"), "hand", 4.0, levels[0]),
                       StackedTask(OrientationTask(panda, "panda_hand"), "grip", 1.0, levels[1])])
    target = stack.value(panda.createData(), q0)
    target[stack.member("hand").values] += [0.3, 0.0, 0.3]  # up and out: joints reach their limits
    options = dict(task=stack, method="it", solver=solver, alpha=20.0, warn=False, on_singular="stop")
    core = clik_pin.run("panda", None, target, q0, **options)
    plain = reference.run("panda", None, target, q0, **options)
    assert np.asarray(core.saturated).any(axis=1).sum() > 10, "no joint was held: the test would not test the SNS"
    assert core.status == plain.status
    # with priorities the core's projector comes from a QR of the level's rows, the reference's from
    # an SVD; the lower level's singularity-robust damping, active late in the run, amplifies that
    # round-off to a few 1e-9 rad (seen: 4e-9 at k = 278)
    tol = 1e-9 if levels == (1, 1) else 1e-7
    np.testing.assert_allclose(core.q, plain.q, rtol=0, atol=tol)
    np.testing.assert_allclose(core.task_scale, plain.task_scale, rtol=0, atol=tol)


def test_a_centre_of_mass_task_refuses_a_model_without_mass(elbow):
    """elbow3r's bodies have no mass: c(θ) would be 0/0 (NaN); the task says why instead."""
    assert sum(elbow.inertias[j].mass for j in range(1, elbow.njoints)) == 0.0
    with pytest.raises(InvalidArgument, match="has no mass"):
        CenterOfMassTask(elbow)


def test_a_prioritized_stack_under_tight_limits_scales_its_lowest_level_first(panda):
    """With no set of free joints following the whole stack, the higher level kept whole if it fits, the lower scaled.

    The reference and the core's probe agree; against independent truths: Δθ inside the box, and
    boxes where the hand is followed exactly (J_high·Δθ = t_high) while the whole-task scaling
    (the fallback without priorities) misses it. Where the hand alone does not fit the held set,
    its level is scaled (and the orientation's dropped).
    """
    from clik_pin.reference.sns import saturate

    stack = priority_stack(panda)
    law = core_and_law(stack)
    probe = CoreProbe(law)
    high = stack.member("high").rows
    kept_whole = 0
    for q in configurations(panda, stack, count=3):
        _, jacobian = probe.task_kinematics(q)
        t = np.array([0.05, -0.04, 0.03, 1.5, -1.2, 0.9])  # a small hand motion, a large turn
        free = plain.apply(law.inverse, jacobian, t)
        for fraction in (0.3, 0.15, 0.08):
            upper = np.full(panda.nv, fraction * np.abs(free).max())
            lower = -upper
            reference = saturate(jacobian, t, lower, upper, lambda j, v: plain.apply(law.inverse, j, v),
                                 level_sizes=stack.level_sizes())
            velocity, held, scale, critical = probe.saturate(jacobian, t, lower, upper)
            np.testing.assert_allclose(velocity, reference.velocity, rtol=1e-10, atol=1e-11)
            assert scale == pytest.approx(reference.scale, abs=1e-12)
            assert np.all(velocity >= lower - 1e-12) and np.all(velocity <= upper + 1e-12)
            whole = saturate(jacobian, t, lower, upper, law.inverse.apply)  # the whole task scaled
            miss = np.linalg.norm(jacobian[high] @ velocity - t[high])
            whole_miss = np.linalg.norm(jacobian[high] @ whole.velocity - t[high])
            if 0.0 < scale < 1.0 and miss < 1e-9 and whole_miss > 1e-3:
                kept_whole += 1
    assert kept_whole >= 1, "no box scaled the lower level alone: the test would not test it"


def test_the_sns_scale_of_each_priority_level_is_recorded(panda, tmp_path):
    """Speed limits too tight for a big turn: the hand (level 1) is followed whole and the turn (level 2) scaled.

    Result.level_scale holds that per step (core and reference alike), the warning names each level's
    lowest scale, the result file keeps it, and a single task records none.
    """
    from clik_pin import reference

    q0 = defaults.start_posture(clik_pin.load_robot("panda")).q
    stack = TaskStack([StackedTask(PositionTask(panda, "panda_hand"), "hand", 1.0, 1),
                       StackedTask(OrientationTask(panda, "panda_hand"), "grip", 1.0, 2)])
    target = stack.value(panda.createData(), q0)
    target[stack.member("hand").values] += [0.1, 0.0, 0.1]
    target[stack.member("grip").values] = [0.0, 0.0, 0.0, 1.0]  # a 180° turn
    options = dict(task=stack, method="it", alpha=5.0, warn=False, velocity_limits=np.full(panda.nv, 0.3))
    core = clik_pin.run("panda", None, target, q0, **options)
    plain = reference.run("panda", None, target, q0, **options)
    assert core.level_scale.shape == (core.n_steps, 2)
    np.testing.assert_allclose(core.level_scale, plain.level_scale, rtol=0, atol=1e-9)
    hand, turn = core.level_scale[:, 0], core.level_scale[:, 1]
    scaled = turn < 1.0
    assert np.all(hand == 1.0) and scaled.sum() > 20
    np.testing.assert_array_equal(core.task_scale[scaled], turn[scaled])  # the scaled level's s
    hand_rows = stack.member("hand").rows
    assert np.abs(core.error[:, hand_rows]).max() < 1e-3 < np.abs(core.error[:, stack.member("grip").rows]).max()
    message = next(w["message"] for w in core.warnings if "scaled" in w["message"])
    assert f"lowest scale per priority level: 1: 1, 2: {turn.min():.3g}" in message
    core.save(tmp_path / "stack.npz")
    np.testing.assert_array_equal(clik_pin.load_result(tmp_path / "stack.npz").level_scale, core.level_scale)
    alone = clik_pin.run("panda", "panda_hand", target[stack.member("hand").values], q0, task="position", warn=False)
    assert alone.level_scale.shape == (alone.n_steps, 0)
