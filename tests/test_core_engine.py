"""The compiled core as the one engine: what it calls back (user tasks, inverses, objectives, callbacks),
what it refuses, bad input, the controller's step, the extension's loading."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from conftest import ENGINES, PANDA_Q0, SAME_RUN_TOL, run_on, run_unconstrained

import clik_pin
from clik_pin import backend
from clik_pin.integrators import FixedPoint, PinocchioSpace, get_method
from clik_pin.inverse import GeneralizedInverse
from clik_pin.reference.law import ClikLaw
from clik_pin.paths import geodesic, offset_target, straight_line
from clik_pin.reference import ReferenceController
from clik_pin.simulate import run_batch
from clik_pin.tasks import UserTask, make_task

ELBOW_Q0 = np.array([0.0, 0.3, 1.5])
#: The controller on the reference numerics and on the compiled core.
CONTROLLERS = (ReferenceController, clik_pin.ClikController)


@pytest.fixture(scope="module")
def elbow():
    return clik_pin.load_robot("elbow3r")


@pytest.fixture(scope="module")
def panda():
    return clik_pin.load_robot("panda")


def elbow_line(elbow, n: int = 20):
    task = make_task("position", elbow.model, "ee")
    x0 = task.value(elbow.model.createData(), ELBOW_Q0)
    return straight_line(x0, [0.05, 0.0, -0.05], n, 0.05)


def user_position_task(model):
    data = model.createData()
    frame = model.getFrameId("ee")

    def position(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[frame].translation.copy()

    def jacobian(q):
        return pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]

    return UserTask(model, position, jacobian, dim=3)


def test_a_per_step_callback_runs_on_the_core_once_per_step_with_the_reference_records(elbow):
    """The core calls a run's callback after each step with that step's record, as the reference loop does."""
    seen = {name: [] for name in ENGINES}
    runs = {}
    for name in ENGINES:
        runs[name] = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it", engine=name,
                                       callback=lambda k, record, name=name: seen[name].append((k, record)))
    core, reference = seen["core"], seen["reference"]
    assert [k for k, _ in core] == list(range(runs["core"].n_steps)) == [k for k, _ in reference]
    for (_, a), (_, b) in zip(core, reference, strict=True):
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=SAME_RUN_TOL)
        assert (a.iterations, a.evaluations, a.converged) == (b.iterations, b.evaluations, b.converged)
    np.testing.assert_array_equal(np.array([record.q for _, record in core]), runs["core"].q[1:])


def test_a_callback_that_raises_ends_the_run_with_its_error(elbow):
    def stop(k, record):
        if k == 3:
            raise KeyboardInterrupt("the user pressed ctrl-c")

    with pytest.raises(KeyboardInterrupt, match="ctrl-c"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, callback=stop)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_user_task_equal_to_the_built_in_one_gives_its_run(elbow, engine):
    built_in = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it")
    user = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it",
                             task=user_position_task(elbow.model), engine=engine)
    np.testing.assert_allclose(user.q, built_in.q, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ user tasks on the core


def distance_task(model, frame_name, centre):
    """A scalar user task: the distance of a frame from a point, x = ‖p(θ) − c‖ [m], J = uᵀ·J_p."""
    data = model.createData()
    frame = model.getFrameId(frame_name)

    def distance(q):
        pin.framesForwardKinematics(model, data, q)
        return np.array([np.linalg.norm(data.oMf[frame].translation - centre)])

    def jacobian(q):
        linear = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        offset = data.oMf[frame].translation - centre
        return (offset / np.linalg.norm(offset))[None, :] @ linear

    return UserTask(model, distance, jacobian, dim=1, name="distance")


class HeightTask(clik_pin.Task):
    """A Task subclass of the user's own (a vector task): the frame's height z [m]."""

    dim = value_size = 1
    kind = "height"

    def __init__(self, model, frame):
        super().__init__(model, frame)

    def kinematics(self, data, q):
        jacobian = pin.computeFrameJacobian(self.model, data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return data.oMf[self.frame_id].translation[2:3].copy(), jacobian[2:3]


@pytest.mark.parametrize("method", ["ee", "it", "ie", "et"])
@pytest.mark.parametrize("limits", [False, None])
def test_a_user_task_runs_on_the_core_as_on_python(panda, method, limits):
    """The core calls the user's f and J back and does the rest (law, integrator, Algorithm 1, SNS limits) itself."""
    task = distance_task(panda.model, "panda_hand", np.array([0.3, 0.0, 0.3]))
    start = task.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [-0.05], 60, 0.01)
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=task, method=method, limits=limits, warn=False)
            for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    np.testing.assert_array_equal(runs["core"].iterations, runs["reference"].iterations)
    assert runs["core"].status == runs["reference"].status
    assert abs(runs["core"].error[-1, 0]) < 1e-3  # [m]: the distance shrank by 5 cm, tracked within 1 mm


