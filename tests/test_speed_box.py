"""Every joint of a limited run has a bounded step, and a step past a speed limit is warned about (issue 21, item 3).

Joints whose URDF gives no speed limit (continuous joints: 0 or inf) get the documented
default, 2π rad/s (:data:`clik_pin.limits.DEFAULT_MAX_SPEED`), in the velocity box the SNS
saturation keeps, on the core and the reference; so a Newton step that does not converge (IE, α = 200) can
no longer move a joint farther than its box allows (the issue's bravo7 run moved continuous
joint 1 by 1.26 rad in one 10 ms step). The truth is the model's own ``velocityLimit`` and the
documented default, not the run's parameters.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import ENGINES, run_on

import clik_pin
from clik_pin.limits import DEFAULT_MAX_SPEED
from clik_pin.paths import geodesic
from clik_pin.status import assess, joint_steps
from clik_pin.tasks import make_task

DT = 0.01
#: (robot, frame, q0 or None for its start posture, mask or None, offset [m]): arms with continuous joints.
ARMS = [
    ("bravo7_no_ee", "contact_point", (1, 0, 1.2, 1.5, 1, 0, 1.0, 1, 0), None, (0.03, 0.0, 0.03)),  # the issue's
    ("bravo7_no_ee", "contact_point", (0.6, 0.8, 0.5, 0.3, 1.5, 0.5, 0.8, 1.0, 0.0), None, (-0.03, 0.02, 0.0)),
    ("kinova", None, None, None, (0.03, 0.0, 0.03)),
    ("kinova", None, None, (1, 0, 1), (-0.05, 0.0, 0.04)),
]


def _box(model) -> np.ndarray:
    """The documented speed box: the URDF's velocity limit, 2π rad/s where it gives none (0 or inf)."""
    limits = np.asarray(model.velocityLimit, dtype=float)
    return np.where((limits > 0) & np.isfinite(limits) & (limits < 1e10), limits, 2.0 * math.pi)


@pytest.mark.parametrize(("name", "frame", "q0", "mask", "offset"), ARMS)
@pytest.mark.parametrize("engine", ENGINES)
def test_newton_at_alpha_200_never_leaves_the_speed_box(name, frame, q0, mask, offset, engine):
    robot = clik_pin.load_robot(name)
    model = robot.model
    frame = frame or model.frames[max(range(model.nframes), key=lambda f: (model.frames[f].parentJoint, f))].name
    q0 = np.array(q0, dtype=float) if q0 is not None else clik_pin.defaults.start_configuration(robot)
    task = make_task("position", model, frame, mask=mask)
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, x0 + np.array(offset), 300, DT, ops=task)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run_on(engine, robot, frame, path, q0, task=task, method="ie", solver="newton", alpha=200.0)
    assert result.n_steps == 300
    rates = np.abs(joint_steps(model, result.q)) / DT
    box = _box(model)
    assert np.all(rates <= box * (1 + 1e-9)), f"max rate/box {np.max(rates / box):.3g}"
    np.testing.assert_array_equal(result.params["velocity_limits"], box)
    assert not any(w["kind"] == "joint-speed" for w in result.warnings)  # the box kept them
    if not result.all_converged:  # the verdict says so
        assert result.status == "not-converged" and any(w["kind"] == "not-converged" for w in result.warnings)


def test_a_joint_without_a_limit_is_warned_at_the_default():
    """A step past 2π rad/s on a continuous joint is warned about, whether or not its bound was kept."""
    model = clik_pin.load_robot("bravo7_no_ee").model
    task = make_task("position", model, "contact_point")
    q = np.tile(np.array([1, 0, 1.2, 1.5, 1, 0, 1.0, 1, 0], dtype=float), (4, 1))
    q[2:, 0], q[2:, 1] = math.cos(1.26), math.sin(1.26)  # joint 1 (continuous, at 0) turns 1.26 rad in step k=1
    for max_speed in (None, np.full(model.nv, np.inf)):  # the model's (inf for joint 1) and "no bound kept"
        verdict = assess(task, q, np.zeros((4, 3)), DT, max_speed=max_speed)
        (warning,) = [w for w in verdict.warnings if w["kind"] == "joint-speed"]
        assert warning["step"] == 1 and "'joint1' moved 1.26" in warning["message"]
        assert f"{DEFAULT_MAX_SPEED:.3g}/s" in warning["message"]
