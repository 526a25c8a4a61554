"""ClikSpec: one frozen description of a CLIK solver, checked once, taken by run and ClikController."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import clik_pin
from clik_pin import ClikSpec
from clik_pin.paths import straight_line
from clik_pin.tasks import make_task

ELBOW_Q0 = np.array([0.0, 0.3, 1.5])


@pytest.fixture(scope="module")
def elbow():
    return clik_pin.load_robot("elbow3r")


def line(elbow, n: int = 30):
    x0 = make_task("position", elbow.model, "ee").value(elbow.model.createData(), ELBOW_Q0)
    return straight_line(x0, [0.05, 0.0, -0.05], n, 0.05)


def test_a_spec_runs_as_its_fields_given_as_keywords(elbow):
    spec = ClikSpec(method="ie", alpha=12.0, solver="newton", limits=False)
    from_spec = clik_pin.run(elbow, "ee", line(elbow), ELBOW_Q0, spec)
    from_keywords = clik_pin.run(elbow, "ee", line(elbow), ELBOW_Q0, method="ie", alpha=12.0, solver="newton",
                                 limits=False)
    np.testing.assert_array_equal(from_spec.q, from_keywords.q)
    assert from_spec.params == from_keywords.params
    assert from_spec.params["method"] == "ie" and from_spec.params["alpha"] == 12.0
    assert from_spec.params["solver"] == "newton"


def test_keywords_override_the_spec(elbow):
    spec = ClikSpec(method="it", alpha=3.0, limits=False)
    result = clik_pin.run(elbow, "ee", line(elbow), ELBOW_Q0, spec, alpha=7.0)
    assert result.params["alpha"] == 7.0 and result.params["method"] == "it"
    assert spec.alpha == 3.0  # the spec itself is unchanged


def test_a_spec_is_frozen_and_replace_makes_a_checked_copy():
    spec = ClikSpec(alpha=5.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.alpha = 6.0  # type: ignore[misc]
    assert spec.replace(alpha=6.0).alpha == 6.0
    with pytest.raises(clik_pin.InvalidArgument, match=r"alpha must be >= 0"):
        spec.replace(alpha=-1.0)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"method": "rk4"}, r"unknown method 'rk4'; valid methods: ee, et, ie, it, theta"),
        ({"method": "theta", "theta": 1.5}, r"theta must lie in \[0, 1\], got 1.5"),
        ({"alpha": float("nan")}, r"alpha"),
        ({"solver": "gauss-seidel"}, r"gauss-seidel"),
        ({"iterations": "tol:abc"}, r"cannot read iteration rule 'tol:abc'"),
        ({"limits": "maybe"}, r"limits must be one of \('saturate', 'clamp', 'off'\)"),
        ({"velocity_limits": "fast"}, r"velocity_limits must be 'model', 'off', None"),
        ({"tolerance": "tight"}, r"tolerance"),
        ({"task": "wrench"}, r"unknown task 'wrench'; valid tasks: orientation, planar-pose"),
        ({"inverse": "damped"}, r"inverse must be a GeneralizedInverse"),
        ({"free_base": "yes"}, r"free_base must be True or False"),
    ],
)
def test_a_spec_names_what_is_wrong_when_it_is_made(fields, message):
    with pytest.raises(clik_pin.ClikError, match=message):
        ClikSpec(**fields)


def test_an_unknown_keyword_is_named_with_the_fields_a_spec_has(elbow):
    with pytest.raises(clik_pin.InvalidArgument, match=r"unknown option alpah; a ClikSpec has task, method"):
        clik_pin.run(elbow, "ee", line(elbow), ELBOW_Q0, alpah=5.0)
    with pytest.raises(clik_pin.InvalidArgument, match=r"unknown options backend, speed"):
        clik_pin.ClikController(elbow.model, "ee", backend="core", speed=1.0)
    with pytest.raises(clik_pin.InvalidArgument, match=r"spec must be a ClikSpec, got dict"):
        clik_pin.run(elbow, "ee", line(elbow), ELBOW_Q0, {"alpha": 5.0})


def test_a_controller_takes_the_same_spec_and_reproduces_the_run(elbow):
    spec = ClikSpec(method="it", alpha=8.0, task="position", limits=False)
    path = line(elbow)
    result = clik_pin.run(elbow, "ee", path, ELBOW_Q0, spec)
    controller = clik_pin.ClikController(elbow.model, "ee", path=path, spec=spec)
    assert controller.spec is spec
    q = ELBOW_Q0
    for _ in range(path.n_steps):
        q = controller.step(q)
    np.testing.assert_allclose(q, result.q[-1], rtol=0, atol=1e-12)


def test_a_spec_describes_itself_as_json():
    spec = ClikSpec(method="theta", theta=0.25, inverse=clik_pin.DampedLeastSquares(0.05),
                    velocity_limits=np.ones(3), tolerance=(1e-4, 1e-3))
    described = json.loads(json.dumps(spec.describe()))
    assert described["method"] == "theta" and described["theta"] == 0.25
    assert described["inverse"] == {"inverse": "damped", "damping": 0.05}
    assert described["velocity_limits"] == [1.0, 1.0, 1.0]
    assert set(described) == set(ClikSpec.field_names())
