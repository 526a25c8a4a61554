"""Benchmarks of clik_pin's per-step cost, its implicit methods' price and the reproduction's wall time.

Everything is measured in one process, on the same robot, task and path, with a warm-up and
the median of many repetitions, next to the references of issue 8:

- the raw Pinocchio calls a CLIK step needs (their sum is the floor of any Python-level step);
- a minimal hand-written Pinocchio CLIK step (FK + frame Jacobian in one call,
  ``np.linalg.solve`` on JJᵀ + λ²I, ``pin.integrate``);
- pink's step (``solve_ik`` + ``integrate_inplace``) when pink is installed (``bench`` extra).

It writes ``bench.json`` and ``bench.md`` into ``--out``. ``--quick`` uses tiny repetition
counts (for the test suite: the script must not rot; its figures mean nothing then).

Usage::

    PYTHONPATH=. python scripts/bench.py --out bench-results
    PYTHONPATH=. python scripts/bench.py --quick --out /tmp/bench-quick
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

import clik_pin
from clik_pin.integrators import SOLVERS, IterationRule, PinocchioSpace, get_method, make_solver
from clik_pin.reference.integrator import Integrator
from clik_pin.reference.law import ClikLaw
from clik_pin.paper import run_scenario
from clik_pin.paper.constants import PAPER_DISPLACEMENT, PAPER_DT, PAPER_N, PAPER_Q0, PAPER_START
from clik_pin.paths import DesiredPath, straight_line
from clik_pin.robot import load_robot
from clik_pin.simulate import run_batch
from clik_pin.tasks import TASKS, make_task

#: Keys of the JSON report (documented in docs/bench.md; checked by tests/test_bench.py).
REPORT_KEYS = ("machine", "settings", "steps", "implicit", "sweep", "engine", "paper", "memory", "core", "targets")
#: Damping λ of the hand-written reference step (JJᵀ + λ²I).
HAND_DAMPING = 1e-6  # [m]
#: ϑ of the weighted-average method in the step table.
THETA = 0.75
#: Gains of the implicit-price table, as in issue 8.
IMPLICIT_ALPHAS = (5.0, 18.0)
#: Tolerance of "Algorithm 1 with a tolerance".
IMPLICIT_TOL = "tol:1e-10,cap:1000"
IMPLICIT_TOL_QUICK = "tol:1e-10,cap:40"
#: Fixed iteration counts whose time difference gives the marginal cost of one implicit iteration.
ITERATIONS_LOW, ITERATIONS_HIGH = 2, 12


@dataclass(frozen=True)
class Effort:
    """Repetition counts: each timing is the median over ``repeats`` blocks of ``inner`` calls."""

    inner: int
    repeats: int
    warmup: int
    memory_steps: int
    sweep_alphas: int
    sweep_n: int
    sweep_repeats: int = 1


FULL = Effort(inner=200, repeats=25, warmup=200, memory_steps=100_000, sweep_alphas=8, sweep_n=PAPER_N, sweep_repeats=5)
QUICK = Effort(inner=3, repeats=3, warmup=2, memory_steps=500, sweep_alphas=2, sweep_n=6)


# ----------------------------------------------------------------------------- timing


def time_calls(calls: dict[str, Callable[[], object]], effort: Effort) -> dict[str, float]:
    """Median wall time of one call of each function [µs].

    The functions are timed interleaved: each repetition runs one block of ``effort.inner``
    calls of every function in turn, so a load change on the shared machine hits all of them
    alike and their ratios stay meaningful. The median is over ``effort.repeats`` blocks.
    """
    for fn in calls.values():
        for _ in range(effort.warmup):
            fn()
    samples: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(effort.repeats):
        for name, fn in calls.items():
            start = time.perf_counter()
            for _ in range(effort.inner):
                fn()
            samples[name].append((time.perf_counter() - start) / effort.inner)
    return {name: statistics.median(values) * 1e6 for name, values in samples.items()}


def time_call(fn: Callable[[], object], effort: Effort) -> float:
    """Median wall time of one ``fn()`` call [µs] (see :func:`time_calls`)."""
    return time_calls({"fn": fn}, effort)["fn"]


def ratio(a: float | None, b: float | None) -> float | None:
    """The ratio a / b, or ``None`` when either is missing."""
    if a is None or b is None or b == 0.0:
        return None
    return a / b


# ----------------------------------------------------------------------------- problems


@dataclass
class Problem:
    """One robot, task frame, start configuration and desired path."""

    robot: str
    model: pin.Model
    frame: str
    q0: np.ndarray
    path: DesiredPath


def elbow_problem(n_steps: int = PAPER_N) -> Problem:
    """The paper's arm and line (scenario ``paper-consistent``) in ``n_steps`` steps."""
    robot = load_robot("elbow3r")
    dt = PAPER_DT * PAPER_N / n_steps
    path = straight_line(PAPER_START, PAPER_DISPLACEMENT, n_steps, dt, velocity_per_step=False)
    return Problem("elbow3r", robot.model, "ee", np.array(PAPER_Q0), path)


#: A configuration of panda inside its joint limits (arm joints, then the two fingers).
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02, 0.02)


