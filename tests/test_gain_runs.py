"""The records route of sweeps without a verdict (``GainRuns``): the same rows as the judged route of ``clik_pin.run``.

A layout whose rows hold no ``verdict`` column (the reproduction's) runs each point on a
:class:`clik_pin.simulate.GainRuns` set up once per problem and method setting, and takes the
core's records without building and judging a ``Result``. These tests hold its rows against the
rows the same points give when they are judged (the same layout plus a ``verdict`` column, so
that ``evaluate_point`` takes the plain route through ``clik_pin.run``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import pytest

import clik_pin.simulate
from clik_pin.exceptions import InvalidArgument
from clik_pin.paper.reproduce import budget_points, paper_points
from clik_pin.paper.solvers import fig1_points, log_points
from clik_pin.paper.sweep import COLUMN_TYPES, KEY_COLUMNS, LAYOUT, SweepPoint, evaluate_point
from clik_pin.simulate import GainRuns, run
from clik_pin.spec import ClikSpec
from clik_pin.study.points import SCHEMA, Problem, RowLayout, StudyPoint, build_problem
from clik_pin.study.sweep import Schema

#: The reproduction's layout with a verdict column: its points take the judged route.
JUDGED_LAYOUT = RowLayout(Schema({**COLUMN_TYPES, "verdict": str}, KEY_COLUMNS), sources=LAYOUT.sources,
                          failures=LAYOUT.failures, summaries=LAYOUT.summaries)


@dataclass(frozen=True)
class JudgedPoint(SweepPoint):
    """A reproduction point whose row holds the verdict: evaluated through ``clik_pin.run``."""

    layout: ClassVar[RowLayout] = JUDGED_LAYOUT


#: A study row without the verdict: its points take the records route.
UNJUDGED_STUDY = RowLayout(Schema({k: v for k, v in SCHEMA.column_types.items() if k != "verdict"},
                                  SCHEMA.key_columns))


@dataclass(frozen=True)
class UnjudgedStudyPoint(StudyPoint):
    """A study point whose row holds no verdict."""

    layout: ClassVar[RowLayout] = UNJUDGED_STUDY


def _judged(point: SweepPoint) -> JudgedPoint:
    """The same point, judged."""
    return JudgedPoint(**{field.name: getattr(point, field.name) for field in dataclasses.fields(point)})


def _differences(fast: dict[str, Any], plain: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """The columns (but the wall time and the verdict) whose values or types differ; NaN equals NaN."""
    found = []
    for name, value in fast.items():
        other = plain[name]
        if name in ("seconds", "verdict"):
            continue
        if isinstance(value, float) and isinstance(other, float) and math.isnan(value) and math.isnan(other):
            continue
        if type(value) is not type(other) or value != other:
            found.append((name, value, other))
    return found


def _sample() -> list[SweepPoint]:
    """Points of every grid of ``clik-pin paper`` on both scenarios: each method, solver and rule, stable or not."""
    points: list[SweepPoint] = []
    for scenario in ("paper", "paper-consistent"):
        fig1, fig2 = paper_points(scenario)
        points += fig1[::23] + fig2[::29] + budget_points(scenario)[::9] + fig1_points(scenario)[::31]
        points += log_points(scenario)[::13]
    return points


def test_reproduction_rows_of_the_records_route_equal_the_judged_route() -> None:
    points = _sample()
    assert {point.solver for point in points} >= {"-", "fixed-point", "newton", "quasi-newton"}
    assert {point.method for point in points} == {"ee", "ie", "et", "it", "theta"}
    for point in points:
        fast = evaluate_point(point)
        plain = evaluate_point(_judged(point))
        assert "verdict" not in fast and plain["verdict"]
        assert _differences(fast, plain) == [], point
        fast_no_bound = evaluate_point(point, bound=False)
        assert _differences(fast_no_bound, evaluate_point(_judged(point), bound=False)) == [], point


def test_reproduction_rows_are_not_judged(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("judged")

    monkeypatch.setattr(clik_pin.simulate, "judge", refuse)
    row = evaluate_point(SweepPoint("it", 7.5, scenario="paper-consistent"))
    assert row["steps"] == 30 and not row["diverged"]
    with pytest.raises(AssertionError, match="judged"):  # the judged route does call it
        evaluate_point(JudgedPoint("it", 7.5, scenario="paper-consistent"))


@pytest.mark.parametrize("limits", [False, True, "clamp"])
def test_study_rows_without_a_verdict_equal_the_judged_rows(limits: bool | str) -> None:
    problem = Problem(robot="elbow3r", task="position", offset=(0.05, -0.1, 0.0), steps=40, dt=0.05, limits=limits)
    stops = []
    for method, alpha, solver, rule in (("ee", 4.0, "-", "-"), ("ee", 200.0, "-", "-"),
                                        ("it", 12.0, "newton", "tol:1e-10,cap:50"),
                                        ("ie", 30.0, "fixed-point", "paper"), ("et", 80.0, "-", "-")):
        fast = evaluate_point(UnjudgedStudyPoint(problem, method, alpha, None, solver, rule))
        plain = evaluate_point(StudyPoint(problem, method, alpha, None, solver, rule))
        assert _differences(fast, plain) == [], (method, alpha)
        stops.append(plain["verdict"])
    if limits == "clamp":  # runs that stop at a singular Jacobian: stopped, not diverged
        assert "singular" in stops


def test_gain_runs_records_equal_the_runs_records() -> None:
    point = SweepPoint("ie", 9.0, scenario="paper")
    built = build_problem(point.problem)
    spec = ClikSpec(task=built.task, method="ie", alpha=1.0, iterations="paper", limits=False)
    runs = GainRuns(built.robot, built.task.frame, built.path, built.q0, spec, on_singular="stop")
    for alpha in (0.0, 9.0, 14.5):
        records = runs.records(alpha)
        result = run(built.robot, built.task.frame, built.path, built.q0, spec, alpha=alpha, on_singular="stop",
                     warn=False)
        for name in ("t", "q", "x", "x_desired", "error", "iterations", "alteration", "ratio", "converged",
                     "evaluations", "residual"):
            assert getattr(records, name).tobytes() == getattr(result, name).tobytes(), (alpha, name)
        assert (records.diverged, records.stop_step, records.stop_reason) == (
            result.diverged, result.stop_step, result.stop_reason)


def test_gain_runs_check_each_alpha_as_run_does() -> None:
    built = build_problem(SweepPoint("it", 1.0, scenario="paper").problem)
    spec = ClikSpec(task=built.task, method="it", alpha=1.0, iterations="paper", limits=False)
    runs = GainRuns(built.robot, built.task.frame, built.path, built.q0, spec, on_singular="stop")
    for alpha in (-1.0, math.nan, 1e9):
        with pytest.raises(InvalidArgument) as expected:
            spec.replace(alpha=alpha)
        with pytest.raises(InvalidArgument) as raised:
            runs.records(alpha)
        assert str(raised.value) == str(expected.value)
