"""Property test: on random serial arms the compiled core and the Python path give the same run."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from conftest import run_unconstrained
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import clik_pin
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

JOINTS = {"RX": pin.JointModelRX, "RY": pin.JointModelRY, "RZ": pin.JointModelRZ, "PX": pin.JointModelPX,
          "RUBZ": pin.JointModelRUBZ}


def serial_arm(kinds: list[str], lengths: list[float]) -> pin.Model:
    model = pin.Model()
    parent = 0
    for index, (kind, length) in enumerate(zip(kinds, lengths, strict=True)):
        placement = pin.SE3(pin.rpy.rpyToMatrix(0.3 * index, 0.0, 0.2), np.array([0.0, 0.0, length]))
        parent = model.addJoint(parent, JOINTS[kind](), placement, f"j{index}")
        model.appendBodyToJoint(parent, pin.Inertia.FromSphere(1.0, 0.05), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", parent, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1])), pin.FrameType.OP_FRAME))
    return model


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kinds=st.lists(st.sampled_from(sorted(JOINTS)), min_size=3, max_size=7),
    data=st.data(),
    method=st.sampled_from(["ee", "et", "ie", "it"]),
    task=st.sampled_from(["position", "pose"]),
)
def test_core_and_reference_agree_on_random_arms(kinds, data, method, task):
    lengths = data.draw(st.lists(st.floats(0.05, 0.4), min_size=len(kinds), max_size=len(kinds)))
    model = serial_arm(kinds, lengths)
    task_obj = make_task(task, model, "tip")
    if task_obj.dim > model.nv:
        task_obj = make_task(task, model, "tip", mask=[1, 1, 1, 0, 0, 0])
    tangent = np.array(data.draw(st.lists(st.floats(-1.5, 1.5), min_size=model.nv, max_size=model.nv)))
    q0 = pin.integrate(model, pin.neutral(model), tangent)
    x0 = task_obj.value(model.createData(), q0)
    kind = task_obj.task.kind if hasattr(task_obj, "task") else task_obj.kind
    target = offset_target(kind, x0, [0.01, -0.01, 0.01], [2.0, 0.0, -2.0])
    path = geodesic(x0, target, 30, 0.01, ops=task_obj)
    arguments = {"robot": model, "frame": "tip", "path": path, "q0": q0, "task": task_obj, "method": method,
                 "alpha": 5.0, "iterations": "8", "on_singular": "stop",
                 "inverse": clik_pin.DampedLeastSquares(0.05)}
    python = run_unconstrained(**arguments, engine="reference")
    core = run_unconstrained(**arguments, engine="core")
    assert (python.diverged, python.stop_step, python.stop_reason) == (core.diverged, core.stop_step, core.stop_reason)
    np.testing.assert_allclose(core.q, python.q, rtol=0, atol=1e-10)
    # a fixed count: with a tolerance, an alteration within round-off of it may stop one
    # engine an iteration earlier (the deterministic matrix in test_core_equality checks tol rules)
    np.testing.assert_allclose(core.alteration, python.alteration, rtol=0, atol=1e-10, equal_nan=True)
    np.testing.assert_array_equal(core.iterations, python.iterations)