def panda_problem() -> Problem:
    """Panda (example-robot-data) moving its hand 10 cm along a diagonal in 1 s."""
    robot = load_robot("panda")
    model = robot.model
    frame = "panda_hand" if model.existFrame("panda_hand") else model.frames[model.nframes - 1].name
    q0 = np.array(PANDA_Q0) if model.nq == len(PANDA_Q0) else pin.neutral(model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    start = data.oMf[model.getFrameId(frame)].translation.copy()
    path = straight_line(start, (0.1, 0.05, -0.05), 100, 0.01, velocity_per_step=False)
    return Problem("panda", model, frame, q0, path)


def make_integrator(problem: Problem, task: str, method: str, alpha: float, solver: str = "fixed-point",
                    iterations: str | int = "paper") -> Integrator:
    """A clik_pin integrator for ``problem`` (the objects ``clik_pin.run`` builds)."""
    task_obj = make_task(task, problem.model, problem.frame)
    method_obj = get_method(method, THETA if method == "theta" else None)
    law = ClikLaw(task_obj, path_for(task_obj, problem), alpha)
    return Integrator(method_obj, law, PinocchioSpace(problem.model), problem.path.dt,
                      solver=make_solver(solver, iterations))


def path_for(task, problem: Problem) -> DesiredPath:  # noqa: ANN001 - a clik_pin Task
    """The problem's path for a position task; for other tasks, hold the start value of the task."""
    if task.kind == "position":
        return problem.path
    data = problem.model.createData()
    x0 = task.value(data, problem.q0)
    n = problem.path.n_steps
    return DesiredPath(np.tile(x0, (n + 1, 1)), np.zeros((n + 1, task.dim)), problem.path.dt)


# ----------------------------------------------------------------------------- references


def floor_calls(problem: Problem) -> dict[str, Callable[[], object]]:
    """The raw Pinocchio calls of a position step (their summed time is the floor)."""
    model, data = problem.model, problem.model.createData()
    fid = model.getFrameId(problem.frame)
    q, v = problem.q0.copy(), np.full(model.nv, 1e-3)
    rf = pin.LOCAL_WORLD_ALIGNED
    return {
        "computeFrameJacobian": lambda: pin.computeFrameJacobian(model, data, q, fid, rf),
        "oMf[frame].translation": lambda: data.oMf[fid].translation,
        "integrate": lambda: pin.integrate(model, q, v),
    }


def hand_written_step(problem: Problem, alpha: float) -> Callable[[], object]:
    """A minimal hand-written CLIK position step on Pinocchio (the issue's reference)."""
    model, data = problem.model, problem.model.createData()
    fid = model.getFrameId(problem.frame)
    q = problem.q0.copy()
    x_d, dx_d, dt = problem.path.x_d[0], problem.path.dx_d[0], problem.path.dt
    damping = HAND_DAMPING**2 * np.eye(3)

    def step() -> np.ndarray:
        jacobian = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        t = dx_d + alpha * (x_d - data.oMf[fid].translation)
        dq = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping, t)
        return pin.integrate(model, q, dt * dq)

    return step


def tutorial_step(problem: Problem, alpha: float) -> Callable[[], object]:
    """The same step written the common tutorial way: FK, frame placements and Jacobian as three calls."""
    model, data = problem.model, problem.model.createData()
    fid = model.getFrameId(problem.frame)
    q = problem.q0.copy()
    x_d, dx_d, dt = problem.path.x_d[0], problem.path.dx_d[0], problem.path.dt
    damping = HAND_DAMPING**2 * np.eye(3)

    def step() -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        jacobian = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        t = dx_d + alpha * (x_d - data.oMf[fid].translation)
        dq = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping, t)
        return pin.integrate(model, q, dt * dq)

    return step


def pink_step(problem: Problem) -> tuple[Callable[[], object] | None, str]:
    """The pink position step (``solve_ik`` + ``integrate_inplace``), or ``None`` and why not."""
    try:
        import pink
        from pink.tasks import FrameTask
    except ImportError as error:
        return None, f"pink not installed ({error}); pip install 'clik-pin[bench]'"
    try:
        import qpsolvers

        solver = "daqp" if "daqp" in qpsolvers.available_solvers else qpsolvers.available_solvers[0]
        model = problem.model
        configuration = pink.Configuration(model, model.createData(), problem.q0.copy())
        task = FrameTask(problem.frame, position_cost=1.0, orientation_cost=0.0)
        target = configuration.get_transform_frame_to_world(problem.frame).copy()
        target.translation = problem.path.x_d[1]
        task.set_target(target)
        dt = problem.path.dt
        start = problem.q0.copy()

        def step() -> object:
            configuration.update(start)  # same state every call, as for clik_pin's step
            velocity = pink.solve_ik(configuration, [task], dt, solver=solver, safety_break=False)
            configuration.integrate_inplace(velocity, dt)
            return velocity

        step()
        return step, f"pink {getattr(pink, '__version__', '?')} with {solver}"
    except Exception as error:  # noqa: BLE001 - any pink failure only drops this reference
        return None, f"pink failed on {problem.robot}: {type(error).__name__}: {error}"


# ----------------------------------------------------------------------------- steps


def step_table(problem: Problem, task: str, effort: Effort, alpha: float) -> dict[str, object]:
    """µs per step of every method (per iteration for implicit ones) and the references, timed interleaved."""
    q, k = problem.q0.copy(), 0
    calls: dict[str, Callable[[], object]] = {}
    for name in ("ee", "et"):
        integrator = make_integrator(problem, task, name, alpha)
        calls[name] = lambda it=integrator: it.step(q, k)
    records = {}
    for name in ("ie", "it", "theta"):
        for solver in SOLVERS:
            for count in (ITERATIONS_LOW, ITERATIONS_HIGH):
                integrator = make_integrator(problem, task, name, alpha, solver, count)
                records[name, solver, count] = integrator.step(q, k)
                calls[f"{name}/{solver}/M{count}"] = lambda it=integrator: it.step(q, k)
    pink_note = None
    if task == "position":
        for call, fn in floor_calls(problem).items():
            calls[f"floor:{call}"] = fn
        calls["hand_written"] = hand_written_step(problem, alpha)
        calls["hand_written_tutorial"] = tutorial_step(problem, alpha)
        fn, pink_note = pink_step(problem)
        if fn is not None:
            calls["pink"] = fn
    timings = time_calls(calls, effort)

    methods: dict[str, object] = {name: {"step_us": timings[name]} for name in ("ee", "et")}
    for name in ("ie", "it", "theta"):
        for solver in SOLVERS:
            methods[f"{name}/{solver}"] = iteration_cost(
                timings[f"{name}/{solver}/M{ITERATIONS_LOW}"], timings[f"{name}/{solver}/M{ITERATIONS_HIGH}"],
                records[name, solver, ITERATIONS_LOW], records[name, solver, ITERATIONS_HIGH],
            )
    references: dict[str, object] = {}
    if task == "position":
        floor = {key.split(":", 1)[1]: value for key, value in timings.items() if key.startswith("floor:")}
        floor["sum"] = sum(floor.values())
        references = {"floor": floor, "hand_written_us": timings["hand_written"],
                      "hand_written_tutorial_us": timings["hand_written_tutorial"],
                      "pink_us": timings.get("pink"), "pink_note": pink_note}
    ee = methods["ee"]["step_us"]
    it_key = "it/fixed-point"
    ratios = {
        "ee/floor": ratio(ee, references.get("floor", {}).get("sum")),
        "ee/hand_written": ratio(ee, references.get("hand_written_us")),
        "pink/ee": ratio(references.get("pink_us"), ee),
        "it_iteration/ee": ratio(methods[it_key]["per_iteration_us"], ee) if it_key in methods else None,
    }
    return {
        "robot": problem.robot,
        "nv": int(problem.model.nv),
        "frame": problem.frame,
        "task": task,
        "alpha": alpha,
        "methods": methods,
        "references": references,
        "ratios": ratios,
    }


