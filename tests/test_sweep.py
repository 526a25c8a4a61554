"""Tests of the sweep engine: grids, work sharing, executors, CSV files, interrupt and resume."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import clik_pin
from clik_pin.paper.decomposition import decompose
from clik_pin.paper.sweep import COLUMNS, NOT_USED, SweepPoint, evaluate_point, grid, read_csv, sweep
from clik_pin.study.sweep import alpha_grid
from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.paper import run_scenario

LOG_TOL = 1e-12  # same computation in another process or order: bitwise equal up to printing


def test_alpha_grid_is_inclusive_and_clean() -> None:
    assert alpha_grid(0, 1, 0.1) == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert len(alpha_grid(0, 21, 0.1)) == 211
    with pytest.raises(InvalidArgument, match="step"):
        alpha_grid(0, 1, 0)


def test_grid_expands_theta_and_collapses_explicit_solvers() -> None:
    points = grid(["ee", "it", "theta"], [1.0, 2.0], thetas=[0.35, 0.65], iterations=["paper", "5"])
    ee = [point for point in points if point.method == "ee"]
    assert len(ee) == 2 and all(point.solver == NOT_USED and point.iterations == NOT_USED for point in ee)
    assert len([point for point in points if point.method == "it"]) == 4
    assert {point.label for point in points if point.method == "theta"} == {"theta=0.35", "theta=0.65"}
    with pytest.raises(InvalidArgument, match="thetas"):
        grid(["theta"], [1.0])
    with pytest.raises(UnknownName, match="scenario"):
        grid(["ee"], [1.0], scenarios=["nope"])


def test_row_matches_a_direct_run() -> None:
    row = evaluate_point(SweepPoint("it", 5.0, scenario="paper-consistent"))
    result = run_scenario("paper-consistent", method="it", alpha=5.0)
    maxima = decompose(result).maxima
    assert set(COLUMNS) <= set(row)
    assert row["log10_reg"] == pytest.approx(math.log10(maxima[0]), abs=LOG_TOL)
    assert row["log10_sin1"] == pytest.approx(math.log10(maxima[1]), abs=LOG_TOL)
    assert row["max_iterations"] == math.floor(5 * (1 + 5.0))  # eq. (52)
    assert row["evaluations"] == int(np.sum(result.evaluations))


def test_theta_half_is_run_once_and_equals_it() -> None:
    calls: list[SweepPoint] = []

    def counting(point: SweepPoint) -> dict:
        calls.append(point)
        return evaluate_point(point, bound=False)

    rows = sweep(grid(["it", "theta"], [3.0], thetas=[0.5]), executor=None, evaluate=counting)
    assert len(calls) == 1 and len(rows) == 2
    assert [row["label"] for row in rows] == ["it", "theta=0.5"]
    assert rows[0]["log10_sin1"] == rows[1]["log10_sin1"]


def test_executors_give_the_same_rows(tmp_path: Path) -> None:
    points = grid(["ee", "et", "ie"], [0.5, 2.0], scenarios=["paper"])
    serial = sweep(points, executor=None)
    with ThreadPoolExecutor(2) as pool:
        threaded = sweep(points, executor=pool, chunk_size=1)
    processes = sweep(points, workers=2, chunk_size=1, csv_path=tmp_path / "p.csv")
    for other in (threaded, processes):
        assert [row["label"] for row in other] == [row["label"] for row in serial]
        for a, b in zip(serial, other, strict=True):
            assert a["log10_reg"] == pytest.approx(b["log10_reg"], abs=LOG_TOL)
    assert len(read_csv(tmp_path / "p.csv")) == len(points)


def test_csv_round_trip_keeps_types(tmp_path: Path) -> None:
    target = tmp_path / "s.csv"
    rows = sweep(grid(["ee", "it"], [1.0]), csv_path=target, executor=None)
    back = read_csv(target)
    header = target.read_text().splitlines()[0].split(",")
    assert header[: len(COLUMNS)] == list(COLUMNS)
    for key in (
        "method",
        "theta",
        "alpha",
        "log10_reg",
        "log10_sin1",
        "log10_sin2",
        "diverged",
        "onset" if False else "steps",
    ):
        assert key in back[0]
    assert back[0]["theta"] is None and back[0]["implicit"] is False and back[0]["log10_sin2"] == -math.inf
    assert back[1]["max_iterations"] == rows[1]["max_iterations"] == 10
    assert back[1]["log10_reg"] == rows[1]["log10_reg"]


def test_interrupt_keeps_finished_rows_and_resume_skips_them(tmp_path: Path) -> None:
    target = tmp_path / "r.csv"
    points = grid(["ee"], [0.0, 1.0, 2.0, 3.0])
    done: list[float] = []

    def interrupting(point: SweepPoint) -> dict:
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(point.alpha)
        return evaluate_point(point, bound=False)

    with pytest.raises(KeyboardInterrupt):
        sweep(points, csv_path=target, executor=None, evaluate=interrupting, chunk_size=1)
    kept = read_csv(target)
    assert len(kept) == 2
    rerun: list[float] = []

    def recording(point: SweepPoint) -> dict:
        rerun.append(point.alpha)
        return evaluate_point(point, bound=False)

    rows = sweep(points, csv_path=target, executor=None, evaluate=recording, resume=True)
    assert sorted(rerun) == sorted(set(alpha for alpha in (0.0, 1.0, 2.0, 3.0)) - {row["alpha"] for row in kept})
    assert [row["alpha"] for row in rows] == [0.0, 1.0, 2.0, 3.0]
    assert [row["alpha"] for row in read_csv(target)] == [0.0, 1.0, 2.0, 3.0]
    assert not list(tmp_path.glob(".*.tmp"))


def test_bad_arguments() -> None:
    with pytest.raises(InvalidArgument, match="executor"):
        sweep([], executor="threads")
    with pytest.raises(InvalidArgument, match="workers"):
        sweep([], workers=0)
    with pytest.raises(UnknownName, match="inverse"):
        grid(["ee"], [1.0], inverse="nope")


def test_sweep_builds_inverses_through_the_one_factory() -> None:
    """An inverse that needs more than a name is refused with the package's error, not a TypeError."""
    with pytest.raises(UnknownName, match="task-priority needs an objective"):
        grid(["ee"], [1.0], inverse="task-priority")
    with pytest.raises(UnknownName, match="task-priority needs an objective"):
        evaluate_point(SweepPoint("ee", 1.0, inverse="task-priority"))
    row = evaluate_point(SweepPoint("ee", 1.0, inverse="singularity-robust"), bound=False)
    assert row["inverse"] == "singularity-robust"