def test_a_task_subclass_runs_on_the_core(panda):
    task = HeightTask(panda.model, "panda_hand")
    start = task.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [0.04], 40, 0.01)
    core = run_on("core", panda, None, path, PANDA_Q0, task=task, warn=False)
    python = run_on("reference", panda, None, path, PANDA_Q0, task=task, warn=False)
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=SAME_RUN_TOL)


def test_a_user_task_raising_in_the_core_raises_its_own_error(panda):
    def broken(q):
        raise ValueError("user code failed at this configuration")

    task = UserTask(panda.model, broken, lambda q: np.zeros((1, panda.model.nv)), dim=1)
    path = straight_line([0.0], [0.01], 5, 0.01)
    with pytest.raises(ValueError, match="user code failed at this configuration"):
        run_on("core", panda, None, path, PANDA_Q0, task=task)
    wrong = UserTask(panda.model, lambda q: np.zeros(1), lambda q: np.zeros((2, panda.model.nv)), dim=1)
    for name in ENGINES:
        with pytest.raises(clik_pin.InvalidArgument, match=r"jacobian\(q\) must return shape \(1, 9\)"):
            run_on(name, panda, None, path, PANDA_Q0, task=wrong)


def test_a_user_task_without_derivatives_takes_quasi_newton_on_the_core_and_refuses_newton(panda):
    task = distance_task(panda.model, "panda_hand", np.array([0.3, 0.0, 0.3]))
    path = straight_line(task.value(panda.model.createData(), PANDA_Q0), [-0.01], 10, 0.01)
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=task, method="ie", solver="quasi-newton",
                               warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    for name in ENGINES:
        with pytest.raises(clik_pin.InvalidArgument, match="does not provide Jacobian derivatives"):
            run_on(name, panda, None, path, PANDA_Q0, task=task, method="ie", solver="newton")


# ------------------------------------------------------------------ bad input: the same errors on both paths


@pytest.mark.parametrize(
    "change, error",
    [
        ({"q0": [np.nan, 0.3, 1.5]}, clik_pin.InvalidArgument),
        ({"q0": [0.0, 0.3]}, clik_pin.InvalidArgument),
        ({"frame": 999}, clik_pin.FrameNotFound),
        ({"frame": "no_such_frame"}, clik_pin.FrameNotFound),
        ({"alpha": -1.0}, clik_pin.InvalidArgument),
        ({"iterations": "tol:abc"}, clik_pin.InvalidArgument),
        ({"on_singular": "ignore"}, clik_pin.InvalidArgument),
    ],
)
def test_bad_input_is_rejected_alike(elbow, change, error):
    arguments = {"robot": elbow, "frame": "ee", "path": elbow_line(elbow), "q0": ELBOW_Q0, "method": "it", **change}
    messages = []
    for name in ENGINES:
        with pytest.raises(error) as raised:
            run_unconstrained(**arguments, engine=name)
        messages.append(str(raised.value))
    assert messages[0] == messages[1]


