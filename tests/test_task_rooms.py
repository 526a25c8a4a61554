"""A task is one room: each kind's class holds every fact the package asks about it.

The built-in kinds declare every fact of :data:`clik_pin.tasks.FACTS` in their own class body,
the facts agree with the kinds' numerics (independent truths: Pinocchio's frame placement and
Jacobian, finite differences of the error, the core's bound class of each kind), and
a kind defined and registered here, with no other file edited, is known to ``make_task``, the
status (its units), the path builders (offsets, target poses), the default task of a path of
its width and ``clik-pin run --task``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin import defaults, tasks
from clik_pin.cli import main
from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.paths import offset_target, pose_target
from clik_pin.status import Tolerance, axis_units, off_path
from clik_pin.tasks import (
    STACK_ONLY_KINDS,
    FACTS,
    TASKS,
    MaskedTask,
    PoseTask,
    PositionTask,
    Task,
    UserTask,
    core_kind_of,
    kind_of,
    make_task,
    register,
    task_class,
    value_width,
)

PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 2.8, 0.0, 0.0])


@pytest.fixture
def registry():
    """TASKS as it was before the test, whatever the test registers."""
    saved = dict(TASKS)
    yield TASKS
    TASKS.clear()
    TASKS.update(saved)


class HeightTask(Task):
    """A kind of the test's own: the world height z of a frame origin [m] (dim 1)."""

    kind = "height"
    dim = 1
    value_size = 1
    axis_units = ("m",)
    pose_parts = ("position",)

    def kinematics(self, data, q):
        jacobian = pin.computeFrameJacobian(self.model, data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return data.oMf[self.frame_id].translation[2:].copy(), jacobian[2:3]

    @classmethod
    def offset_value(cls, start, offset, rpy):
        return start + offset[2:]

    @classmethod
    def pose_value(cls, position, rpy):
        return np.array(position[2:], dtype=float)


# ------------------------------------------------------------------ every kind declares every fact


@pytest.mark.parametrize("kind", sorted(TASKS))
def test_every_registered_kind_declares_every_fact_itself(kind):
    cls = TASKS[kind]
    assert [fact for fact in FACTS if fact not in vars(cls)] == []
    assert cls.kind == kind and cls.core_kind == kind  # the core names its kinds as the CLI does
    assert len(cls.axis_units) == cls.dim and set(cls.axis_units) <= {"m", "rad"}


def test_the_user_task_declares_its_facts_too():
    declared = [fact for fact in FACTS if fact in vars(UserTask)]
    assert declared == ["axis_units", "core_kind", "has_derivatives", "vector_error", "world_position", "pose_parts"]
    assert UserTask.core_kind is None and not UserTask.has_derivatives


def built_in_task(cls, model, frame="panda_hand"):
    """One task of the built-in kind ``cls`` on panda (a relative kind relative to link 4)."""
    if cls in (tasks.RelativePoseTask, tasks.RelativePositionTask):
        return cls(model, frame, relative_to="panda_link4")
    return cls(model) if cls is tasks.CenterOfMassTask else cls(model, frame)


def test_each_core_kind_is_a_bound_class_of_the_same_name_kind_and_sizes(panda):
    # the core's type of each kind (core_function), each name and size the one its class states;
    # and every bound kind in the core is one of them
    kinds = [*TASKS.values(), *STACK_ONLY_KINDS.values()]  # the frame tasks, and those only a stack takes
    for cls in kinds:
        bound = built_in_task(cls, panda.model).core_function()
        assert isinstance(bound, clik_pin._core.TaskFunction) and type(bound).__name__ == cls.__name__
        assert (bound.kind, bound.dim, bound.value_size) == (cls.core_kind, cls.dim, cls.value_size)
        assert cls.quaternions_at == (() if bound.quaternion_at < 0 else (bound.quaternion_at,))
    bound_kinds = {name for name, value in vars(clik_pin._core).items()
                   if isinstance(value, type) and issubclass(value, clik_pin._core.TaskFunction)
                   and value is not clik_pin._core.TaskFunction}
    assert bound_kinds == {cls.__name__ for cls in kinds}
    with pytest.raises(InvalidArgument, match="the compiled core has no type for a 'height' task"):
        HeightTask(panda.model, "panda_hand").core_function()


# ------------------------------------------------------------------ the facts agree with the numerics


@pytest.mark.parametrize("kind", sorted(TASKS))
def test_the_facts_agree_with_the_kinds_numerics(panda, kind):
    cls = TASKS[kind]
    task = make_task(kind, panda.model, "panda_hand")
    data = panda.model.createData()
    x, jacobian = task.kinematics(data, PANDA_Q0)
    assert x.shape == (cls.value_size,) and jacobian.shape == (cls.dim, panda.model.nv)
    # has_derivatives: jacobian_derivatives gives (nv, dim, nv), or the base class's refusal
    if cls.has_derivatives:
        assert task.jacobian_derivatives(data, PANDA_Q0).shape == (panda.model.nv, cls.dim, panda.model.nv)
    else:
        with pytest.raises(NotImplementedError):
            task.jacobian_derivatives(data, PANDA_Q0)
    # vector_error: ∂e/∂θ at a fixed x_d off x is −J exactly, or not (finite differences of e)
    x_d = task.integrate(x, np.full(cls.dim, 0.2))
    step = 1e-6
    columns = []
    for i in range(panda.model.nv):
        dq = np.zeros(panda.model.nv)
        dq[i] = step
        plus = task.error(x_d, task.value(data, pin.integrate(panda.model, PANDA_Q0, dq)))
        minus = task.error(x_d, task.value(data, pin.integrate(panda.model, PANDA_Q0, -dq)))
        columns.append((plus - minus) / (2 * step))
    numeric = np.array(columns).T
    np.testing.assert_allclose(task.error_jacobian(x_d, x, jacobian), numeric, atol=1e-6)
    assert cls.vector_error == bool(np.allclose(numeric, -jacobian, atol=1e-6))
    # world_position: the value starts with the frame origin in world coordinates
    pin.framesForwardKinematics(panda.model, data, PANDA_Q0)
    origin = data.oMf[panda.model.getFrameId("panda_hand")].translation
    assert cls.world_position == (x.size >= 3 and bool(np.allclose(x[:3], origin, atol=1e-12)))
    # pose_parts: pose_value moves with exactly the parts the kind holds
    base = cls.pose_value(np.array([0.3, 0.1, 0.5]), np.zeros(3))
    moved = cls.pose_value(np.array([0.4, 0.2, 0.6]), np.zeros(3))
    turned = cls.pose_value(np.array([0.3, 0.1, 0.5]), np.array([0.1, 0.2, 0.3]))
    assert ("position" in cls.pose_parts) == (not np.allclose(base, moved))
    assert ("rotation" in cls.pose_parts) == (not np.allclose(base, turned))
    # offset_value: no offset, no rotation keeps the start; its width is the value's
    np.testing.assert_allclose(cls.offset_value(x, np.zeros(3), np.zeros(3)), x, atol=1e-12)


def test_a_mask_keeps_the_units_and_facts_of_its_rows(panda):
    masked = make_task("pose", panda.model, "panda_hand", mask=[1, 0, 1, 0, 0, 1])
    assert axis_units(masked) == ("m", "m", "rad")
    assert masked.has_derivatives and not masked.vector_error and not masked.world_position
    assert axis_units(make_task("planar-position", panda.model, "panda_hand", mask=[0, 1])) == ("m",)


def test_a_subclass_of_a_built_in_kind_is_the_cores_kind_while_it_computes_nothing_of_its_own():
    class NamedPose(PoseTask):
        def label(self):
            return "hand"

    class ShiftedPose(PoseTask):
        def kinematics(self, data, q):
            x, jacobian = super().kinematics(data, q)
            return x + 0.0, jacobian

    class OwnHeight(HeightTask):
        core_kind = None

    assert [core_kind_of(cls) for cls in (PoseTask, NamedPose, ShiftedPose)] == ["pose", "pose", None]
    assert core_kind_of(HeightTask) is None and core_kind_of(OwnHeight) is None and core_kind_of(MaskedTask) is None
    assert ShiftedPose.axis_units == PoseTask.axis_units and ShiftedPose.has_derivatives  # the facts are inherited
    assert HeightTask.has_derivatives is False  # says nothing: follows its (missing) jacobian_derivatives


def test_the_default_kind_of_a_width_is_the_first_registered():
    assert [kind_of(width) for width in (7, 4, 3, 2, 6)] == ["pose", "orientation", "position", "planar-position", None]
    assert [defaults.task_kind_for(width) for width in (3, 6, None)] == ["position", "pose", "pose"]


def test_the_width_of_a_target_comes_from_the_kind_that_reads_its_form():
    rotation = pin.rpy.rpyToMatrix(0.1, 0.2, 0.3)
    assert value_width(pin.SE3(rotation, np.zeros(3))) == 7
    assert value_width(np.eye(4)) == 7
    # a (position, rotation) pair: numpy cannot shape it (simulate's old _target_width raised its ValueError)
    assert value_width((np.array([0.4, 0.1, 0.5]), rotation)) == 7
    assert value_width((np.array([0.4, 0.1, 0.5]), pin.Quaternion(rotation))) == 7
    assert value_width(pin.Quaternion(rotation)) == 4 and value_width(rotation) == 4
    assert value_width([0.4, 0.1, 0.5]) == 3


# ------------------------------------------------------------------ a new kind is one room


def test_a_new_kind_registered_here_is_known_everywhere_without_editing_them(registry, panda, capsys):
    assert register(HeightTask) is HeightTask and TASKS["height"] is HeightTask
    task = make_task("height", panda.model, "panda_hand")
    assert task_class("height") is HeightTask
    # status: its units, and the tolerance they call for (5 mm is off; as an angle, 5 mrad would be within)
    assert axis_units(task) == ("m",)
    assert off_path(np.array([[5e-3]]), axis_units(task), Tolerance()).tolist() == [True]
    assert off_path(np.array([[5e-3]]), ("rad",), Tolerance()).tolist() == [False]
    # paths: a world offset and a world pose become its values
    x0 = task.value(panda.model.createData(), PANDA_Q0)
    np.testing.assert_allclose(offset_target("height", x0, [0.1, 0.2, 0.05], [0, 0, 30]), x0 + 0.05)
    np.testing.assert_allclose(pose_target("height", [0.3, 0.1, 0.42, 0, 0, 0]), [0.42])
    # defaults: a path of its width is a height path
    assert defaults.task_kind_for(1) == "height"
    # the command line: --task height, a target pose with the parts it holds, a whole run
    code = main(["run", "--robot", "panda", "--q0", *map(str, PANDA_Q0), "--task", "height", "--offset", "0", "0",
                 "-0.05", "--method", "ie", "-q"])
    assert code == 0, capsys.readouterr().err
    code = main(["run", "--robot", "panda", "--task", "height", "--target-pose", "0", "0", "0.4", "0", "0", "30"])
    assert code == 2 and "angles [0.0, 0.0, 30.0] would be ignored by the height task" in capsys.readouterr().err


def test_register_refuses_a_kind_that_does_not_say_its_facts(registry):
    class Unitless(HeightTask):
        kind = "unitless"
        dim = 1
        value_size = 1

    with pytest.raises(InvalidArgument, match="must declare axis_units"):
        register(Unitless)

    class WrongUnits(HeightTask):
        kind = "wrong-units"
        dim = 1
        value_size = 1
        axis_units = ("m", "rad")

    with pytest.raises(InvalidArgument, match=r"axis_units must be a tuple of 1 units"):
        register(WrongUnits)

    class Boasts(HeightTask):
        kind = "boasts"
        dim = 1
        value_size = 1
        axis_units = ("m",)
        has_derivatives = True

    with pytest.raises(InvalidArgument, match="does not implement jacobian_derivatives"):
        register(Boasts)

    class LieGroup(HeightTask):
        kind = "lie-group"
        dim = 1
        value_size = 1
        axis_units = ("rad",)

        def error_jacobian(self, x_d, x, jacobian):
            return -2.0 * jacobian

    with pytest.raises(InvalidArgument, match="set vector_error = False"):
        register(LieGroup)

    class Impostor(HeightTask):
        kind = "pose"
        dim = 1
        value_size = 1
        axis_units = ("m",)

    with pytest.raises(InvalidArgument, match="'pose' is PoseTask's"):
        register(Impostor)
    with pytest.raises(InvalidArgument, match="takes a Task subclass"):
        register(dict)  # type: ignore[arg-type]
    assert "unitless" not in TASKS and TASKS["pose"] is PoseTask


def test_a_kind_without_a_frame_gets_no_offset_nor_pose(panda):
    with pytest.raises(InvalidArgument, match="a target offset needs a frame task, not a 'user' task"):
        offset_target("user", np.zeros(2))
    with pytest.raises(InvalidArgument, match="a target pose needs a frame task, not a 'masked' task"):
        pose_target("masked", np.zeros(6))
    with pytest.raises(UnknownName):
        make_task("height", panda.model, "panda_hand")
    assert isinstance(make_task("position", panda.model, "panda_hand", mask=[1, 1, 0]), MaskedTask)
    assert PositionTask.reads_target(pin.SE3.Identity()) is False  # refused by poses.task_value, naming translation


def test_a_position_and_rotation_pair_is_a_pose_target_of_run():
    """run() takes a (position, rotation) pair as a pose target (simulate's width table raised numpy's ValueError)."""
    result = clik_pin.run("panda", "panda_hand", (np.array([0.4, 0.1, 0.5]), np.eye(3)), warn=False)
    assert result.params["task"] == "pose" and result.x.shape[1] == 7
