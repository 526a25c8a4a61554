"""The benchmark script runs end to end in its quick mode and writes the documented report (no timings asserted)."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import pytest

from clik_pin.integrators import SOLVERS
from clik_pin.tasks import TASKS

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("clik_pin_bench_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)


@pytest.fixture(scope="module")
def report(bench, tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("bench")
    assert bench.main(["--quick", "--out", str(out)]) == 0
    return json.loads((out / "bench.json").read_text()), (out / "bench.md").read_text()


def is_time(value: object) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0.0


def test_report_has_documented_sections(bench, report) -> None:
    data, _ = report
    assert tuple(data) == bench.REPORT_KEYS
    assert data["settings"]["quick"] is True
    for key in ("cpu", "cores", "python", "numpy", "pinocchio", "clik_pin", "pink"):
        assert key in data["machine"]


def test_step_table_covers_robots_tasks_methods_and_solvers(report) -> None:
    data, _ = report
    robots = {"elbow3r": 3, "panda": 9}  # nv
    expected = {(robot, task) for robot, nv in robots.items() for task in ("position", "pose")
                if task in TASKS and TASKS[task].dim <= nv}
    assert {(s["robot"], s["task"]) for s in data["steps"]} == expected
    for step in data["steps"]:
        methods = step["methods"]
        assert is_time(methods["ee"]["step_us"]) and is_time(methods["et"]["step_us"])
        for name in ("ie", "it", "theta"):
            for solver in SOLVERS:
                row = methods[f"{name}/{solver}"]
                assert {"per_iteration_us", "per_evaluation_us", "evaluations_per_iteration", "iterations"} <= set(row)
                assert row["evaluations_per_iteration"] > 0.0
                if solver == "fixed-point":  # Algorithm 1: one kinematics pass per iteration, all M done
                    assert row["evaluations_per_iteration"] == 1.0 and row["per_iteration_kind"] == "marginal"
        assert set(step["ratios"]) == {"ee/floor", "ee/hand_written", "pink/ee", "it_iteration/ee"}
        if step["task"] == "position":
            floor = step["references"]["floor"]
            assert {"computeFrameJacobian", "oMf[frame].translation", "integrate", "sum"} <= set(floor)
            assert floor["sum"] == pytest.approx(sum(v for k, v in floor.items() if k != "sum"))
            assert is_time(step["references"]["hand_written_us"])
            assert is_time(step["references"]["hand_written_tutorial_us"])
            assert step["references"]["pink_us"] is None or is_time(step["references"]["pink_us"])


def test_hand_written_reference_tracks_like_clik_pin(bench) -> None:
    # the reference step must compute the same CLIK step as clik_pin (up to its tiny damping)
    import numpy as np

    problem = bench.panda_problem()
    alpha = 5.0
    reference = bench.hand_written_step(problem, alpha)()
    ours = bench.make_integrator(problem, "position", "ee", alpha).step(problem.q0.copy(), 0).q
    np.testing.assert_allclose(reference, ours, atol=1e-9)


def test_implicit_sweep_memory_and_targets(report) -> None:
    data, _ = report
    rules = {(r["alpha"], r["solver"], r["rule"].split(",")[0]) for r in data["implicit"]}
    for alpha in (5.0, 18.0):
        assert (alpha, "fixed-point", "paper") in rules and (alpha, "fixed-point", "tol:1e-10") in rules
        assert {name for a, name, _ in rules if a == alpha} == set(SOLVERS)
    paper_rows = [r for r in data["implicit"] if r["rule"] == "paper"]
    assert all(r["budget_M"] == math.floor(5 * (1 + r["alpha"])) for r in paper_rows)
    for key in ("base", "double_n", "double_grid"):
        assert data["sweep"][key]["runs"] > 0
    assert data["sweep"]["double_n"]["n_steps"] == 2 * data["sweep"]["base"]["n_steps"]
    assert data["sweep"]["double_grid"]["runs"] == 2 * data["sweep"]["base"]["runs"]
    assert "available" in data["paper"] and data["paper"]["proxy"]["runs"] > 0
    memory = data["memory"]
    assert "error" not in memory, memory.get("error")
    assert memory["result_bytes"] > 0 and memory["traced_peak_bytes"] > 0
    assert all({"target", "value", "limit", "met"} <= set(t) for t in data["targets"])


def test_markdown_has_the_tables(report) -> None:
    data, text = report
    for heading in ("## µs per CLIK step", "## The implicit methods' price", "## Sweep growth",
                    "## `clik-pin paper`", "## Memory of a long run", "## Targets (issues 8 and 12)"):
        assert heading in text
    if data["core"]["available"]:
        assert "## The compiled core (issue 12)" in text
    assert "| panda (nv=9) | position |" in text


def test_core_section_times_the_public_api_next_to_its_floors(report) -> None:
    core = report[0]["core"]
    if not core["available"]:
        pytest.skip(core["note"])
    for key in ("run_core", "run_python", "plain_python_loop", "bare_cpp_loop"):
        assert is_time(core["run_us_per_step"][key])
    for key in ("controller_core", "controller_python", "plain_python_pose"):
        assert is_time(core["controller_us"][key])
    assert set(core["ratios"]) >= {"run_core/plain_python", "run_core/bare_cpp", "controller_core/plain_python_pose",
                                   "it_iteration_core/ee_core"}
