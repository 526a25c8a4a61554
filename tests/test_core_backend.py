"""Choosing the backend, bad input on the core path, the controller's core step."""

from __future__ import annotations

import importlib
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_Q0, SAME_RUN_TOL, run_unconstrained

import clik_pin
from clik_pin import backend
from clik_pin.simulate import run_batch
from clik_pin.paths import geodesic, offset_target, straight_line
from clik_pin.integrators import PinocchioSpace, get_method
from clik_pin.inverse import GeneralizedInverse
from clik_pin.law import ClikLaw
from clik_pin.tasks import UserTask, make_task

needs_core = pytest.mark.skipif(not backend.available(), reason=f"no compiled core: {backend.missing_reason}")
ELBOW_Q0 = np.array([0.0, 0.3, 1.5])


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


def test_environment_variable_forces_python(elbow, monkeypatch):
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "python")
    result = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, backend="auto")
    assert result.meta["backend"] == "python"
    controller = clik_pin.ClikController(elbow.model, "ee", task="position", limits=False, backend="auto")
    assert controller.backend == "python"


def test_unknown_backend_is_rejected(elbow, monkeypatch):
    with pytest.raises(clik_pin.InvalidArgument, match=r"unknown backend 'fast'; use one of auto, core, python"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, backend="fast")
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "rust")
    with pytest.raises(clik_pin.InvalidArgument, match=r"CLIK_PIN_BACKEND='rust' is not a backend"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0)


@needs_core
def test_auto_takes_the_core_when_it_covers_the_run(elbow):
    result = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it")
    assert result.meta["backend"] == "core" and "backend_note" not in result.meta


def user_position_task(model):
    data = model.createData()
    frame = model.getFrameId("ee")

    def position(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[frame].translation.copy()

    def jacobian(q):
        return pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]

    return UserTask(model, position, jacobian, dim=3)


@needs_core
def test_auto_falls_back_to_python_and_says_why(elbow):
    callback = lambda k, record: None  # noqa: E731 - a per-step callback keeps a run on Python
    result = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, callback=callback)
    assert result.meta["backend"] == "python"
    assert "callback" in result.meta["backend_note"]
    with pytest.raises(clik_pin.InvalidArgument, match=r"the compiled core cannot run this: .*use backend='auto'"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, callback=callback, backend="core")


def test_user_task_on_python_matches_the_built_in_task(elbow):
    """The Python path: a user task equal to the built-in one gives its run."""
    built_in = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it")
    user = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, method="it",
                             task=user_position_task(elbow.model), backend="python")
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


@needs_core
@pytest.mark.parametrize("method", ["ee", "it", "ie", "et"])
@pytest.mark.parametrize("limits", [False, None])
def test_a_user_task_runs_on_the_core_as_on_python(panda, method, limits):
    """The core calls the user's f and J back and does the rest (law, integrator, Algorithm 1, SNS limits) itself."""
    task = distance_task(panda.model, "panda_hand", np.array([0.3, 0.0, 0.3]))
    start = task.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [-0.05], 60, 0.01)
    runs = {name: clik_pin.run(panda, None, path, PANDA_Q0, task=task, method=method, limits=limits, backend=name,
                               warn=False) for name in ("core", "python")}
    assert runs["core"].meta["backend"] == "core"
    np.testing.assert_allclose(runs["core"].q, runs["python"].q, rtol=0, atol=SAME_RUN_TOL)
    np.testing.assert_array_equal(runs["core"].iterations, runs["python"].iterations)
    assert runs["core"].status == runs["python"].status
    assert abs(runs["core"].error[-1, 0]) < 1e-3  # [m]: the distance shrank by 5 cm, tracked within 1 mm


@needs_core
def test_a_task_subclass_runs_on_the_core(panda):
    task = HeightTask(panda.model, "panda_hand")
    start = task.value(panda.model.createData(), PANDA_Q0)
    path = straight_line(start, [0.04], 40, 0.01)
    core = clik_pin.run(panda, None, path, PANDA_Q0, task=task, backend="core", warn=False)
    python = clik_pin.run(panda, None, path, PANDA_Q0, task=task, backend="python", warn=False)
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=SAME_RUN_TOL)


@needs_core
def test_a_user_task_raising_in_the_core_raises_its_own_error(panda):
    def broken(q):
        raise ValueError("user code failed at this configuration")

    task = UserTask(panda.model, broken, lambda q: np.zeros((1, panda.model.nv)), dim=1)
    path = straight_line([0.0], [0.01], 5, 0.01)
    with pytest.raises(ValueError, match="user code failed at this configuration"):
        clik_pin.run(panda, None, path, PANDA_Q0, task=task, backend="core")
    wrong = UserTask(panda.model, lambda q: np.zeros(1), lambda q: np.zeros((2, panda.model.nv)), dim=1)
    for name in ("core", "python"):
        with pytest.raises(clik_pin.InvalidArgument, match=r"jacobian\(q\) must return shape \(1, 9\)"):
            clik_pin.run(panda, None, path, PANDA_Q0, task=wrong, backend=name)


