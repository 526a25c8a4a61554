"""The one-cycle solver: same trajectory as the whole-path run, own pin.Data, user loop."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.controller import ClikController
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

#: Same arithmetic in a different loop: agreement to round-off.
SAME = 1e-12


@pytest.fixture(scope="module")
def arm():
    model = pin.buildSampleModelManipulator()
    q0 = pin.integrate(model, pin.neutral(model), np.array([0.3, -0.4, 0.6, 0.2, 0.5, -0.3]))
    return model, q0


@pytest.mark.parametrize("method", METHOD_NAMES)
def test_step_by_step_equals_the_whole_path_run(arm, method):
    model, q0 = arm
    task = make_task("pose", model, "effector_body")
    x0 = task.value(model.createData(), q0)
    path = geodesic(x0, offset_target("pose", x0, [0.05, 0, 0], [0, 0, 20]), 50, 0.01, ops=task)
    theta = 0.65 if method == "theta" else None
    whole = clik_pin.run(model, "effector_body", path, q0, method=method, theta=theta, alpha=5.0, task=task)
    solver = ClikController(model, "effector_body", task="pose", alpha=5.0, dt=0.01, method=method, theta=theta)
    q = q0
    for k in range(path.n_steps):
        q = solver.step(q, path.x_d[k], path.dx_d[k], path.x_d[k + 1], path.dx_d[k + 1])
        np.testing.assert_allclose(q, whole.q[k + 1], atol=SAME, rtol=0)


def test_predicted_next_sample_tracks_a_constant_velocity(arm):
    model, q0 = arm
    solver = ClikController(model, "effector_body", task="position", alpha=5.0, dt=0.01, method="it")
    x, velocity = solver.value(q0), np.array([0.05, 0.0, 0.0])
    q = q0
    for k in range(100):
        q = solver.step(q, x + k * 0.01 * velocity, velocity)
    assert np.linalg.norm(solver.error(q, x + 100 * 0.01 * velocity)) < 1e-5  # [m]


def test_each_solver_has_its_own_data(arm):
    model, _ = arm
    data = model.createData()
    first = ClikController(model, "effector_body", data=data)
    second = ClikController(model, "effector_body")
    assert first.data is data and first.law.data is data and second.data is not data


def test_wrong_shapes_are_named(arm):
    model, q0 = arm
    solver = ClikController(model, "effector_body", task="pose")
    with pytest.raises(InvalidArgument, match="x_d"):
        solver.step(q0, np.zeros(3), np.zeros(6))
