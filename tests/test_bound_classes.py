"""A Python task, inverse or objective is an object of the compiled core (clik_pin/bound.py).

``clik_pin.tasks.Task``, ``GeneralizedInverse`` and ``NullSpaceObjective`` derive from the core's
bound classes ``_core.TaskBase``, ``InverseBase`` and ``ObjectiveBase`` (nanobind trampolines): a
solver holds the object itself and calls its methods through C++ virtuals. Held here: the objects
are the core's, a distance-to-point task of the user's with Jacobian derivatives runs under Newton
on the core as on the reference and its derivatives are right (finite differences), a user inverse
too, and what the bases promise (no super().__init__ needed, pickling, abstract methods, bad returns
named).
"""

from __future__ import annotations

import copy
import gc
import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import ENGINES, PANDA_Q0, SAME_RUN_TOL, run_on
from core_probe import CoreProbe

import clik_pin
from clik_pin import _core, backend
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import PinocchioSpace, get_method
from clik_pin.inverse import GeneralizedInverse, MinimumNorm, NullSpaceObjective, Posture
from clik_pin.reference.law import ClikLaw
from clik_pin.paths import straight_line
from clik_pin.tasks import PositionTask, Task, make_task

CENTRE = np.array([0.3, 0.0, 0.3])  # [m], in panda's world frame


@pytest.fixture(scope="module")
def panda():
    return clik_pin.load_robot("panda")


class DistanceTask(Task):
    """x = ‖p(θ) − c‖ [m], a frame origin's distance from a point c; J = r̂ᵀ·J_p, and ∂J/∂θ_i for Newton.

    ∂J/∂θ_i = (∂r̂/∂θ_i)ᵀ·J_p + r̂ᵀ·∂J_p/∂θ_i with ∂r̂/∂θ_i = (I − r̂r̂ᵀ)·J_p[:, i] / d, the position
    task's own derivatives for ∂J_p/∂θ_i.
    """

    kind, dim, value_size = "distance", 1, 1

    def __init__(self, model, frame, centre):  # no super().__init__: the C++ part exists anyway
        self.position = PositionTask(model, frame)
        self.model, self.frame_id, self.frame = model, self.position.frame_id, self.position.frame
        self.centre = np.asarray(centre, dtype=float)

    def _parts(self, data, q):
        p, jacobian = self.position.kinematics(data, q)
        r = p - self.centre
        d = float(np.linalg.norm(r))
        return r / d, d, jacobian

    def kinematics(self, data, q):
        unit, d, jacobian = self._parts(data, q)
        return np.array([d]), (unit @ jacobian)[None, :]

    def jacobian_derivatives(self, data, q):
        unit, d, jacobian = self._parts(data, q)
        projector = (np.eye(3) - np.outer(unit, unit)) / d
        position_derivatives = self.position.jacobian_derivatives(data, q)  # (nv, 3, nv)
        return np.stack([(projector @ jacobian[:, i]) @ jacobian + unit @ position_derivatives[i]
                         for i in range(self.model.nv)])[:, None, :]


def distance_path(task, model, n=40):
    start = task.value(model.createData(), PANDA_Q0)
    return straight_line(start, [-0.05], n, 0.01)


def test_tasks_inverses_and_objectives_are_the_cores_objects(panda):
    task = DistanceTask(panda.model, "panda_hand", CENTRE)
    assert isinstance(task, _core.TaskBase)
    assert isinstance(make_task("pose", panda.model, "panda_hand"), _core.TaskBase)
    assert isinstance(MinimumNorm(), _core.InverseBase)
    assert isinstance(Posture(panda.model, PANDA_Q0), _core.ObjectiveBase)
    config = backend.core_config(distance_law(task, panda).spec, get_method("ee"), None, None, 0.01)
    bound = config["task"]  # a _core.Task around the object itself, not a wrapper of its methods,
    assert isinstance(bound, _core.Task) and task in gc.get_referents(bound)  # which the collector sees
    x, jacobian = bound.kinematics(backend.core_model(panda.model), PANDA_Q0)  # called back
    x_ref, jacobian_ref = task.kinematics(panda.model.createData(), PANDA_Q0)
    np.testing.assert_array_equal(x, x_ref)
    np.testing.assert_array_equal(jacobian, jacobian_ref)