def iteration_cost(low_us: float, high_us: float, low, high) -> dict[str, object]:  # noqa: ANN001 - StepRecords
    """Cost of one implicit iteration from steps with the iteration cap at M_low and M_high.

    Algorithm 1 with a fixed count does exactly M iterations, so the time difference over the
    iteration difference is the marginal cost of one iteration (step 1 cancels). Solvers that
    stop on their own tolerance (Newton) may do the same number under both caps; then the
    step time per iteration, step 1 included, is reported instead.
    """
    extra = high.iterations - low.iterations
    marginal = extra > 0
    return {
        f"step_us_M{ITERATIONS_LOW}": low_us,
        f"step_us_M{ITERATIONS_HIGH}": high_us,
        "iterations": high.iterations,
        "evaluations": high.evaluations,
        "per_iteration_us": (high_us - low_us) / extra if marginal else high_us / max(high.iterations, 1),
        "per_iteration_kind": "marginal" if marginal else "step/iterations",
        "evaluations_per_iteration": (high.evaluations - low.evaluations) / extra if marginal
        else high.evaluations / max(high.iterations, 1),
        "per_evaluation_us": high_us / max(high.evaluations, 1),
    }


# ----------------------------------------------------------------------------- implicit price


def implicit_table(effort: Effort, quick: bool) -> list[dict[str, object]]:
    """Jacobian evaluations and wall time per step of whole paper-consistent runs, α = 5 and 18."""
    problem = elbow_problem(PAPER_N)
    rows = []
    tolerance = IMPLICIT_TOL_QUICK if quick else IMPLICIT_TOL
    configurations = [("fixed-point", "paper"), ("fixed-point", tolerance)]
    configurations += [(name, "paper") for name in SOLVERS if name != "fixed-point"]
    for alpha in IMPLICIT_ALPHAS:
        for method in ("ie", "it"):
            for solver, rule in configurations:
                def one_run(solver=solver, rule=rule, method=method):  # noqa: ANN202
                    return clik_pin.run("elbow3r", problem.frame, problem.path, problem.q0, method=method,
                                        alpha=alpha, solver=solver, iterations=rule, on_singular="stop",
                                        limits=False, warn=False)

                result = one_run()
                repeats = 1 if quick else 5
                seconds = statistics.median(_wall(one_run) for _ in range(repeats))
                steps = max(len(result.evaluations), 1)
                rows.append({
                    "alpha": alpha,
                    "method": method,
                    "solver": solver,
                    "rule": rule,
                    "budget_M": IterationRule.parse(rule).budget(alpha)[0],
                    "evaluations_per_step": float(np.mean(result.evaluations)) if result.evaluations.size else 0.0,
                    "us_per_step": seconds / steps * 1e6,
                    "us_per_evaluation": seconds / max(int(np.sum(result.evaluations)), 1) * 1e6,
                    "converged_fraction": float(np.mean(result.converged)) if result.converged.size else 0.0,
                    "diverged": bool(result.diverged),
                    "max_error_norm": float(np.max(np.linalg.norm(result.error, axis=1))),
                })
    return rows