def test_the_core_rejects_bad_configurations_without_aborting(elbow):
    """Direct misuse of the extension raises Python errors, never a C++ abort."""
    core_model = backend.core_model(elbow.model)
    law = ClikLaw(make_task("position", elbow.model, "ee"), elbow_line(elbow), 1.0)
    config = backend.core_config(law.spec, get_method("ee"), None, None, 0.05)
    core = backend.core
    with pytest.raises(clik_pin.InvalidArgument, match=r"frame id 999 is not in the model"):
        core.Solver(core_model, **{**config, "task": core.Task(core.PositionTask(999), [], 3)})
    with pytest.raises(clik_pin.InvalidArgument, match=r"reference frame id 99 is not in the model"):
        core.Solver(core_model, **{**config, "task": core.Task(core.RelativePoseTask(1, 99), [], 3)})
    with pytest.raises(clik_pin.InvalidArgument, match=r"built for a model with nv = 9, not 3"):
        core.Solver(core_model, **{**config, "task": core.Task(core.PositionTask(1), [], 9)})
    with pytest.raises(TypeError, match=r"incompatible function arguments"):  # nanobind's, naming the types
        core.Solver(core_model, **{**config, "task": "cartwheel"})
    with pytest.raises(clik_pin.InvalidArgument, match=r"cover its 3 rows"):
        core.Solver(core_model, **{**config, "inverse": core.Inverse(core.MinimumNorm(), row_scale=np.ones(2))})
    with pytest.raises(clik_pin.InvalidArgument, match=r"row weights must be finite and > 0"):
        core.Inverse(core.MinimumNorm(), row_scale=np.array([1.0, 0.0, 1.0]))
    with pytest.raises(clik_pin.InvalidArgument, match=r"a priority level needs at least one row"):
        core.Inverse(core.MinimumNorm(), level_sizes=[3, 0])
    with pytest.raises(clik_pin.InvalidArgument, match=r"implicit solver is a clik_pin._core.FixedPoint"):
        core.Solver(core_model, **{**config, "solver": "newton"})
    with pytest.raises(clik_pin.InvalidArgument, match=r"mask row 3 is not a row of the position task"):
        core.Task(core.PositionTask(1), [0, 3], 3)
    with pytest.raises(clik_pin.InvalidArgument, match=r"a stack's tasks must be built for the same model"):
        core.Task.stack([core.Task(core.PositionTask(1), [], 3), core.Task(core.PositionTask(1), [], 9)], 3)
    with pytest.raises(TypeError, match=r"incompatible function arguments"):
        backend.core.Solver(core_model, **{key: value for key, value in config.items() if key != "alpha"})
    with pytest.raises(clik_pin.InvalidArgument, match=r"cannot read this model"):
        backend.core.Model("22 serialization::archive 20 garbage")
    solver = backend.core.Solver(core_model, **config)
    path = elbow_line(elbow)
    with pytest.raises(backend.core.BadInput):
        solver.run(np.zeros(2), path.x_d, path.dx_d, 1e6, 1e6)
    with pytest.raises(backend.core.BadInput):
        solver.run(ELBOW_Q0, path.x_d[:, :2], path.dx_d, 1e6, 1e6)


# ------------------------------------------------------------------ the controller's core step


def pose_controller_inputs(panda):
    task = make_task("pose", panda.model, "panda_hand")
    x0 = task.value(panda.model.createData(), PANDA_Q0)
    return geodesic(x0, offset_target("pose", x0, [0.05, 0.02, -0.03], [0.0, 10.0, 10.0]), 50, 0.01, ops=task)


@pytest.mark.parametrize("method, solver", [("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton")])
def test_controller_core_step_equals_python_step(panda, method, solver):
    path = pose_controller_inputs(panda)
    controllers = [kind(panda.model, "panda_hand", task="pose", method=method, solver=solver, dt=0.01, limits=False)
                   for kind in CONTROLLERS]
    states = [PANDA_Q0.copy(), PANDA_Q0.copy()]
    for k in range(path.n_steps):
        states = [c.step(q, path.x_d[k], path.dx_d[k], path.x_d[k + 1], path.dx_d[k + 1])
                  for c, q in zip(controllers, states, strict=True)]
        np.testing.assert_allclose(states[1], states[0], rtol=0, atol=1e-12)
    # the predicted next sample (x_d ⊕ T_s·Δx_d) too, and the records
    states = [c.step(PANDA_Q0, path.x_d[3], path.dx_d[3]) for c in controllers]
    np.testing.assert_allclose(states[1], states[0], rtol=0, atol=1e-12)
    python_record, core_record = (c.last_record for c in controllers)
    assert (python_record.iterations, python_record.evaluations) == (core_record.iterations, core_record.evaluations)


def test_controller_core_step_rejects_bad_input_like_python(panda):
    path = pose_controller_inputs(panda)
    controllers = [kind(panda.model, "panda_hand", task="pose", limits=False) for kind in CONTROLLERS]
    for bad in ([np.nan] * 9, [0.0] * 8, "q"):
        messages = []
        for controller in controllers:
            with pytest.raises(clik_pin.InvalidArgument) as raised:
                controller.step(bad, path.x_d[0], path.dx_d[0])
            messages.append(str(raised.value))
        assert messages[0] == messages[1]
    # lists are fine inputs on both
    states = [c.step(PANDA_Q0.tolist(), path.x_d[0].tolist(), path.dx_d[0].tolist()) for c in controllers]
    np.testing.assert_allclose(states[1], states[0], rtol=0, atol=1e-12)