def distance_law(task, panda):
    return ClikLaw(task, distance_path(task, panda.model), alpha=10.0)


def test_the_distance_task_is_right(panda):
    """J and ∂J/∂θ of the user task against central differences of its own value and J."""
    task, model = DistanceTask(panda.model, "panda_hand", CENTRE), panda.model
    x, jacobian = task.kinematics(model.createData(), PANDA_Q0)
    derivatives = task.jacobian_derivatives(model.createData(), PANDA_Q0)
    step = 1e-6
    for i, direction in enumerate(np.eye(model.nv)):
        (x_plus, j_plus), (x_minus, j_minus) = (
            task.kinematics(model.createData(), pin.integrate(model, PANDA_Q0, s * step * direction)) for s in (1, -1)
        )
        np.testing.assert_allclose((x_plus - x_minus) / (2 * step), jacobian[:, i], atol=1e-8)
        np.testing.assert_allclose((j_plus - j_minus) / (2 * step), derivatives[i], atol=1e-7)


@pytest.mark.parametrize("method, solver", [("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton"),
                                            ("it", "newton"), ("it", "quasi-newton")])
@pytest.mark.parametrize("limits", [False, None])
def test_a_distance_task_runs_on_the_core_as_on_the_reference(panda, method, solver, limits):
    """Through the core's integrators, Newton (with the task's ∂J/∂θ) and the SNS limits, as on the reference."""
    task = DistanceTask(panda.model, "panda_hand", CENTRE)
    path = distance_path(task, panda.model)
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=task, method=method, solver=solver, alpha=50.0,
                         limits=limits, warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    np.testing.assert_array_equal(runs["core"].iterations, runs["reference"].iterations)
    assert runs["core"].status == runs["reference"].status
    assert abs(runs["core"].error[-1, 0]) < 1e-3  # [m]: 5 cm closer to the point, within 1 mm


class CountedDistance(DistanceTask):
    """The distance task counting the calls of its kinematics, and on which pin.Data they run."""

    def __init__(self, model, frame, centre):
        super().__init__(model, frame, centre)
        self.calls = []

    def kinematics(self, data, q):
        self.calls.append(data)
        return super().kinematics(data, q)


def test_the_core_calls_the_users_object_itself_on_a_workspace_of_its_own(panda):
    task = CountedDistance(panda.model, "panda_hand", CENTRE)
    path = distance_path(task, panda.model, n=20)
    task.calls.clear()
    result = clik_pin.run(panda, None, path, PANDA_Q0, task=task, method="ee", limits=False, warn=False)
    assert len(task.calls) >= result.q.shape[0] - 1  # one law evaluation per step at least
    assert all(isinstance(data, pin.Data) for data in task.calls)
    assert len({id(data) for data in task.calls}) == 1  # one pin.Data, made at the first call, kept


def test_newton_on_the_core_uses_the_distance_tasks_derivatives(panda):
    """The core's exact law derivative (eq. 26) through the user's ∂J/∂θ, against differences of its Δθ(θ)."""
    task = DistanceTask(panda.model, "panda_hand", CENTRE)
    law = distance_law(task, panda)
    probe = CoreProbe(law)  # the law a Newton step of the core differentiates
    x_d, dx_d = law.path.x_d[3], law.path.dx_d[3]
    exact = probe.law_velocity_jacobian(PANDA_Q0, x_d, dx_d, True)
    step = 1e-6
    differences = np.column_stack([
        (probe.law_velocity(pin.integrate(panda.model, PANDA_Q0, step * e), x_d, dx_d)
         - probe.law_velocity(pin.integrate(panda.model, PANDA_Q0, -step * e), x_d, dx_d)) / (2 * step)
        for e in np.eye(panda.model.nv)
    ])
    np.testing.assert_allclose(exact, differences, atol=1e-6)
    assert not np.allclose(exact, probe.law_velocity_jacobian(PANDA_Q0, x_d, dx_d, False), atol=1e-3)