@needs_core
def test_a_user_task_without_derivatives_takes_quasi_newton_on_the_core_and_refuses_newton(panda):
    task = distance_task(panda.model, "panda_hand", np.array([0.3, 0.0, 0.3]))
    path = straight_line(task.value(panda.model.createData(), PANDA_Q0), [-0.01], 10, 0.01)
    runs = {name: clik_pin.run(panda, None, path, PANDA_Q0, task=task, method="ie", solver="quasi-newton",
                               backend=name, warn=False) for name in ("core", "python")}
    assert runs["core"].meta["backend"] == "core"
    np.testing.assert_allclose(runs["core"].q, runs["python"].q, rtol=0, atol=SAME_RUN_TOL)
    for name in ("auto", "python"):
        with pytest.raises(clik_pin.InvalidArgument, match="does not provide Jacobian derivatives"):
            clik_pin.run(panda, None, path, PANDA_Q0, task=task, method="ie", solver="newton", backend=name)


# ------------------------------------------------------------------ bad input: the same errors on both paths


@needs_core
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
    for name in ("python", "core"):
        with pytest.raises(error) as raised:
            run_unconstrained(**arguments, backend=name)
        messages.append(str(raised.value))
    assert messages[0] == messages[1]


@needs_core
def test_the_core_rejects_bad_configurations_without_aborting(elbow):
    """Direct misuse of the extension raises Python errors, never a C++ abort."""
    core_model = backend.core_model(elbow.model)
    law = ClikLaw(make_task("position", elbow.model, "ee"), elbow_line(elbow), 1.0)
    config = backend.core_config(law, get_method("ee"), None, PinocchioSpace(elbow.model), 0.05)
    with pytest.raises(clik_pin.InvalidArgument, match=r"frame id 999 is not in the model"):
        backend.core.Solver(core_model, {**config, "frame_id": 999})
    with pytest.raises(clik_pin.InvalidArgument, match=r"no task cartwheel"):
        backend.core.Solver(core_model, {**config, "task": "cartwheel"})
    with pytest.raises(clik_pin.InvalidArgument, match=r"lacks 'alpha'"):
        backend.core.Solver(core_model, {key: value for key, value in config.items() if key != "alpha"})
    with pytest.raises(clik_pin.InvalidArgument, match=r"cannot read this model"):
        backend.core.Model("22 serialization::archive 20 garbage")
    solver = backend.core.Solver(core_model, config)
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


@needs_core
@pytest.mark.parametrize("method, solver", [("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton")])
def test_controller_core_step_equals_python_step(panda, method, solver):
    path = pose_controller_inputs(panda)
    controllers = [clik_pin.ClikController(panda.model, "panda_hand", task="pose", method=method, solver=solver,
                                           dt=0.01, limits=False, backend=name) for name in ("python", "core")]
    assert [c.backend for c in controllers] == ["python", "core"]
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


@needs_core
def test_controller_core_step_rejects_bad_input_like_python(panda):
    path = pose_controller_inputs(panda)
    controllers = [clik_pin.ClikController(panda.model, "panda_hand", task="pose", limits=False, backend=name)
                   for name in ("python", "core")]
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


@needs_core
def test_controller_singular_configuration_is_the_same_error(elbow):
    controllers = [clik_pin.ClikController(elbow.model, "ee", task="position", limits=False, backend=name)
                   for name in ("python", "core")]
    messages = []
    for controller in controllers:
        with pytest.raises(clik_pin.SingularJacobian) as raised:
            controller.step(np.zeros(3), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        messages.append(str(raised.value))
    assert messages[0] == messages[1]


def test_missing_extension_runs_python_with_one_warning(elbow, monkeypatch):
    monkeypatch.setattr(backend, "core", None)
    monkeypatch.setattr(backend, "missing_reason", "the compiled core is not built (test)")
    monkeypatch.setattr(backend, "_warned", False)
    monkeypatch.delenv(backend.ENVIRONMENT_VARIABLE, raising=False)
    with pytest.warns(RuntimeWarning, match=r"clik_pin runs on its Python path: the compiled core is not built"):
        first = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the warning comes once, not per run
        second = run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0)
    assert first.meta["backend"] == second.meta["backend"] == "python"
    with pytest.raises(clik_pin.InvalidArgument, match=r"the compiled core cannot run this: the compiled core is not"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, backend="core")