def test_controller_singular_configuration_is_the_same_error(elbow):
    controllers = [kind(elbow.model, "ee", task="position", limits=False) for kind in CONTROLLERS]
    messages = []
    for controller in controllers:
        with pytest.raises(clik_pin.SingularJacobian) as raised:
            controller.step(np.zeros(3), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        messages.append(str(raised.value))
    assert messages[0] == messages[1]


def test_a_step_that_fails_leaves_the_last_steps_record(elbow):
    """The StepData a controller keeps is written only by a step that succeeds, on the core and the reference."""
    for kind in CONTROLLERS:
        controller = kind(elbow.model, "ee", task="position", limits=False)
        assert controller.last_record is None and controller.last_saturated is None and controller.last_scale == 1.0
        q = controller.step(ELBOW_Q0, controller.value(ELBOW_Q0) + 0.01, np.zeros(3))
        before = controller.last_record
        with pytest.raises(clik_pin.SingularJacobian):
            controller.step(np.zeros(3), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        after = controller.last_record
        assert after is not None and after.q is q
        assert (after.iterations, after.evaluations, after.converged) == (
            before.iterations, before.evaluations, before.converged)


def test_without_its_extension_clik_pin_does_not_import_and_says_how_to_build_it(tmp_path):
    """No silent second engine: a missing compiled core is an ImportError that names the fix."""
    blocker = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name in ('clik_pin._core', 'clik_pin._core_build'):\n"
        "            raise ModuleNotFoundError(name)\n"
        "sys.meta_path.insert(0, Block())\n"
    )
    for statement in ("import clik_pin", "import clik_pin.backend", "from clik_pin import run"):
        done = subprocess.run([sys.executable, "-c", blocker + statement], capture_output=True, text=True,
                              timeout=120, cwd=tmp_path)
        assert done.returncode == 1, (statement, done.stderr)
        last = done.stderr.strip().splitlines()[-1]
        assert last.startswith("ImportError: clik_pin's compiled core is not built"), (statement, last)
        assert "pip install -e ." in last and "C++17" in last


def test_the_core_reads_the_model_as_it_is_now(elbow):
    """The core runs on the caller's pin.Model itself: a model changed in place (a longer last link) runs as changed."""
    model = pin.Model(elbow.model)
    assert backend.core_model(model).borrowed
    frame = model.getFrameId("ee")
    model.frames[frame].placement = pin.SE3(np.eye(3), model.frames[frame].placement.translation * 1.5)
    q0 = np.array([0.2, 0.4, 1.2])
    task = make_task("position", model, "ee")
    x0 = task.value(model.createData(), q0)
    path = straight_line(x0, [0.02, 0.0, -0.02], 10, 0.05)
    python = run_unconstrained(model, "ee", path, q0, engine="reference")  # reads the model as it is too
    core = run_unconstrained(model, "ee", path, q0, engine="core")
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=1e-12)


def test_run_batch_on_threads_equals_serial_runs(elbow):
    runs = [{"robot": elbow, "frame": "ee", "path": elbow_line(elbow, n=60), "q0": ELBOW_Q0, "method": method,
             "alpha": alpha, "limits": False} for method in ("ee", "it") for alpha in (1.0, 4.0, 8.0)]
    threaded = run_batch(runs, workers=2)
    serial = [run_unconstrained(**arguments) for arguments in runs]
    assert len(threaded) == len(runs)
    for a, b in zip(threaded, serial, strict=True):
        np.testing.assert_array_equal(a.q, b.q)
    with pytest.raises(clik_pin.InvalidArgument, match="workers must be an integer >= 1"):
        run_batch(runs, workers=0)


@pytest.mark.parametrize("workers", [1, 2])
def test_run_batch_returns_each_failed_run_in_its_place(elbow, workers):
    """errors='return': a bad run gives its error where its result would be; the others run on."""
    good = {"robot": elbow, "frame": "ee", "path": elbow_line(elbow, n=20), "q0": ELBOW_Q0, "limits": False,
            "warn": False}
    runs = [good, {**good, "alpha": float("nan")}, {**good, "frame": "no-such-frame"}, good]
    results = run_batch(runs, workers=workers, errors="return")
    assert isinstance(results[1], clik_pin.InvalidArgument) and "alpha" in str(results[1])
    assert isinstance(results[2], clik_pin.FrameNotFound)
    np.testing.assert_array_equal(results[0].q, results[3].q)
    with pytest.raises(clik_pin.InvalidArgument):
        run_batch(runs, workers=workers)