def _wall(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


# ----------------------------------------------------------------------------- sweeps and paper


#: Gains of the sweep grid: every method is stable and every fixed-point iteration contracts
#: (α·T_s < 1), so doubling the grid doubles the work instead of adding early-stopping runs.
SWEEP_ALPHAS = (0.5, 8.0)  # [1/s]


def sweep_table(effort: Effort) -> dict[str, object]:
    """Wall time of a (method × α) sweep of ``clik_pin.run`` calls, then with N doubled, then the α grid doubled."""
    methods = ("ee", "ie", "et", "it")
    robot = load_robot("elbow3r")  # loaded once, as a sweep engine would

    def sweep(n_alphas: int, n_steps: int) -> dict[str, object]:
        problem = elbow_problem(n_steps)
        alphas = np.linspace(*SWEEP_ALPHAS, n_alphas)
        samples = []
        for _ in range(effort.sweep_repeats):  # the median of a few, against load spikes
            start = time.perf_counter()
            for method in methods:
                for alpha in alphas:
                    clik_pin.run(robot, problem.frame, problem.path, problem.q0, method=method, alpha=float(alpha),
                                 iterations=30, on_singular="stop", limits=False, warn=False)
            samples.append(time.perf_counter() - start)
        seconds = statistics.median(samples)
        return {"runs": len(methods) * n_alphas, "n_steps": n_steps, "seconds": seconds,
                "ms_per_run": seconds / (len(methods) * n_alphas) * 1e3}

    sweep(1, 2)  # warm-up (robot cache, imports)
    one_step = elbow_problem(1)
    overhead = time_call(lambda: clik_pin.run(robot, one_step.frame, one_step.path, one_step.q0, method="ee",
                                              limits=False, warn=False),
                         Effort(inner=5, repeats=5, warmup=2, memory_steps=0, sweep_alphas=0, sweep_n=0))
    base = sweep(effort.sweep_alphas, effort.sweep_n)
    double_n = sweep(effort.sweep_alphas, 2 * effort.sweep_n)
    double_grid = sweep(2 * effort.sweep_alphas, effort.sweep_n)
    return {
        "note": f"α in [{SWEEP_ALPHAS[0]:g}, {SWEEP_ALPHAS[1]:g}] 1/s; 30 fixed iterations for implicit methods, "
        "so the work per step is the same at every α",
        "engine": "clik_pin.run loop",
        "run_overhead_us": overhead,
        "base": base,
        "double_n": double_n,
        "double_grid": double_grid,
        "growth_n": double_n["seconds"] / base["seconds"],
        "growth_grid": double_grid["seconds"] / base["seconds"],
    }


# ----------------------------------------------------------------------------- the sweep engine

#: Runs of the engine benchmark (≥ 10⁴ in the full run) and the chunk sizes tried on Dask.
ENGINE_RUNS = (10_000, 240)  # (full, quick)
ENGINE_CHUNKS = ((4, 16, 64, 256, 1024), (8, 64))


def engine_table(quick: bool) -> dict[str, object]:
    """Throughput of clik_pin.study.sweep.run_sweep: serial, process pool (2), Dask LocalCluster (2) per chunk size.

    Each run is explicit Euler on the bundled arm over N = 5 steps (≈ 0.2 ms), so the numbers show
    the engine's and the executor's overhead per task, not the kinematics.
    """
    import functools

    from clik_pin.study.points import SCHEMA, Problem, evaluate_point, grid
    from clik_pin.study.sweep import run_sweep

    runs = ENGINE_RUNS[1] if quick else ENGINE_RUNS[0]
    chunks = ENGINE_CHUNKS[1] if quick else ENGINE_CHUNKS[0]
    problem = Problem(robot="elbow3r", task="position", offset=(0.0, 0.05, -0.05), steps=5, dt=0.1)
    points = grid([problem], ["ee"], [round(0.001 * i, 6) for i in range(runs)])
    evaluate = functools.partial(evaluate_point, bound=False)

    def rate(executor: object, chunk: int) -> dict[str, object]:
        seconds = _wall(lambda: run_sweep(points, evaluate, SCHEMA, executor=executor, workers=2,  # type: ignore[arg-type]
                                          chunk_size=chunk, progress=False))
        return {"chunk": chunk, "seconds": seconds, "runs_per_second": runs / seconds}

    run_sweep(points[:20], evaluate, SCHEMA, executor=None, progress=False)  # warm-up: imports, robot cache
    table: dict[str, object] = {"runs": runs, "run": "EE, N = 5, elbow3r, no Theorem 1 analysis",
                                "serial": rate(None, 64), "process_pool_2": rate("process", 64)}
    try:
        from clik_pin.study.cluster import dask_client
    except ImportError:  # pragma: no cover - the dask extra is optional
        table["dask_local_2"] = {"error": "dask is not installed (pip install -e '.[dask]')"}
        return table
    with dask_client("local:2") as client:
        client.wait_for_workers(2, timeout=60)
        executor = client.get_executor()
        run_sweep(points[:20], evaluate, SCHEMA, executor=executor, chunk_size=4, progress=False)  # warm the workers
        table["dask_local_2"] = [rate(executor, chunk) for chunk in chunks]
    serial = table["serial"]["runs_per_second"]  # type: ignore[index]
    table["ratios_to_serial"] = {
        "process_pool_2": table["process_pool_2"]["runs_per_second"] / serial,  # type: ignore[index]
        **{f"dask_chunk_{row['chunk']}": row["runs_per_second"] / serial for row in table["dask_local_2"]},  # type: ignore[union-attr]
    }
    return table


def engine_markdown(table: dict[str, object]) -> list[str]:
    """The engine section of bench.md."""
    lines = [f"## Sweep engine ({table['runs']} runs: {table['run']})", "",
             "| executor | chunk | s | runs/s | × serial |", "|---|---|---|---|---|"]
    if "serial" not in table:
        return [*lines, "| skipped | | | | |", ""]
    serial = table["serial"]["runs_per_second"]  # type: ignore[index]
    rows = [("serial", table["serial"]), ("process pool, 2 workers", table["process_pool_2"])]
    dask = table.get("dask_local_2")
    if isinstance(dask, list):
        rows += [("Dask LocalCluster, 2 workers", row) for row in dask]
    for name, row in rows:
        lines.append(f"| {name} | {row['chunk']} | {row['seconds']:.2f} | {row['runs_per_second']:.0f} | "  # type: ignore[index]
                     f"{row['runs_per_second'] / serial:.2f} |")  # type: ignore[index]
    if isinstance(dask, dict):
        lines.append(f"| Dask | | | | {dask['error']} |")
    return [*lines, ""]


#: The stand-in for ``clik-pin paper`` while it is not on main: both readings of eq. (51), the five
#: methods (ϑ = 0.75 for the weighted average) and a gain grid up to 2/T_s, with the paper's M (eq. 52).
PROXY_ALPHAS = tuple(float(a) for a in np.arange(0.5, 20.01, 0.5))  # [1/s]


def paper_proxy(quick: bool) -> dict[str, object]:
    """Serial wall time of a ``clik_pin.run`` loop doing the paper's sweep (a lower bound for ``clik-pin paper``)."""
    alphas = PROXY_ALPHAS[::10] if quick else PROXY_ALPHAS
    robot = load_robot("elbow3r")
    runs = 0
    start = time.perf_counter()
    for scenario in ("paper", "paper-consistent"):
        for method in ("ee", "ie", "et", "it", "theta"):
            for alpha in alphas:
                run_scenario(scenario, robot=robot, method=method, alpha=alpha,
                             theta=THETA if method == "theta" else None, on_singular="stop")
                runs += 1
    seconds = time.perf_counter() - start
    return {"runs": runs, "alphas": [alphas[0], alphas[-1], len(alphas)], "seconds": seconds,
            "note": "clik_pin.run loop over 2 scenarios x 5 methods x the alpha grid, paper M, serial, no figures"}


def paper_table(quick: bool) -> dict[str, object]:
    """Wall time of ``clik-pin paper`` serial and with the process pool, when that command exists."""
    proxy = paper_proxy(quick)
    try:
        import clik_pin.paper.reproduce  # noqa: F401
        from clik_pin.cli import SUBCOMMANDS
    except ImportError:
        return {"available": False, "note": "clik_pin.reproduce is not on this branch yet; skipped", "proxy": proxy}
    if "paper" not in SUBCOMMANDS or quick:
        note = "skipped in --quick mode" if quick else "no 'paper' subcommand"
        return {"available": False, "note": note, "proxy": proxy}
    rows = {}
    workers = str(os.cpu_count() or 2)
    variants = (
        ("serial", ["--workers", "1"]),
        ("pool", ["--workers", workers]),
        ("pool, Figs. 1-2 and margins only", ["--workers", workers, "--no-solvers", "--no-replays"]),
    )
    for label, extra in variants:
        with tempfile.TemporaryDirectory() as folder:
            command = [sys.executable, "-m", "clik_pin", "paper", "--out", folder, *extra]
            start = time.perf_counter()
            completed = subprocess.run(command, capture_output=True, text=True, env=_child_env())
            rows[label] = {"seconds": time.perf_counter() - start, "returncode": completed.returncode,
                           "command": " ".join(command[1:]), "stderr_tail": completed.stderr[-300:]}
    return {"available": True, **rows, "proxy": proxy}


# ----------------------------------------------------------------------------- memory

MEMORY_CHILD = textwrap.dedent(
    """
    import json, resource, sys, tracemalloc
    from pathlib import Path
    import numpy as np
    import clik_pin
    from clik_pin.paths import straight_line
    from clik_pin.paper import run_scenario
    from clik_pin.paper.constants import PAPER_DISPLACEMENT, PAPER_DT, PAPER_N, PAPER_Q0, PAPER_START

    def status(key):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
        return None

    def reset_peak():
        try:
            Path("/proc/self/clear_refs").write_text("5")  # Linux: reset VmHWM to the current RSS
            return True
        except OSError:
            return False

    n, traced = int(sys.argv[1]), sys.argv[2] == "traced"
    run_scenario("paper-consistent", method="ee")  # import and cache everything
    path = straight_line(PAPER_START, PAPER_DISPLACEMENT, n, PAPER_DT * PAPER_N / n, velocity_per_step=False)
    path_bytes = sum(a.nbytes for a in (path.x_d, path.dx_d, path.times))
    rest = status("VmRSS")
    peak_reset = reset_peak()
    if traced:
        tracemalloc.start()
    result = clik_pin.run("elbow3r", "ee", path, PAPER_Q0, method="ee", limits=False, warn=False)
    row = {"n_steps": n, "peak_reset": peak_reset, "rss_rest_bytes": rest, "rss_peak_bytes": status("VmHWM"),
           "maxrss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, "path_bytes": path_bytes,
           "result_bytes": sum(v.nbytes for v in vars(result).values() if isinstance(v, np.ndarray))}
    if traced:
        row["traced_retained_bytes"], row["traced_peak_bytes"] = tracemalloc.get_traced_memory()
    print(json.dumps(row))
    """
)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def memory_table(effort: Effort) -> dict[str, object]:
    """Peak memory of an N-step elbow run against the size of its result arrays.

    Two fresh subprocesses: one reads the resident-set peak (VmHWM, reset just before the run,
    so the import-time peak does not hide it), one traces Python allocations (tracemalloc
    slows the run, so it does not share the RSS measurement).
    """
    rows = {}
    for mode in ("rss", "traced"):
        completed = subprocess.run([sys.executable, "-c", MEMORY_CHILD, str(effort.memory_steps), mode],
                                   capture_output=True, text=True, env=_child_env(), check=False)
        if completed.returncode != 0:
            return {"error": completed.stderr[-500:]}
        rows[mode] = json.loads(completed.stdout.strip().splitlines()[-1])
    row = dict(rows["rss"])
    row["traced_peak_bytes"] = rows["traced"]["traced_peak_bytes"]
    row["traced_retained_bytes"] = rows["traced"]["traced_retained_bytes"]
    row["rss_growth_bytes"] = row["rss_peak_bytes"] - row["rss_rest_bytes"]
    row["traced_peak_over_result"] = row["traced_peak_bytes"] / row["result_bytes"]
    row["rss_growth_over_result"] = row["rss_growth_bytes"] / row["result_bytes"]
    return row


# ----------------------------------------------------------------------------- report


def machine() -> dict[str, object]:
    """Where the benchmark ran."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {"python": platform.python_version(), "numpy": np.__version__, "pinocchio": pin.__version__,
                "clik_pin": clik_pin.__version__}
    try:
        import pink

        versions["pink"] = getattr(pink, "__version__", "?")
    except ImportError:
        versions["pink"] = None
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None, **versions}


def targets(steps: list[dict[str, object]], sweep: dict[str, object], paper: dict[str, object],
            memory: dict[str, object]) -> list[dict[str, object]]:
    """Issue 8's targets, each with its measured value and whether it is met."""
    rows = []

    def add(name: str, value: float | None, limit: float, below: bool = True) -> None:
        met = None if value is None else (value <= limit if below else value >= limit)
        rows.append({"target": name, "value": value, "limit": limit, "met": met})

    panda = next((s for s in steps if s["robot"] == "panda" and s["task"] == "position"), None)
    if panda is not None:
        add("panda EE step / floor ≤ 2", panda["ratios"]["ee/floor"], 2.0)
        add("panda EE step / hand-written ≤ 0.5", panda["ratios"]["ee/hand_written"], 0.5)
        add("pink / panda EE step ≥ 10", panda["ratios"]["pink/ee"], 10.0, below=False)
    for s in steps:
        if s["task"] == "position":
            add(f"{s['robot']} IT iteration / EE step ≤ 1.2", s["ratios"]["it_iteration/ee"], 1.2)
    if paper.get("available"):
        add("clik-pin paper (pool, every report) ≤ 30 s", paper.get("pool", {}).get("seconds"), 30.0)
        add("clik-pin paper (pool, Figs. 1-2 and margins only) ≤ 30 s",
            paper.get("pool, Figs. 1-2 and margins only", {}).get("seconds"), 30.0)
    elif "proxy" in paper:
        add("paper sweep stand-in, serial, no figures ≤ 30 s", paper["proxy"]["seconds"], 30.0)
    add("sweep time ×2 N ≈ 2 (linear: ≤ 2.2)", sweep["growth_n"], 2.2)
    add("sweep time ×2 grid ≈ 2 (linear: ≤ 2.2)", sweep["growth_grid"], 2.2)
    if "traced_peak_over_result" in memory:
        add("long run: RSS growth / result arrays ≤ 2", memory["rss_growth_over_result"], 2.0)
        add("long run: traced peak / result arrays ≤ 2", memory["traced_peak_over_result"], 2.0)
    return rows


def fmt(value: object, digits: int = 1) -> str:
    """A table cell."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.{digits}f}"
    return str(value)


def markdown(report: dict[str, object]) -> str:
    """The report as Markdown tables."""
    m = report["machine"]
    lines = [
        "# clik_pin benchmark",
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; load average {fmt(m['load_average'])}.",
        f"Python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}, pink {fmt(m['pink'])}, "
        f"clik_pin {m['clik_pin']}. Mode: {'quick (figures meaningless)' if report['settings']['quick'] else 'full'}; "
        f"median of {report['settings']['repeats']} blocks of {report['settings']['inner']} calls.",
        "",
        "## µs per CLIK step",
        "",
        "| robot | task | EE | ET | IT iter. | IE iter. | ϑ iter. | floor | hand-written | hand (tutorial) | pink "
        "| EE/floor | EE/hand | pink/EE | IT iter./EE |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in report["steps"]:
        meth, refs, rat = s["methods"], s["references"], s["ratios"]
        it = {name: meth.get(f"{name}/fixed-point", {}).get("per_iteration_us") for name in ("ie", "it", "theta")}
        lines.append(
            f"| {s['robot']} (nv={s['nv']}) | {s['task']} | {fmt(meth['ee']['step_us'])} | "
            f"{fmt(meth['et']['step_us'])} | "
            f"{fmt(it['it'])} | {fmt(it['ie'])} | {fmt(it['theta'])} | {fmt(refs.get('floor', {}).get('sum'))} | "
            f"{fmt(refs.get('hand_written_us'))} | {fmt(refs.get('hand_written_tutorial_us'))} | "
            f"{fmt(refs.get('pink_us'))} | {fmt(rat['ee/floor'], 2)} | "
            f"{fmt(rat['ee/hand_written'], 2)} | {fmt(rat['pink/ee'], 1)} | {fmt(rat['it_iteration/ee'], 2)} |"
        )
    lines += ["", "EE/ET: one step; IT/IE/ϑ iter.: marginal cost of one more fixed-point iteration "
              f"(M = {ITERATIONS_LOW} vs M = {ITERATIONS_HIGH}). Hand-written: `computeFrameJacobian` (which also "
              "places the frame), `np.linalg.solve` on JJᵀ + λ²I, `integrate`; tutorial: the same with "
              "`forwardKinematics` + `updateFramePlacements` first. Floor = sum of the raw Pinocchio calls of a "
              "position step:", ""]
    for s in report["steps"]:
        floor = s["references"].get("floor")
        if floor:
            parts = ", ".join(f"`{k}` {fmt(v, 2)}" for k, v in floor.items() if k != "sum")
            lines.append(f"- {s['robot']}: {parts} µs.")
    lines += ["", f"Every implicit solver, cap M = {ITERATIONS_HIGH} (Algorithm 1 does all M; Newton stops at its "
              "tolerance):", "", "| robot | task | method/solver | iterations | kinematics passes | µs/step | "
              "µs/iteration | how | passes/iteration |", "|---|---|---|---|---|---|---|---|---|"]
    for s in report["steps"]:
        for key, row in s["methods"].items():
            if "/" in key:
                lines.append(f"| {s['robot']} | {s['task']} | {key} | {row['iterations']} | {row['evaluations']} | "
                             f"{fmt(row[f'step_us_M{ITERATIONS_HIGH}'])} | {fmt(row['per_iteration_us'])} | "
                             f"{row['per_iteration_kind']} | {fmt(row['evaluations_per_iteration'], 2)} |")
    lines += ["", "## The implicit methods' price (elbow arm, paper-consistent line)", "",
              "| α | method | solver | rule | M | Jacobians/step | µs/step | µs/Jacobian | converged | diverged "
              "| max ‖e‖ |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["implicit"]:
        lines.append(f"| {fmt(r['alpha'], 0)} | {r['method']} | {r['solver']} | `{r['rule']}` | {r['budget_M']} | "
                     f"{fmt(r['evaluations_per_step'])} | {fmt(r['us_per_step'])} | {fmt(r['us_per_evaluation'])} | "
                     f"{fmt(r['converged_fraction'], 2)} | {fmt(r['diverged'])} | {r['max_error_norm']:.2e} |")
    sw = report["sweep"]
    lines += ["", f"## Sweep growth ({sw['engine']}; {sw['note']})", "",
              f"Fixed cost of one `clik_pin.run` call (N = 1, EE, robot loaded): {fmt(sw.get('run_overhead_us'))} µs.",
              "",
              "| sweep | runs | N | s | ms/run | growth |", "|---|---|---|---|---|---|"]
    for label, key, growth in (("base", "base", None), ("N doubled", "double_n", sw["growth_n"]),
                               ("α grid doubled", "double_grid", sw["growth_grid"])):
        row = sw[key]
        lines.append(f"| {label} | {row['runs']} | {row['n_steps']} | {fmt(row['seconds'], 2)} | "
                     f"{fmt(row['ms_per_run'], 2)} | {fmt(growth, 2)} |")
    lines += ["", *engine_markdown(report["engine"])]  # type: ignore[arg-type]
    paper = report["paper"]
    lines += ["", "## `clik-pin paper`", ""]
    if paper.get("available"):
        for label in ("serial", "pool", "pool, Figs. 1-2 and margins only"):
            row = paper[label]
            lines.append(f"- {label}: {fmt(row['seconds'], 1)} s (`{row['command']}`, exit {row['returncode']})")
    else:
        lines.append(f"- {paper['note']}")
    if "proxy" in paper:
        proxy = paper["proxy"]
        lines.append(f"- stand-in ({proxy['note']}): {proxy['runs']} runs, α from {proxy['alphas'][0]:g} to "
                     f"{proxy['alphas'][1]:g} ({proxy['alphas'][2]} values): {fmt(proxy['seconds'], 2)} s.")
    mem = report["memory"]
    lines += ["", "## Memory of a long run (elbow arm, EE)", ""]
    if "error" in mem:
        lines.append(f"- failed: {mem['error']}")
    else:
        mib = 1024.0**2
        lines += [
            f"- N = {mem['n_steps']}: result arrays {mem['result_bytes'] / mib:.1f} MiB, path arrays "
            f"{mem['path_bytes'] / mib:.1f} MiB;",
            f"- tracemalloc peak during `run` {mem['traced_peak_bytes'] / mib:.1f} MiB "
            f"({fmt(mem['traced_peak_over_result'], 2)}× the result arrays);",
            f"- RSS at rest (interpreter, libraries, path) {mem['rss_rest_bytes'] / mib:.1f} MiB, peak during `run` "
            f"{mem['rss_peak_bytes'] / mib:.1f} MiB: growth {mem['rss_growth_bytes'] / mib:.1f} MiB = "
            f"{fmt(mem['rss_growth_over_result'], 2)}× the result arrays (peak reset before the run: "
            f"{fmt(mem['peak_reset'])}).",
        ]
    lines += core_markdown(report["core"])
    lines += ["", "## Targets (issues 8 and 12)", "", "| target | measured | met |", "|---|---|---|"]
    for t in report["targets"]:
        lines.append(f"| {t['target']} | {fmt(t['value'], 2)} | {fmt(t['met'])} |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- the compiled core (issue 12)

#: Steps of the panda line the core section runs (the issue's 4000-step line).
CORE_STEPS, CORE_STEPS_QUICK = 4000, 40
#: Fixed-point iteration counts of the core's marginal-iteration figure.
CORE_ITERATIONS_LOW, CORE_ITERATIONS_HIGH = 2, 12


def plain_python_loop(model: pin.Model, fid: int, q0: np.ndarray, path: DesiredPath, alpha: float) -> np.ndarray:
    """A plain Python EE position loop: ``computeFrameJacobian``, ``np.linalg.solve(JJᵀ, t)``, ``integrate``."""
    data = model.createData()
    q = q0.copy()
    for k in range(path.n_steps):
        jacobian = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        t = path.dx_d[k] + alpha * (path.x_d[k] - data.oMf[fid].translation)
        q = pin.integrate(model, q, path.dt * (jacobian.T @ np.linalg.solve(jacobian @ jacobian.T, t)))
    return q


def plain_pose_step(model: pin.Model, fid: int, q: np.ndarray, x_d: pin.SE3, dx_d: np.ndarray, alpha: float,
                    dt: float) -> Callable[[], object]:
    """A plain Python EE pose step: LOCAL frame Jacobian, ``log6(M⁻¹M_d)``, ``np.linalg.solve``, ``integrate``."""
    data = model.createData()

    def step() -> np.ndarray:
        pin.computeJointJacobians(model, data, q)
        placement = pin.updateFramePlacement(model, data, fid)
        jacobian = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        t = dx_d + alpha * pin.log6(placement.actInv(x_d)).vector
        return pin.integrate(model, q, dt * (jacobian.T @ np.linalg.solve(jacobian @ jacobian.T, t)))

    return step


def core_table(effort: Effort, quick: bool) -> dict[str, object]:
    """The compiled core next to the reference numerics and the bare calls, side by side in one process.

    ``clik_pin.run`` EE position on panda per step (core; ``clik_pin.reference.run``) vs a plain
    Python loop and a bare C++ loop of the same Pinocchio calls (``clik_pin._core.bare_position_loop``,
    the floor); ``ClikController.step`` pose EE (core; ``ReferenceController``) vs a plain Python pose
    step; one more fixed-point iteration vs an EE step on the core. Medians over interleaved repetitions.
    """
    from clik_pin import backend, reference

    problem = panda_problem()
    model, frame, alpha = problem.model, problem.frame, 5.0
    fid = model.getFrameId(frame)
    n = CORE_STEPS_QUICK if quick else CORE_STEPS
    start = problem.path.x_d[0]
    line = straight_line(start, (0.1, 0.05, -0.05), n, 0.01, velocity_per_step=False)
    robot = load_robot("panda")
    core_model = backend.core_model(model)
    whole = Effort(inner=1, repeats=3 if quick else 9, warmup=1, memory_steps=0, sweep_alphas=0, sweep_n=0)

    def run(method: str, name: str, iterations: object = "paper") -> Callable[[], object]:
        engine = clik_pin.run if name == "core" else reference.run
        return lambda: engine(robot, frame, line, problem.q0, method=method, alpha=alpha, iterations=iterations,
                              limits=False, warn=False)

    runs = time_calls({
        "run_core": run("ee", "core"),
        "run_python": run("ee", "python"),
        "plain_python_loop": lambda: plain_python_loop(model, fid, problem.q0, line, alpha),
        "bare_cpp_loop": lambda: backend.core.bare_position_loop(core_model, fid, problem.q0, line.x_d, line.dx_d,
                                                                 alpha, line.dt),
        "it_low_core": run("it", "core", CORE_ITERATIONS_LOW),
        "it_high_core": run("it", "core", CORE_ITERATIONS_HIGH),
    }, whole)
    per_step = {name: value / n for name, value in runs.items()}
    iteration_us = (per_step["it_high_core"] - per_step["it_low_core"]) / (CORE_ITERATIONS_HIGH - CORE_ITERATIONS_LOW)

    task = make_task("pose", model, frame)
    x0 = task.value(model.createData(), problem.q0)
    dx_d = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.1])
    controllers = {name: kind(model, frame, task="pose", method="ee", alpha=alpha, dt=0.01, limits=False)
                   for name, kind in (("core", clik_pin.ClikController), ("python", reference.ReferenceController))}
    q0 = np.asarray(problem.q0, dtype=float)
    steps = time_calls({
        "controller_core": lambda: controllers["core"].step(q0, x0, dx_d),
        "controller_python": lambda: controllers["python"].step(q0, x0, dx_d),
        "plain_python_pose": plain_pose_step(model, fid, q0, pin.XYZQUATToSE3(x0), dx_d, alpha, 0.01),
    }, effort)
    batch = [{"robot": robot, "frame": frame, "path": line, "q0": problem.q0, "method": "it", "alpha": alpha,
              "iterations": CORE_ITERATIONS_LOW, "limits": False, "warn": False} for _ in range(4 if quick else 16)]
    batch_s = time_calls({
        "one_thread": lambda: run_batch(batch, workers=1),
        "two_threads": lambda: run_batch(batch, workers=2),
    }, Effort(inner=1, repeats=1 if quick else 5, warmup=1, memory_steps=0, sweep_alphas=0, sweep_n=0))
    return {
        "available": True,
        "n_steps": n,
        "batch_runs": len(batch),
        "batch_seconds": {name: value * 1e-6 for name, value in batch_s.items()},
        "run_us_per_step": per_step,
        "controller_us": steps,
        "it_iteration_core_us": iteration_us,
        "ratios": {
            "run_core/plain_python": ratio(per_step["run_core"], per_step["plain_python_loop"]),
            "run_core/bare_cpp": ratio(per_step["run_core"], per_step["bare_cpp_loop"]),
            "run_python/run_core": ratio(per_step["run_python"], per_step["run_core"]),
            "controller_core/plain_python_pose": ratio(steps["controller_core"], steps["plain_python_pose"]),
            "controller_python/controller_core": ratio(steps["controller_python"], steps["controller_core"]),
            "it_iteration_core/ee_core": ratio(iteration_us, per_step["run_core"]),
            "batch_one_thread/two_threads": ratio(batch_s["one_thread"], batch_s["two_threads"]),
        },
    }


def core_markdown(core: dict[str, object]) -> list[str]:
    """The core section of the report."""
    lines = ["", "## The compiled core (issue 12)", ""]
    if not core.get("available"):
        return lines + [f"- {core.get('note')}"]
    per_step, ctrl, rat = core["run_us_per_step"], core["controller_us"], core["ratios"]
    lines += [
        f"Panda, `panda_hand`, 3D position, EE, α = 5, a {core['n_steps']}-step line; µs per step:", "",
        "| `run` core | `run` reference | plain Python loop | bare C++ loop | core/plain | core/bare | ref/core |",
        "|---|---|---|---|---|---|---|",
        f"| {fmt(per_step['run_core'], 2)} | {fmt(per_step['run_python'], 2)} | "
        f"{fmt(per_step['plain_python_loop'], 2)} | {fmt(per_step['bare_cpp_loop'], 2)} | "
        f"{fmt(rat['run_core/plain_python'], 3)} | "
        f"{fmt(rat['run_core/bare_cpp'], 2)} | {fmt(rat['run_python/run_core'], 1)} |",
        "",
        f"One more fixed-point iteration on the core (IT, M = {CORE_ITERATIONS_LOW} vs {CORE_ITERATIONS_HIGH}): "
        f"{fmt(core['it_iteration_core_us'], 2)} µs = {fmt(rat['it_iteration_core/ee_core'], 2)}× an EE step.",
        "",
        f"`simulate.run_batch` of {core['batch_runs']} IT runs: 1 thread "
        f"{fmt(core['batch_seconds']['one_thread'], 2)} s, "
        f"2 threads {fmt(core['batch_seconds']['two_threads'], 2)} s "
        f"(speed-up {fmt(rat['batch_one_thread/two_threads'], 2)}).",
        "",
        f"`ClikController.step`, pose, EE: core {fmt(ctrl['controller_core'], 2)} µs, python "
        f"{fmt(ctrl['controller_python'], 2)} µs, plain Python pose step {fmt(ctrl['plain_python_pose'], 2)} µs "
        f"(core/plain {fmt(rat['controller_core/plain_python_pose'], 3)}).",
    ]
    return lines


def core_targets(core: dict[str, object]) -> list[dict[str, object]]:
    """Issue 12's targets measured here."""
    if not core.get("available"):
        return []
    rat = core["ratios"]
    rows = [
        ("core: run EE step / plain Python step ≤ 0.1", rat["run_core/plain_python"], 0.1, True),
        ("core: run EE step / bare C++ loop ≤ 2", rat["run_core/bare_cpp"], 2.0, True),
        ("core: controller pose step / plain Python pose step ≤ 0.2", rat["controller_core/plain_python_pose"], 0.2,
         True),
        ("core: one more fixed-point iteration / EE step ≤ 1.2", rat["it_iteration_core/ee_core"], 1.2, True),
        ("core: a batch on 2 threads ≥ 1.8× faster than on 1", rat["batch_one_thread/two_threads"], 1.8, False),
    ]
    return [{"target": name, "value": value, "limit": limit,
             "met": None if value is None else (value <= limit if below else value >= limit)}
            for name, value, limit, below in rows]


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny repetition counts (for tests; figures meaningless)")
    parser.add_argument("--out", default="bench-results", help="folder for bench.json and bench.md")
    parser.add_argument("--skip", default="",
                        help="comma-separated sections to skip: implicit,sweep,engine,paper,memory,core")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, write ``bench.json`` and ``bench.md`` into ``--out``; returns 0."""
    args = parse_args(argv)
    effort = QUICK if args.quick else FULL
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    started = time.perf_counter()
    report: dict[str, object] = {
        "machine": machine(),
        "settings": {"quick": args.quick, "inner": effort.inner, "repeats": effort.repeats, "warmup": effort.warmup,
                     "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                     "solvers": list(SOLVERS), "tasks": list(TASKS)},
    }
    steps = []
    problems = [(elbow_problem(), 5.0), (panda_problem(), 5.0)]
    for problem, alpha in problems:
        for task in ("position", "pose"):
            if task in TASKS and TASKS[task].dim <= problem.model.nv:  # the exact inverse needs dim ≤ nv
                steps.append(step_table(problem, task, effort, alpha))
    report["steps"] = steps
    report["implicit"] = [] if "implicit" in skip else implicit_table(effort, args.quick)
    empty = {"runs": 0, "n_steps": 0, "seconds": 0.0, "ms_per_run": 0.0}
    empty_sweep = {"note": "skipped", "engine": "-", "growth_n": None, "growth_grid": None,
                   **{key: dict(empty) for key in ("base", "double_n", "double_grid")}}
    report["sweep"] = empty_sweep if "sweep" in skip else sweep_table(effort)
    report["engine"] = {"runs": 0, "run": "skipped"} if "engine" in skip else engine_table(args.quick)
    report["paper"] = {"available": False, "note": "skipped"} if "paper" in skip else paper_table(args.quick)
    report["memory"] = {"error": "skipped"} if "memory" in skip else memory_table(effort)
    report["core"] = {"available": False, "note": "skipped"} if "core" in skip else core_table(effort, args.quick)
    report["targets"] = targets(steps, report["sweep"], report["paper"], report["memory"])
    report["targets"] += core_targets(report["core"])
    report["settings"]["seconds"] = time.perf_counter() - started
    report["machine"]["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    (out / "bench.md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