class ScaledInverse(GeneralizedInverse):
    """Δθ = J⁺·t scaled per joint, Δθ_i ← s_i·Δθ_i then back onto J·Δθ = t in the minimum norm of W⁻¹ (W = diag s)."""

    name = "scaled"

    def __init__(self, scales):
        self.scales = np.asarray(scales, dtype=float)

    def apply(self, jacobian, task_vector):
        weighted = jacobian * self.scales
        return self.scales * (weighted.T @ np.linalg.solve(weighted @ weighted.T, task_vector))


@pytest.mark.parametrize("method, solver", [("ee", "fixed-point"), ("it", "fixed-point"), ("it", "quasi-newton")])
def test_a_user_inverse_runs_on_the_core_as_on_the_reference(panda, method, solver):
    task = make_task("position", panda.model, "panda_hand")
    start = task.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [0.05, 0.0, -0.05], 40, 0.01)
    inverse = ScaledInverse(np.linspace(0.5, 1.5, panda.model.nv))
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=task, inverse=inverse, method=method,
                         solver=solver, alpha=20.0, limits=False, warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    unscaled = run_on("core", panda, None, path, PANDA_Q0, task=task, method=method, solver=solver, alpha=20.0,
                      limits=False, warn=False)
    assert np.abs(runs["core"].q - unscaled.q).max() > 1e-3  # [rad]: the user's inverse, not the built-in one


def test_a_pickled_or_copied_task_is_a_new_core_object_that_runs_alike(panda):
    """Studies send tasks to worker processes: the Python state travels, the C++ part is built anew."""
    task = DistanceTask(panda.model, "panda_hand", CENTRE)
    path = distance_path(task, panda.model)
    expected = clik_pin.run(panda, None, path, PANDA_Q0, task=task, limits=False, warn=False)  # a workspace exists
    for twin in (pickle.loads(pickle.dumps(task)), copy.deepcopy(task), copy.copy(task)):
        assert twin is not task and isinstance(twin, _core.TaskBase)
        assert set(twin.__getstate__()) == set(vars(task))
        again = clik_pin.run(panda, None, path, PANDA_Q0, task=twin, limits=False, warn=False)
        np.testing.assert_array_equal(again.q, expected.q)
    inverse = pickle.loads(pickle.dumps(ScaledInverse([1.0, 2.0])))
    np.testing.assert_array_equal(inverse.scales, [1.0, 2.0])


def test_an_abstract_method_left_out_cannot_be_instantiated():
    class NoKinematics(Task):
        dim = value_size = 1

    class NoApply(GeneralizedInverse):
        name = "none"

    class NoVelocity(NullSpaceObjective):
        name = "none"

    for cls, method in ((NoKinematics, "kinematics"), (NoApply, "apply"), (NoVelocity, "velocity")):
        with pytest.raises(TypeError, match=f"abstract class {cls.__name__} .*'{method}'"):
            cls()


def test_a_task_returning_the_wrong_kind_is_named(panda):
    class Broken(DistanceTask):
        def kinematics(self, data, q):
            return "not (x, J)"

    task = Broken(panda.model, "panda_hand", CENTRE)
    path = straight_line(np.array([0.5]), [-0.05], 5, 0.01)
    with pytest.raises(InvalidArgument, match=r"kinematics\(data, q\) must return \(x, J\) as float arrays"):
        clik_pin.run(panda, None, path, PANDA_Q0, task=task, limits=False, warn=False)