def test_the_cli_has_no_backend_option(capsys):
    from clik_pin.cli import main

    assert main(["run", "--scenario", "paper", "--backend", "python", "--quiet"]) == 2
    assert "unrecognized arguments: --backend python" in capsys.readouterr().err


def test_another_pin_than_the_build_fails_with_the_fix(monkeypatch):
    """libpinocchio's ABI changes between versions: loading the core against another pin must not happen."""
    from clik_pin import compiled

    real_version = compiled.importlib.metadata.version
    monkeypatch.setattr(compiled.importlib.metadata, "version",
                        lambda name: "9.9.9" if name == "pin" else real_version(name))
    built = importlib.import_module("clik_pin._core_build").PIN_VERSION
    expected = rf"built against pin {re.escape(built)} but pin 9\.9\.9 is installed.*reinstall"
    with pytest.raises(ImportError, match=expected):
        compiled._load_core()


def test_the_environment_variable_is_gone(elbow, monkeypatch):
    """CLIK_PIN_BACKEND=python no longer switches the engine: the run is the core's."""
    monkeypatch.setenv("CLIK_PIN_BACKEND", "python")
    result = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0)
    assert "backend" not in result.meta and "engine" not in result.meta


# ------------------------------------------------------------------ user inverses on the core


class WeightedDamped(GeneralizedInverse):
    """A user inverse: joint-weighted damped least squares, Δθ = W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹t; singular below a floor."""

    name = "weighted-damped"

    def __init__(self, weights, damping=1e-3, floor=0.0):
        self.inverse_weights = 1.0 / np.asarray(weights, dtype=float)
        self.damping = damping
        self.floor = floor

    def apply(self, jacobian, task_vector):
        scaled = jacobian * self.inverse_weights
        gram = scaled @ jacobian.T
        if np.linalg.det(gram) < self.floor:
            raise clik_pin.SingularJacobian(None, float(np.linalg.det(gram)))
        return scaled.T @ np.linalg.solve(gram + self.damping**2 * np.eye(gram.shape[0]), task_vector)