@needs_core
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
    python = run_unconstrained(model, "ee", path, q0, backend="python")
    core = run_unconstrained(model, "ee", path, q0, backend="core")
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=1e-12)


@needs_core
def test_run_batch_on_threads_equals_serial_runs(elbow):
    runs = [{"robot": elbow, "frame": "ee", "path": elbow_line(elbow, n=60), "q0": ELBOW_Q0, "method": method,
             "alpha": alpha, "limits": False} for method in ("ee", "it") for alpha in (1.0, 4.0, 8.0)]
    threaded = run_batch(runs, workers=2)
    serial = [run_unconstrained(**arguments) for arguments in runs]
    assert len(threaded) == len(runs)
    for a, b in zip(threaded, serial, strict=True):
        assert a.meta["backend"] == "core"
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


@needs_core
@pytest.mark.parametrize("name", ["core", "python"])
def test_cli_run_takes_the_backend(tmp_path, name):
    from clik_pin.cli import main

    out = tmp_path / "run.npz"
    assert main(["run", "--scenario", "paper", "--method", "it", "--alpha", "5", "--backend", name,
                 "--out", str(out), "--quiet"]) == 0
    assert clik_pin.load_result(out).meta["backend"] == name


@needs_core
def test_another_pin_than_the_build_fails_with_the_fix(monkeypatch):
    """libpinocchio's ABI changes between versions: loading the core against another pin must not happen."""
    real_version = backend.importlib.metadata.version
    monkeypatch.setattr(backend.importlib.metadata, "version",
                        lambda name: "9.9.9" if name == "pin" else real_version(name))
    built = importlib.import_module("clik_pin._core_build").PIN_VERSION
    expected = rf"built against pin {re.escape(built)} but pin 9\.9\.9 is installed.*reinstall"
    with pytest.raises(ImportError, match=expected):
        backend._load_core()
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "python")
    assert backend._load_core() == (None, "CLIK_PIN_BACKEND=python")


def test_environment_variable_keeps_an_explicit_core_from_running_python(elbow, monkeypatch):
    monkeypatch.setenv(backend.ENVIRONMENT_VARIABLE, "python")
    monkeypatch.setattr(backend, "core", None)
    monkeypatch.setattr(backend, "missing_reason", "CLIK_PIN_BACKEND=python")
    with pytest.raises(clik_pin.InvalidArgument, match=r"cannot run this: CLIK_PIN_BACKEND=python"):
        run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, backend="core")
    assert run_unconstrained(elbow, "ee", elbow_line(elbow), ELBOW_Q0, backend="python").meta["backend"] == "python"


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


@needs_core
@pytest.mark.parametrize("method", ["ee", "it"])
@pytest.mark.parametrize("limits", [False, None])
def test_a_user_inverse_runs_on_the_core_as_on_python(panda, method, limits):
    """The core calls the user's apply(J, t) back, for the task's J and the limits' column subsets alike."""
    inverse = WeightedDamped(weights=np.linspace(1.0, 3.0, panda.model.nv))
    target = pin.XYZQUATToSE3(make_task("pose", panda.model, "panda_hand").value(panda.model.createData(), PANDA_Q0))
    target.translation += np.array([0.05, -0.03, 0.02])
    runs = {name: clik_pin.run(panda, "panda_hand", target, PANDA_Q0, method=method, inverse=inverse, limits=limits,
                               backend=name, warn=False) for name in ("core", "python")}
    assert runs["core"].meta["backend"] == "core"
    np.testing.assert_allclose(runs["core"].q, runs["python"].q, rtol=0, atol=SAME_RUN_TOL)
    assert runs["core"].status == runs["python"].status


@needs_core
def test_a_user_inverse_reporting_a_singularity_stops_the_run_like_on_python(panda):
    inverse = WeightedDamped(weights=np.ones(panda.model.nv), floor=np.inf)  # singular everywhere
    task = make_task("position", panda.model, "panda_hand")
    path = straight_line(task.value(panda.model.createData(), PANDA_Q0), [0.01, 0.0, 0.0], 10, 0.01)
    runs = {name: clik_pin.run(panda, "panda_hand", path, PANDA_Q0, inverse=inverse, on_singular="stop",
                               limits=False, backend=name, warn=False) for name in ("core", "python")}
    assert runs["core"].status == runs["python"].status == "singular"
    assert runs["core"].stop_step == runs["python"].stop_step
    assert runs["core"].stop_reason == runs["python"].stop_reason
    with pytest.raises(clik_pin.SingularJacobian, match="at step k=0"):
        clik_pin.run(panda, "panda_hand", path, PANDA_Q0, inverse=inverse, limits=False, backend="core")