@pytest.mark.parametrize("solver", ["fixed-point", "newton"])
@pytest.mark.parametrize("levels", [(1, 1), (1, 2)])
def test_a_user_task_in_a_stack_runs_on_the_core_as_on_the_reference(panda, solver, levels):
    """A stack member of the user's: the core calls it back inside its stack (one level, or below the hand's
    position), Newton through its ∂J/∂θ and the prioritized derivative, under the SNS limits."""
    from clik_pin.tasks import StackedTask, TaskStack

    hand = make_task("position", panda.model, "panda_hand")
    elbow = DistanceTask(panda.model, "panda_link4", CENTRE)
    stack = TaskStack([StackedTask(hand, "hand", level=levels[0]), StackedTask(elbow, "elbow", level=levels[1])])
    start = stack.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [0.03, 0.0, -0.02, -0.02], 40, 0.01)
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=stack, method="it", solver=solver, alpha=20.0,
                         warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(runs["core"].iterations, runs["reference"].iterations)
    assert runs["core"].status == runs["reference"].status
    assert np.abs(runs["core"].error[-1]).max() < 2e-3  # [m]: both followed


def test_a_script_with_its_own_task_and_a_global_controller_exits_quietly(tmp_path):
    """No nanobind leak report on stderr when the interpreter exits (the controller, its solver and the
    script's task class are torn down in the interpreter's order)."""
    import subprocess
    import sys

    script = tmp_path / "my_loop.py"
    script.write_text(
        "import numpy as np, clik_pin\n"
        "from clik_pin.tasks import Task, PositionTask\n"
        "class Height(Task):\n"
        "    kind, dim, value_size = 'height', 1, 1\n"
        "    def __init__(self, model, frame):\n"
        "        super().__init__(model, frame)\n"
        "        self.position = PositionTask(model, frame)\n"
        "    def kinematics(self, data, q):\n"
        "        p, J = self.position.kinematics(data, q)\n"
        "        return p[2:], J[2:]\n"
        "panda = clik_pin.load_robot('panda')\n"
        "controller = clik_pin.ClikController(panda, None, task=Height(panda.model, 'panda_hand'), method='ee',\n"
        "                                     limits=False)\n"
        f"q = controller.step(np.array({PANDA_Q0.tolist()}), np.array([0.5]), np.zeros(1))\n"
        "print('stepped', q.shape)\n"
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True)
    assert "stepped (9,)" in done.stdout
    assert "leaked" not in done.stderr, done.stderr


def test_the_example_of_docs_core_md_runs_as_written():
    """docs/core.md's task of your own, run as written: the run follows its path on the core."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "core.md").read_text(encoding="utf-8")
    section = text[text.index("## Your own task or inverse, on the core"):]
    block = re.search(r"```python\n(.*?)```", section, flags=re.S)
    assert block is not None
    namespace: dict[str, object] = {}
    exec(compile(block.group(1), "docs/core.md", "exec"), namespace)  # noqa: S102 - our own docs
    result = namespace["result"]
    assert result.status == "ok" and abs(result.error[-1, 0]) < 1e-3
    assert isinstance(namespace["task"], _core.TaskBase)


def test_a_cycle_through_the_core_is_collected(panda):
    """A task that keeps the controller running it: controller → solver → task → controller. The solver shows
    the collector the objects it holds (tp_traverse), so once nothing else refers to them, gc frees them all."""
    import gc
    import weakref

    task = DistanceTask(panda.model, "panda_hand", CENTRE)
    controller = clik_pin.ClikController(panda, None, task=task, method="ee", limits=False)
    controller.step(PANDA_Q0, np.array([0.4]), np.zeros(1))
    task.controller = controller  # the cycle
    gone = [weakref.ref(task), weakref.ref(controller), weakref.ref(controller._engine.solver)]
    del task, controller
    gc.collect()
    assert [ref() for ref in gone] == [None, None, None]