@pytest.mark.parametrize("method", ["ee", "it"])
@pytest.mark.parametrize("limits", [False, None])
def test_a_user_inverse_runs_on_the_core_as_on_python(panda, method, limits):
    """The core calls the user's apply(J, t) back, for the task's J and the limits' column subsets alike."""
    inverse = WeightedDamped(weights=np.linspace(1.0, 3.0, panda.model.nv))
    target = pin.XYZQUATToSE3(make_task("pose", panda.model, "panda_hand").value(panda.model.createData(), PANDA_Q0))
    target.translation += np.array([0.05, -0.03, 0.02])
    runs = {name: run_on(name, panda, "panda_hand", target, PANDA_Q0, method=method, inverse=inverse, limits=limits,
                               warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    assert runs["core"].status == runs["reference"].status


def test_a_user_inverse_reporting_a_singularity_stops_the_run_like_on_python(panda):
    inverse = WeightedDamped(weights=np.ones(panda.model.nv), floor=np.inf)  # singular everywhere
    task = make_task("position", panda.model, "panda_hand")
    path = straight_line(task.value(panda.model.createData(), PANDA_Q0), [0.01, 0.0, 0.0], 10, 0.01)
    runs = {name: run_on(name, panda, "panda_hand", path, PANDA_Q0, inverse=inverse, on_singular="stop",
                               limits=False, warn=False) for name in ENGINES}
    assert runs["core"].status == runs["reference"].status == "singular"
    assert runs["core"].stop_step == runs["reference"].stop_step
    assert runs["core"].stop_reason == runs["reference"].stop_reason
    with pytest.raises(clik_pin.SingularJacobian, match="at step k=0"):
        run_on("core", panda, "panda_hand", path, PANDA_Q0, inverse=inverse, limits=False)


# ------------------------------------------------------------------ a user task on a Lie group of its own


class RotationMatrixTask(clik_pin.Task):
    """A user's orientation task on SO(3) with its own ⊖ and ⊕: x is R row by row (9 values), e = Log(Rᵀ R_d)
    (3 rows, the LOCAL frame's angular Jacobian), and with Jacobian derivatives for Newton, from Pinocchio's
    kinematic Hessian. The same geometry as the built-in orientation task, stored another way."""

    dim, value_size, kind = 3, 9, "rotation-matrix"

    def kinematics(self, data, q):
        pin.computeJointJacobians(self.model, data, q)
        rotation = pin.updateFramePlacement(self.model, data, self.frame_id).rotation
        jacobian = pin.getFrameJacobian(self.model, data, self.frame_id, pin.LOCAL)
        return rotation.reshape(9).copy(), jacobian[3:]

    def error(self, x_d, x):
        return pin.log3(x.reshape(3, 3).T @ x_d.reshape(3, 3))

    def integrate(self, x, v):
        return (x.reshape(3, 3) @ pin.exp3(v)).reshape(9)

    def error_jacobian(self, x_d, x, jacobian):
        relative = x.reshape(3, 3).T @ x_d.reshape(3, 3)
        return -pin.Jlog3(relative) @ relative.T @ jacobian

    def jacobian_derivatives(self, data, q):
        pin.computeJointJacobians(self.model, data, q)
        pin.updateFramePlacements(self.model, data)
        pin.computeJointKinematicHessians(self.model, data, q)
        raw = pin.getFrameKinematicHessian(self.model, data, self.frame_id, pin.LOCAL)  # (6, nv, nv)
        hessian = np.reshape(np.asarray(raw).ravel(order="C"), raw.shape, order="F")  # the binding's layout
        return np.ascontiguousarray(np.moveaxis(hessian[3:], 2, 0))  # [i] = ∂J/∂θ_i, (3, nv)


def test_the_rotation_matrix_task_is_right(panda):
    """The user task of these tests, against finite differences: ⊖ inverts ⊕, J and ∂J/∂θ."""
    task, model = RotationMatrixTask(panda.model, "panda_hand"), panda.model
    x, jacobian = task.kinematics(model.createData(), PANDA_Q0)
    v = np.array([0.1, -0.2, 0.05])
    np.testing.assert_allclose(task.error(task.integrate(x, v), x), v, atol=1e-12)
    step = 1e-6

    def at(dq):
        return task.kinematics(model.createData(), pin.integrate(model, PANDA_Q0, dq))

    for i, direction in enumerate(np.eye(model.nv)):
        (x_plus, j_plus), (x_minus, j_minus) = at(step * direction), at(-step * direction)
        np.testing.assert_allclose(task.error(x_plus, x_minus) / (2 * step), jacobian[:, i], atol=1e-7)
        np.testing.assert_allclose((j_plus - j_minus) / (2 * step),
                                   task.jacobian_derivatives(model.createData(), PANDA_Q0)[i], atol=1e-7)


def rotation_problem(panda):
    task = RotationMatrixTask(panda.model, "panda_hand")
    start = task.value(panda.model.createData(), PANDA_Q0)
    target = task.integrate(start, np.array([0.2, -0.1, 0.3]))
    return task, geodesic(start, target, 40, 0.01, ops=task)


@pytest.mark.parametrize("method, solver", [("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton"),
                                            ("it", "newton"), ("it", "quasi-newton")])
@pytest.mark.parametrize("limits", [False, None])
def test_a_user_task_on_its_own_group_runs_on_the_core_as_on_the_reference(panda, method, solver, limits):
    """The core calls back the user's ⊖, ⊕ (and for Newton ∂J/∂θ and ∂e/∂θ) and follows the rotation."""
    task, path = rotation_problem(panda)
    runs = {name: run_on(name, panda, None, path, PANDA_Q0, task=task, method=method, solver=solver, alpha=20.0,
                         limits=limits, warn=False) for name in ENGINES}
    np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL)
    np.testing.assert_array_equal(runs["core"].iterations, runs["reference"].iterations)
    assert runs["core"].status == runs["reference"].status
    assert np.linalg.norm(runs["core"].error[-1]) < 5e-3  # [rad]: followed (EE lags by ~2e-3 at α = 20)


def test_a_user_task_on_its_own_group_is_the_built_in_orientation_task_stored_as_a_matrix(panda):
    """An independent check of the callbacks: the same rotation as the built-in (quaternion) task gives its run."""
    task, path = rotation_problem(panda)
    user = run_unconstrained(panda, None, path, PANDA_Q0, task=task, method="it", solver="newton", alpha=20.0)
    built_in_task = make_task("orientation", panda.model, "panda_hand")
    quaternions = np.array([pin.Quaternion(x.reshape(3, 3)).coeffs() for x in path.x_d])
    quaternions[quaternions[:, 3] < 0] *= -1
    built_in_path = clik_pin.DesiredPath(x_d=quaternions, dx_d=path.dx_d, dt=path.dt)
    built_in = run_unconstrained(panda, None, built_in_path, PANDA_Q0, task=built_in_task, method="it",
                                 solver="newton", alpha=20.0)
    np.testing.assert_allclose(user.q, built_in.q, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(user.iterations, built_in.iterations)


def test_a_user_task_without_its_own_error_jacobian_shape_is_named(panda):
    class WrongShape(RotationMatrixTask):
        def error(self, x_d, x):
            return np.zeros(2)

    task, path = rotation_problem(panda)
    with pytest.raises(clik_pin.InvalidArgument, match=r"error\(x_d, x\) must return shape \(3,\), got \(2,\)"):
        run_unconstrained(panda, None, path, PANDA_Q0, task=WrongShape(panda.model, "panda_hand"))


# ------------------------------------------------------------------ user null-space terms on the core


class TowardPosture(clik_pin.inverse.NullSpaceObjective):
    """A user objective: z = k·(θ_ref − θ), which on revolute joints is the built-in Posture."""

    name = "toward"

    def __init__(self, q_ref, gain):
        self.q_ref, self.gain = np.asarray(q_ref, dtype=float), gain

    def velocity(self, q):
        return self.gain * (self.q_ref - q)


class PostureInverse(GeneralizedInverse):
    """A user inverse with a term of its own at θ (apply_at): minimum norm plus a pull to a posture."""

    name = "posture-inverse"

    def __init__(self, q_ref, gain):
        self.q_ref, self.gain = np.asarray(q_ref, dtype=float), gain

    def apply(self, jacobian, task_vector):
        return np.linalg.pinv(jacobian) @ task_vector

    def apply_at(self, jacobian, task_vector, q):
        z = self.gain * (self.q_ref - q)
        return self.apply(jacobian, task_vector) + z - self.apply(jacobian, jacobian @ z)


def posture_problem(panda):
    target = pin.XYZQUATToSE3(make_task("pose", panda.model, "panda_hand").value(panda.model.createData(), PANDA_Q0))
    target.translation += np.array([0.04, -0.02, 0.03])
    q_ref = PANDA_Q0 + np.linspace(-0.2, 0.2, panda.model.nq)
    return target, q_ref


@pytest.mark.parametrize("limits", [False, None])
def test_a_user_objective_and_a_user_apply_at_run_on_the_core_as_on_the_reference(panda, limits):
    target, q_ref = posture_problem(panda)
    inverses = {
        "user objective": clik_pin.TaskPriority(TowardPosture(q_ref, 2.0)),
        "user apply_at": PostureInverse(q_ref, 2.0),
    }
    for label, inverse in inverses.items():
        runs = {name: run_on(name, panda, "panda_hand", target, PANDA_Q0, method="it", inverse=inverse,
                             limits=limits, warn=False) for name in ENGINES}
        np.testing.assert_allclose(runs["core"].q, runs["reference"].q, rtol=0, atol=SAME_RUN_TOL, err_msg=label)
        assert runs["core"].status == runs["reference"].status == "ok", label


def test_a_user_objective_equals_the_built_in_posture(panda):
    """Independent of the reference: the called-back objective gives the built-in objective's run."""
    target, q_ref = posture_problem(panda)
    user = run_unconstrained(panda, "panda_hand", target, PANDA_Q0, method="it",
                             inverse=clik_pin.TaskPriority(TowardPosture(q_ref, 2.0)))
    built_in = run_unconstrained(panda, "panda_hand", target, PANDA_Q0, method="it",
                                 inverse=clik_pin.TaskPriority(clik_pin.inverse.Posture(panda.model, q_ref, 2.0)))
    np.testing.assert_allclose(user.q, built_in.q, rtol=0, atol=1e-12)
    moved = np.abs(user.q[-1] - PANDA_Q0).max()
    assert moved > 1e-3  # the objective did act


# ------------------------------------------------------------------ what the core refuses, by name


def test_a_solver_of_the_users_is_refused_by_name(elbow):
    class MySolver(FixedPoint):
        pass

    with pytest.raises(clik_pin.InvalidArgument, match=r"the solver is a MySolver; the core runs FixedPoint"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it", solver=MySolver())
    with pytest.raises(clik_pin.InvalidArgument, match=r"the solver is a MySolver"):
        clik_pin.ClikController(elbow.model, "ee", task="position", method="it", solver=MySolver())


def test_nothing_at_run_time_calls_a_built_in_tasks_plain_numerics(panda, monkeypatch):
    """The plain tasks are the tests' oracle only: with every one of their numerics made to raise,
    runs (a pose target, a masked pose, a stack), the paths they need and a controller still work.

    Paths included: a geodesic's samples take the task's ⊖ and ⊕ from its ``_core.Task``, a pose
    path without a task from a bound pose kind (``clik_pin.core_task``, ``paths._PoseOps``).
    """
    from clik_pin import paths, tasks
    from clik_pin.poses import placements_of
    from clik_pin.reference import tasks as plain_tasks

    def refuse(*args, **kwargs):
        raise AssertionError("a plain task's numerics were called at run time")

    kinds = [*tasks.TASKS.values(), *tasks.STACK_ONLY_KINDS.values(), tasks.MaskedTask, tasks.TaskStack]
    for cls in kinds:
        for name in tasks.NUMERICS:
            if name in vars(cls):
                monkeypatch.setattr(cls, name, refuse)
    for name in ("kinematics", "error", "integrate", "error_jacobian", "jacobian_derivatives"):
        monkeypatch.setattr(plain_tasks, name, refuse)  # the reference's, which nothing at run time calls
    start = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.4, 0.1, 0.5]))
    goal = start * pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.2), np.array([0.03, 0.0, -0.02]))
    assert clik_pin.run(panda, "panda_hand", goal, task="pose", warn=False).status in ("ok", "missed")
    masked = make_task("pose", panda.model, "panda_hand", mask=[1, 1, 1, 0, 0, 1])
    assert clik_pin.run(panda, None, goal, task=masked, warn=False).q.shape[1] == panda.model.nq
    stack = tasks.TaskStack([tasks.StackedTask(tasks.PositionTask(panda.model, "panda_hand"), "reach", 1.0),
                             tasks.StackedTask(tasks.OrientationTask(panda.model, "panda_hand"), "grip", 0.5)])
    x0 = backend.task_kinematics(stack, PANDA_Q0)[0]
    assert clik_pin.run(panda, None, geodesic(x0, x0, 20, 0.01, ops=stack), PANDA_Q0, task=stack,
                        warn=False).status == "ok"
    path = paths.pose_path(start, goal, 20, 0.01)
    samples = paths.from_samples(placements_of(path.x_d), 0.01)  # a list of pin.SE3, no task
    np.testing.assert_allclose(samples.x_d, path.x_d, rtol=0, atol=1e-12)
    samples = paths.from_samples(path.x_d, 0.01, ops=make_task("pose", panda.model, "panda_hand"))
    np.testing.assert_allclose(samples.x_d, path.x_d, rtol=0, atol=1e-12)
    controller = clik_pin.ClikController(panda, "panda_hand", task="pose")
    controller.step(PANDA_Q0, path.x_d[1], path.dx_d[1], path.x_d[2], path.dx_d[2])
    assert np.isfinite(controller.error(PANDA_Q0, path.x_d[1])).all()