@pytest.mark.parametrize("rows", [1, 2, 17, 31])
def test_decomposition_columns_with_the_path_basis_built_once_equal_decompose(rows: int) -> None:
    """The basis of the whole path, cut to a run's K+1 rows, is the basis of those rows (stopped runs too)."""
    import types

    from clik_pin.paper.decomposition import decompose_errors
    from clik_pin.paper.sweep import decomposition_columns
    from clik_pin.study.points import build_problem

    for point in (SweepPoint("ie", 30.0, scenario="paper"), SweepPoint("it", 5.0, first_singular=(0.0, 1.0, 1.0))):
        path = build_problem(point.problem).path
        error = run_scenario(point.scenario, method=point.method, alpha=point.alpha, warn=False).error[:rows]
        cached = decomposition_columns(point, types.SimpleNamespace(error=error), build_problem(point.problem))
        fresh = decompose_errors(error, path.dx_d[:rows], point.first_singular).as_dict()
        assert cached == fresh  # bit for bit (−inf for a component that is identically zero)


def test_grid_checks_the_first_singular_reference() -> None:
    with pytest.raises(InvalidArgument, match="non-zero"):
        grid(["ee"], [1.0], first_singular=(0.0, 0.0, 0.0))
    point = grid(["ee"], [1.0], first_singular=[0, 1, 0])[0]
    assert point.first_singular == (0.0, 1.0, 0.0) and point.key == SweepPoint("ee", 1.0, solver="-",
                                                                                iterations="-").key


def test_point_keys_are_computed_once_and_do_not_change_equality_or_pickles() -> None:
    import pickle

    from clik_pin.study.points import Problem, StudyPoint

    problem = Problem(offset=(0.1, 0.0, 0.0))
    study = StudyPoint(problem, "it", 2.0)
    paper = SweepPoint("it", 2.0, scenario="paper-consistent")
    for point in (problem, study, paper):
        assert point.key is point.key  # cached: the sweep engine asks for it many times per point
    assert StudyPoint(Problem(offset=(0.1, 0.0, 0.0)), "it", 2.0) == study  # a fresh one, key not yet computed
    assert hash(SweepPoint("it", 2.0, scenario="paper-consistent")) == hash(paper)
    for point in (study, paper):
        copy = pickle.loads(pickle.dumps(point))
        assert copy == point and copy.key == point.key


def test_csv_cells_of_every_value_type() -> None:
    from clik_pin.study.sweep import Schema, csv_text

    schema = Schema({"name": str, "x": float, "n": int, "flag": bool}, ("name",))
    rows = [
        {"name": "a", "x": 0.1, "n": 3, "flag": True},
        {"name": "b", "x": np.float64(1e-17), "n": np.int64(-2), "flag": np.bool_(False), "extra": None},
        {"name": "c", "x": math.nan, "n": None, "flag": None, "later": math.inf, "extra": np.float32(0.5)},
        {"name": np.str_("d"), "x": -math.inf, "n": 0, "flag": False},
    ]
    assert csv_text(rows, schema).splitlines() == [
        "name,x,n,flag,extra,later",
        "a,0.1,3,true,,",
        "b,1e-17,-2,false,,",
        "c,nan,,,0.5,inf",
        "d,-inf,0,false,,",
    ]


def test_reproduction_sweeps_send_the_engines_default_chunks() -> None:
    from clik_pin.study.sweep import AUTO_CHUNKS

    class Counting(ThreadPoolExecutor):
        submitted = 0

        def submit(self, *args, **kwargs):  # type: ignore[no-untyped-def, override]
            Counting.submitted += 1
            return super().submit(*args, **kwargs)

    points = grid(["ee", "it"], alpha_grid(0, 20, 0.1))  # 402 runs: 101 tasks of 4 before
    with Counting(max_workers=2) as pool:
        rows = sweep(points, executor=pool, evaluate=lambda point: {"alpha": point.alpha})
    assert len(rows) == len(points) and Counting.submitted <= AUTO_CHUNKS
