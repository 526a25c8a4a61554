"""A floating base is held by default and moves only when asked (issue 21, item 5).

Every free-flyer robot of the installed example-robot-data is tried (its model built from its
URDF with the free-flyer root its loader adds, without meshes, so the whole class runs in
seconds): by default a short run keeps the base's configuration bit for bit on the core and the reference,
with ``free_base=True`` the base moves, and ``params["base"]`` says which.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from os.path import join

import numpy as np
import pinocchio as pin
import pytest
from conftest import ENGINES, run_on

import clik_pin
from clik_pin.cli import main
from clik_pin.limits import JointLimits, floating_base
from clik_pin.paths import geodesic
from clik_pin.tasks import make_task


def _free_flyer_loaders() -> list[str]:
    from example_robot_data.robots_loader import ROBOTS

    return sorted(name for name, loader in ROBOTS.items() if loader.free_flyer and loader.urdf_filename)


def _model(name: str) -> pin.Model:
    """The robot's kinematic model as its loader builds it (URDF + free-flyer root), without geometry."""
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS[name]
    relative = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        model_path = loader.model_path or getModelPath(relative)
        return pin.buildModelFromUrdf(join(model_path, relative), pin.JointModelFreeFlyer())


def _problem(model: pin.Model):
    """A frame on the model's last joint, a start inside the limits and a 2 cm move of 5 steps."""
    frame = max(range(model.nframes), key=lambda f: (model.frames[f].parentJoint, f))
    task = make_task("position", model, frame)
    limits = JointLimits.from_model(model)
    q0 = pin.neutral(model)
    with np.errstate(invalid="ignore"):
        span = limits.upper - limits.lower
        inside = np.clip(q0, limits.lower + 0.1 * span, limits.upper - 0.1 * span)
    q0 = np.where(limits.bounded, inside, q0)
    q0[:3] = (0.1, -0.2, 0.3)  # the base somewhere, turned: a held base must stay exactly there
    q0[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)).coeffs()
    x0 = task.value(model.createData(), q0)
    return task, q0, geodesic(x0, x0 + np.array([0.02, 0.0, 0.01]), 5, 0.01, ops=task)


FREE_FLYERS = _free_flyer_loaders()


def test_the_class_is_not_empty():
    assert len(FREE_FLYERS) >= 20 and {"talos", "anymal", "solo12", "romeo"} <= set(FREE_FLYERS)


@pytest.mark.parametrize("name", FREE_FLYERS)
def test_free_flyer_base_is_held_bit_for_bit_unless_freed(name):
    model = _model(name)
    base = floating_base(model)
    assert base is not None and base.kind == "free-flyer" and base.q_index.tolist() == list(range(7))
    task, q0, path = _problem(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for engine in ENGINES:
            held = run_on(engine, model, task.frame, path, q0, task=task, on_singular="stop")
            assert held.n_steps == 5, held.stop_reason
            np.testing.assert_array_equal(held.q[:, :7], np.tile(q0[:7], (6, 1)))  # bit for bit
            assert held.params["base"] == {"joint": base.joint, "kind": "free-flyer", "held": True}
            assert not any(w["kind"] == "joint-speed" for w in held.warnings)
            assert not any("root_joint" in w["message"] for w in held.warnings if w["kind"] == "limit")
        freed = clik_pin.run(model, task.frame, path, q0, task=task, on_singular="stop", free_base=True)
    assert freed.params["base"]["held"] is False
    assert np.max(np.abs(freed.q[-1, :7] - q0[:7])) > 1e-6  # the base takes part of the move


def test_the_base_is_held_with_the_limits_off_too():
    model = _model("talos")
    task, q0, path = _problem(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = clik_pin.run(model, task.frame, path, q0, task=task, limits="off")
    np.testing.assert_array_equal(result.q[:, :7], np.tile(q0[:7], (6, 1)))
    assert result.params["limits"] == "off" and result.params["velocity_limits"] is None


def test_clamp_cannot_hold_a_base():
    model = _model("talos")
    task, q0, path = _problem(model)
    with pytest.raises(clik_pin.InvalidArgument, match="cannot hold the floating base 'root_joint'.*--free-base"):
        clik_pin.run(model, task.frame, path, q0, task=task, limits="clamp")


def test_arms_have_no_base():
    for name in ("ur5", "panda", "elbow3r"):
        assert floating_base(clik_pin.load_robot(name).model) is None


def test_cli_free_base(capsys, tmp_path):
    """The issue's talos command: held by default (the hand does the 5 cm), moving with --free-base."""
    args = ["run", "--robot", "talos", "--frame", "gripper_left_base_link", "--task", "position",
            "--offset", "0.05", "0", "0.05", "--steps", "40", "-q"]
    assert main([*args, "--out", str(tmp_path / "held.npz")]) == 0
    assert main([*args, "--free-base", "--out", str(tmp_path / "free.npz")]) == 0
    capsys.readouterr()
    held, free = clik_pin.load(tmp_path / "held.npz"), clik_pin.load(tmp_path / "free.npz")
    np.testing.assert_array_equal(held.q[:, :7], np.tile(held.q[0, :7], (41, 1)))
    assert held.params["base"]["held"] and not free.params["base"]["held"]
    assert np.linalg.norm(free.q[-1, :3] - free.q[0, :3]) > 1e-3