@pytest.mark.parametrize("limits", ["saturate", "clamp", "off"])
def test_runs_and_controllers_build_no_plain_integrator(panda, limits, monkeypatch):
    """What a run or a controller builds is the core's description (``stepping.Stepper``); the plain
    integrator, saturated law and saturating integrator are the reference's, built when it steps."""
    from clik_pin.reference import integrator, saturated

    def refuse(*args, **kwargs):
        raise AssertionError("a plain integrator was built at run time")

    for cls in (integrator.Integrator, saturated.SaturatedLaw, saturated.SaturatingIntegrator):
        monkeypatch.setattr(cls, "__init__", refuse)
    goal = np.array([0.35, 0.05, 0.55])
    for method, solver in (("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton")):
        result = clik_pin.run(panda, "panda_hand", goal, PANDA_Q0, task="position", method=method, solver=solver,
                              limits=limits, warn=False)
        assert np.isfinite(result.q).all()
    controller = clik_pin.ClikController(panda, "panda_hand", task="position", method="it", limits=limits)
    x = controller.value(PANDA_Q0)
    assert np.isfinite(controller.step(PANDA_Q0, x, np.zeros(3), x, np.zeros(3))).all()
    with pytest.raises(AssertionError, match="plain integrator"):  # the reference builds its own
        ReferenceController(panda, "panda_hand", task="position", limits=limits).step(PANDA_Q0, x, np.zeros(3),
                                                                                      x, np.zeros(3))
