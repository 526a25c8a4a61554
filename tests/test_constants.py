"""The constants the compiled core and the Python reference both define are equal (issue 19).

Each C++ constant is read from its header's source (``src/clik_core/*.hpp``, as written, not
from the compiled core) and compared with its Python twin, so changing one side alone fails
here. A ``constexpr`` the table does not name fails too: a new constant of the core has to say
where its twin is, or that it has none (:data:`CORE_ONLY`).
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

CORE = Path(__file__).resolve().parents[1] / "src" / "clik_core"

#: (header, C++ name, Python module, Python name): each pair defined once in its language.
TWINS = [
    ("solvers.hpp", "ROUND_OFF_ALTERATION", "clik_pin.reference.integrator", "ROUND_OFF_ALTERATION"),
    ("solvers.hpp", "CONVERGED_ALTERATION", "clik_pin.integrators.iteration", "CONVERGED_ALTERATION"),
    ("implicit_solvers.hpp", "DEFAULT_NEWTON_TOL", "clik_pin.integrators.newton", "DEFAULT_TOL"),
    ("implicit_solvers.hpp", "DEFAULT_NEWTON_CAP", "clik_pin.integrators.newton", "DEFAULT_NEWTON_CAP"),
    ("solvers.hpp", "MAX_HALVINGS", "clik_pin.reference.integrator", "MAX_HALVINGS"),
    ("saturation.hpp", "BOX_SLACK", "clik_pin.reference.sns", "BOX_SLACK"),
    ("saturated.hpp", "CLIP_TOLERANCE", "clik_pin.reference.saturated", "CLIP_TOLERANCE"),
    ("inverse.hpp", "SINGULARITY_THRESHOLD", "clik_pin.inverse", "SINGULARITY_THRESHOLD"),
    ("inverse.hpp", "REFINE_BELOW", "clik_pin.reference.inverse", "REFINE_BELOW"),
    ("inverse.hpp", "MAX_TASK_ROWS", "clik_pin.reference.inverse", "MAX_TASK_ROWS"),
    ("inverse.hpp", "REFINE_RCOND", "clik_pin.reference.inverse", "REFINE_RCOND"),
    ("inverse.hpp", "PROJECTOR_RANK_TOLERANCE", "clik_pin.reference.inverse", "PROJECTOR_RANK_TOLERANCE"),
    # below it the recorded σ_min/σ_max is exact; the verdict's largest threshold on it
    ("solver.hpp", "EXACT_MEASURE_BELOW", "clik_pin.status", "STRETCHED"),
]
#: (header, struct member with its default, Python module, Python name): defaults of the core's
#: configuration structs that mirror a Python constant.
MEMBER_TWINS = [
    ("simulate.hpp", "max_error", "clik_pin.stops", "MAX_ERROR"),
    ("simulate.hpp", "max_configuration", "clik_pin.stops", "MAX_CONFIGURATION"),
    ("implicit_solvers.hpp", "cap", "clik_pin.integrators.iteration", "DEFAULT_CAP"),
    ("config.hpp", "rotation_tolerance", "clik_pin.poses", "ROTATION_TOLERANCE"),
]
#: constexprs of the core with no Python twin, and why.
CORE_ONLY = {
    "GRAM_MEASURE_FLOOR": "the core's σ_min/σ_max via J·Jᵀ above it; status.py always takes numpy's SVD",
    "BOUND_ROUND_OFF": "the recorded measure's bound stands for it only this far above EXACT_MEASURE_BELOW",
    "EPS": "std::numeric_limits<double>::epsilon(), checked against reference.inverse._EPS below",
    "NaN": "quiet NaN",
    "inf": "infinity",
}

_NUMBER = r"([-+]?[0-9][0-9.]*(?:e[-+]?[0-9]+)?)"


def _constexprs(header: str) -> dict[str, str]:
    """Name → literal of each ``constexpr`` in ``header``; a name defined twice fails."""
    found: dict[str, str] = {}
    source = (CORE / header).read_text()
    for name, value in re.findall(r"constexpr\s+(?:double|int|long)\s+(\w+)\s*=\s*([^;]+);", source):
        assert name not in found, f"{name} is defined twice in {header}"
        found[name] = value.strip()
    return found


def _member_defaults(header: str, member: str) -> list[str]:
    return re.findall(rf"(?:double|int|long)\s+{member}\s*=\s*{_NUMBER};", (CORE / header).read_text())


def _python(module: str, name: str) -> float:
    value = getattr(importlib.import_module(module), name)
    assert isinstance(value, (int, float)) and not isinstance(value, bool), f"{module}.{name} is not a number"
    return value


@pytest.mark.parametrize(("header", "name", "module", "python_name"), TWINS,
                         ids=[f"{t[0]}:{t[1]}-{t[3]}" for t in TWINS])
def test_each_core_constant_equals_its_python_twin(header, name, module, python_name):
    literal = _constexprs(header)[name]
    assert re.fullmatch(_NUMBER, literal), f"{header}: {name} = {literal} is not a plain number"
    value = _python(module, python_name)
    assert float(literal) == value, f"{header}: {name} = {literal}, but {module}.{python_name} = {value!r}"
    assert isinstance(value, int) == ("." not in literal and "e" not in literal.lower())  # int stays int


@pytest.mark.parametrize(("header", "member", "module", "python_name"), MEMBER_TWINS,
                         ids=[f"{t[0]}:{t[1]}-{t[3]}" for t in MEMBER_TWINS])
def test_each_core_default_equals_its_python_twin(header, member, module, python_name):
    (literal,) = _member_defaults(header, member)
    value = _python(module, python_name)
    assert float(literal) == value, f"{header}: {member} = {literal}, but {module}.{python_name} = {value!r}"


def test_every_core_constant_has_a_twin_or_says_why_not():
    named = {name for _, name, _, _ in TWINS}
    every = {name for unit in sorted([*CORE.glob("*.hpp"), *CORE.glob("*.cpp")]) for name in _constexprs(unit.name)}
    assert every - named - set(CORE_ONLY) == set()
    assert named <= every  # the table names constants that exist


def test_the_verdict_reads_the_recorded_singular_measure_only_where_it_is_exact():
    """status.assess compares σ_min/σ_max against NEAR_SINGULAR and STRETCHED only, and prints it
    only below them; the core records the value exactly below EXACT_MEASURE_BELOW, and above it a
    lower bound at least that large, so each of those comparisons comes out as with the value."""
    import clik_pin.status as status

    below = float(_constexprs("solver.hpp")["EXACT_MEASURE_BELOW"])
    assert max(status.NEAR_SINGULAR, status.STRETCHED) <= below
    source = inspect.getsource(status)
    assert set(re.findall(r"measures(?:\[[^]]*\])? < (\w+)", source)) <= {"NEAR_SINGULAR", "STRETCHED"}


def test_the_machine_epsilon_and_allclose_tolerances_are_numpys():
    import clik_pin.reference.inverse

    assert _constexprs("inverse.hpp")["EPS"] == "std::numeric_limits<double>::epsilon()"
    assert clik_pin.reference.inverse._EPS == float(np.finfo(float).eps)
    # the pose task's value_from_matrix checks a 4×4's last row as numpy.allclose, which
    # poses.pose_array calls
    tasks = (CORE / "tasks.cpp").read_text()
    (atol, rtol) = re.findall(r"<= ([0-9.e-]+) \+ ([0-9.e-]+) \* std::abs\(last_row\[c\]\)", tasks)[0]
    defaults = inspect.signature(np.allclose).parameters
    assert (float(atol), float(rtol)) == (defaults["atol"].default, defaults["rtol"].default)
    assert "np.allclose(array[3], [0.0, 0.0, 0.0, 1.0])" in inspect.getsource(importlib.import_module("clik_pin.poses"))
