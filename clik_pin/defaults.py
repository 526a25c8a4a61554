"""The one set of defaults of :func:`clik_pin.run`, :class:`clik_pin.ClikController` and ``clik-pin run``.

Chosen for real arms (the paper's scenarios set their own, see ``clik_pin.paper``):

- :data:`TASK` ``"pose"``: a hand is placed in position *and* orientation; a run given a path of
  another kind (3-wide positions, 4-wide quaternions) takes the task that path is for
  (:data:`TASK_BY_WIDTH`, :func:`task_kind_for`);
- :data:`METHOD` ``"it"``: the implicit trapezoid, second order (the paper's best method);
- :data:`ALPHA` 5 [1/s]: at T_s = 0.01 s, α·T_s = 0.05, far inside every method's stability bound,
  and an initial error decays by e in 0.2 s;
- :data:`ITERATIONS` ``"tol:1e-10,cap:50"``: the implicit step iterates until its alteration is
  below 1e-10 rad (4.8 iterations a step on a Panda pose path at α·T_s = 0.05) instead of the paper's fixed
  M = ⌊5(1+α)⌋ = 30 (eq. 52), which costs five times as much for the same result;
- :data:`DT` 0.01 [s] for a controller (a run takes the path's);
- limits on (``limits=None``: saturated, SNS, wherever the model has finite position limits);
- the start posture: the arm's home posture when the arm is known (by name, or by the SHA-256 of
  its URDF file when loaded by path), else ``pin.neutral`` (see :func:`start_configuration`); a
  near-singular start is warned about (:mod:`clik_pin.status`).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.arms import ARMS, home_configuration
from clik_pin.robot import Robot, bundled_urdf_path

TASK = "pose"
#: The task kind a path's value width calls for, when no task is given (a pose otherwise).
TASK_BY_WIDTH = {7: "pose", 4: "orientation", 3: "position", 2: "planar-position"}
METHOD = "it"
ALPHA = 5.0  # [1/s]
ITERATIONS = "tol:1e-10,cap:50"
DT = 0.01  # [s]
#: Steps of the path a run builds to a target it is given instead of a path (3 s at DT).
TARGET_STEPS = 300


@functools.cache
def _known_urdf_sha256(name: str) -> str | None:
    """SHA-256 of the URDF file a known arm is loaded from (without building its model), or ``None``."""
    try:
        if name == "elbow3r":
            path = bundled_urdf_path()
        else:
            from example_robot_data.robots_loader import ROBOTS, getModelPath

            loader = ROBOTS[name]
            relative = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
            path = Path(getModelPath(relative)) / relative
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except Exception:  # noqa: BLE001 - an arm whose file cannot be found is simply not recognised
        return None


def known_arm(robot: Robot) -> str | None:
    """The name in :data:`clik_pin.arms.ARMS` of ``robot``, or ``None``.

    By its name when loaded by name, by the SHA-256 of its URDF when loaded from a file (so the
    same file gives the same arm whatever it is called).
    """
    if robot.source == robot.name and robot.name in ARMS:
        return robot.name
    if robot.urdf_sha256 is not None:
        for name in ARMS:
            if _known_urdf_sha256(name) == robot.urdf_sha256:
                return name
    return None


def start_configuration(robot: Robot) -> NDArray[np.float64]:
    """θ[0] when none is given: the known arm's home posture, else ``pin.neutral`` (a copy)."""
    name = known_arm(robot)
    return home_configuration(robot.model, name) if name is not None else np.array(pin.neutral(robot.model))


def default_frame_of(robot: Robot) -> str | None:
    """The end-effector frame of a known arm, or ``None``."""
    name = known_arm(robot)
    return ARMS[name].frame if name is not None else None


def task_kind_for(value_width: int | None) -> str:
    """The default task kind for a path whose values have ``value_width`` columns (``None``: no path)."""
    return TASK_BY_WIDTH.get(value_width, TASK) if value_width is not None else TASK
