"""The reproduction's sweeps: points on the paper's scenarios, each summarised as one CSV row.

A :class:`SweepPoint` is (method, ϑ, α, scenario, solver, iteration rule), usually built with
:func:`grid`. :func:`sweep` runs the points through :func:`evaluate_point` (one run of the
named scenario, its error split into the path directions of :mod:`clik_pin.paper.decomposition`,
and Theorem 1's quantities along it) on the engine of :mod:`clik_pin.study.sweep` (any
``concurrent.futures.Executor``, atomic CSV checkpoints, resume).

Example:
    .. code-block:: python

        from clik_pin.paper.sweep import grid, sweep
        from clik_pin.study.sweep import alpha_grid

        points = grid(["ee", "it", "theta"], alpha_grid(0, 20, 0.1), thetas=[0.35, 0.65],
                      scenarios=["paper"], iterations=["paper"])
        rows = sweep(points, csv_path="out/sweep.csv", workers=2, resume=True)
        # rows: list of dicts with the keys of COLUMNS (plus any extra keys of `evaluate`)

Work sharing:
    Points that compute the same thing run once: ϑ = ½ is the implicit trapezoid and ϑ = 1
    implicit Euler (same weight, same solver), and explicit methods ignore the solver and
    the iteration rule (recorded as ``"-"``). Each point still gets its own row.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import IterationRule, get_method
from clik_pin.inverse import make_inverse
from clik_pin.law import ClikLaw
from clik_pin.paper.constants import INVERSE
from clik_pin.paper.decomposition import decompose
from clik_pin.paper.scenarios import Scenario, get_scenario
from clik_pin.robot import Robot, load_robot
from clik_pin.simulate import run
from clik_pin.study.sweep import CHECKPOINT_SECONDS, DEFAULT_WORKERS, PROCESS, Schema, number_key, run_sweep
from clik_pin.study.sweep import read_csv as read_schema_csv
from clik_pin.study.sweep import write_csv as write_schema_csv
from clik_pin.study.theorem1 import run_bound
from clik_pin.tasks import Task, make_task

#: Solver and iteration fields of explicit methods, which use neither.
NOT_USED = "-"

#: CSV columns of :func:`evaluate_point` rows and their types (for :func:`read_csv`).
COLUMN_TYPES: dict[str, type] = {
    "scenario": str,  # scenario name
    "method": str,  # ee | ie | et | it | theta
    "label": str,  # ee, it, theta=0.65 ...
    "theta": float,  # ϑ for method theta, else empty
    "weight": float,  # ϑ of the update law (0 ee, ½ et/it, 1 ie)
    "implicit": bool,
    "alpha": float,  # α [1/s]
    "solver": str,  # implicit solver, "-" for explicit methods
    "iterations": str,  # iteration rule, "-" for explicit methods
    "max_iterations": int,  # iteration budget M of one step (eq. 52 for "paper"), 0 if explicit
    "log10_reg": float,  # log10 max_k |e_reg[k]|
    "log10_sin1": float,  # log10 max_k |e_sin1[k]|
    "log10_sin2": float,  # log10 max_k |e_sin2[k]| (-inf: identically zero)
    "max_reg": float,  # [m]
    "max_sin1": float,  # [m]
    "max_sin2": float,  # [m]
    "max_error_norm": float,  # max_k ‖e[k]‖₂ [m]
    "final_error_norm": float,  # ‖e[K]‖₂ [m]
    "steps": int,  # K, steps done (N unless stopped)
    "diverged": bool,  # the run stopped early (exploded, non-finite or singular)
    "stop_reason": str,
    "converged_steps": int,  # steps whose implicit iteration converged
    "mean_iterations": float,  # mean iterations per step
    "max_ratio": float,  # largest measured ratio of successive alterations (eq. 18's q)
    "evaluations": int,  # kinematics passes of the whole run
    "eta": float,  # η = max_k ‖J#‖∞ along the run [rad/m]
    "nu": float,  # ν = max_k max_i ‖∂_iJ‖∞ along the run [m/rad²]
    "dtheta_next": float,  # max_k ‖Δθ[k+1]‖∞ [rad/s]
    "theorem1_bound": float,  # 1/(T_s ϑ) − nνη‖Δθ[k+1]‖∞, eq. (17)/(46) [1/s]
    "theorem1_holds": bool,  # α < theorem1_bound
    "spectral_radius": float,  # max_k ρ(∂φ/∂θ[k+1]) (≥ 1: no contraction)
    "lipschitz": float,  # max_k ‖∂φ/∂θ[k+1]‖∞ (what eq. 27 bounds)
    "inverse": str,  # generalized-inverse implementation (a name of clik_pin.inverse.INVERSE_NAMES)
    "seconds": float,  # wall time of the run [s]
}
#: The schema of the reproduction's sweep CSVs: :data:`COLUMN_TYPES`, keyed by :data:`KEY_COLUMNS`.
KEY_COLUMNS = ("scenario", "method", "theta", "alpha", "solver", "iterations")
SCHEMA = Schema(COLUMN_TYPES, KEY_COLUMNS)
#: Column names, in file order.
COLUMNS: tuple[str, ...] = SCHEMA.columns


@dataclass(frozen=True)
class SweepPoint:
    """One run of a reproduction sweep.

    Attributes:
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        alpha: Feedback gain α ≥ 0 [1/s].
        theta: ϑ for ``method="theta"``, else ``None``.
        scenario: Scenario name (see :data:`clik_pin.paper.scenarios.SCENARIOS`).
        solver: Implicit solver name (``"-"`` for explicit methods).
        iterations: Iteration rule as :meth:`IterationRule.parse` reads it (``"-"`` for
            explicit methods).
    """

    method: str
    alpha: float
    theta: float | None = None
    scenario: str = "paper"
    solver: str = "fixed-point"
    iterations: str = "paper"

    @property
    def label(self) -> str:
        """``"it"``, ``"theta=0.65"`` ...: the method as tables and legends name it."""
        return get_method(self.method, self.theta).label

    @property
    def key(self) -> tuple[str, ...]:
        """The point's identity in a CSV: scenario, method, ϑ, α, solver, iterations as text."""
        return SCHEMA.key(self.__dict__)

    def work_key(self) -> tuple[object, ...]:
        """What the run computes: points with equal work keys give the same trajectory."""
        method = get_method(self.method, self.theta)
        return (self.scenario, method.weight, method.implicit, number_key(self.alpha), self.solver, self.iterations)

    def cost(self) -> float:
        """A rough relative cost (kinematics passes per step) for scheduling."""
        method = get_method(self.method, self.theta)
        if not method.implicit:
            return 1.0
        return 1.0 + IterationRule.parse(self.iterations).budget(self.alpha)[0]

    def own_fields(self) -> dict[str, Any]:
        """Method, ϑ and label: what differs between points that share one run."""
        return {"method": self.method, "theta": self.theta, "label": self.label}


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    """The :attr:`SweepPoint.key` of a row."""
    return SCHEMA.key(row)


def grid(
    methods: Iterable[str],
    alphas: Iterable[float],
    *,
    thetas: Iterable[float] = (),
    scenarios: Iterable[str] = ("paper",),
    solvers: Iterable[str] = ("fixed-point",),
    iterations: Iterable[str | int] = ("paper",),
) -> list[SweepPoint]:
    """The full grid of points (methods × ϑ × α × scenarios × solvers × iteration rules).

    ``"theta"`` expands over ``thetas``; explicit methods (ee, et) get one point per
    (α, scenario), with solver and iterations ``"-"``.

    Raises:
        InvalidArgument: If ``"theta"`` is asked for without ``thetas``, or a name or ϑ is
            invalid.
    """
    alpha_list = [float(alpha) for alpha in alphas]
    theta_list = [float(theta) for theta in thetas]
    scenario_list, solver_list = list(scenarios), list(solvers)
    rule_list = [IterationRule.parse(rule).label for rule in iterations]
    points: list[SweepPoint] = []
    seen: set[tuple[str, ...]] = set()
    for method in methods:
        if method == "theta" and not theta_list:
            raise InvalidArgument("method 'theta' needs ϑ values: pass thetas=[...] (--thetas 0.35 0.65)")
        for theta in theta_list if method == "theta" else [None]:
            implicit = get_method(method, theta).implicit
            for scenario in scenario_list:
                get_scenario(scenario)  # an unknown name fails here, not in the workers
                for solver in solver_list if implicit else [NOT_USED]:
                    for rule in rule_list if implicit else [NOT_USED]:
                        for alpha in alpha_list:
                            point = SweepPoint(method, alpha, theta, scenario, solver, rule)
                            if point.key not in seen:
                                seen.add(point.key)
                                points.append(point)
    return points


@functools.lru_cache(maxsize=8)
def _scenario_context(name: str) -> tuple[Scenario, Robot, Task]:
    """The scenario, its loaded robot and its task, once per process."""
    scenario = get_scenario(name)
    robot = load_robot(scenario.robot)
    task = make_task(scenario.task, robot.model, scenario.frame)
    return scenario, robot, task


def evaluate_point(
    point: SweepPoint,
    first_singular: npt.ArrayLike | None = None,
    bound: bool = True,
    inverse: str = INVERSE,
) -> dict[str, Any]:
    """Run one point and summarise it as a row of :data:`COLUMNS`.

    The run uses ``on_singular="stop"``: a run that blows up or meets a singular Jacobian is
    kept and marked ``diverged``.

    Args:
        point: What to run.
        first_singular: Reference vector of the first singular direction (see
            :mod:`clik_pin.paper.decomposition`); world z by default.
        bound: Also evaluate Theorem 1's quantities and the exact contraction along the run
            (about 30 kinematic Hessians; NaN columns when false).
        inverse: Name of the generalized inverse (built by :func:`clik_pin.inverse.make_inverse`).

    Returns:
        The row.
    """
    scenario, robot, task = _scenario_context(point.scenario)
    method = get_method(point.method, point.theta)
    solver = point.solver if method.implicit else "fixed-point"
    rule = point.iterations if method.implicit else "paper"
    inverse_obj = make_inverse(inverse)
    started = time.perf_counter()
    result = run(
        robot,
        scenario.frame,
        scenario.path,
        scenario.q0,
        method=point.method,
        theta=point.theta,
        alpha=point.alpha,
        task=task,
        solver=solver,
        iterations=rule,
        inverse=inverse_obj,
        on_singular="stop",
        limits=False,  # the paper's unconstrained arm
        warn=False,
    )
    seconds = time.perf_counter() - started
    decomposition = decompose(result, scenario.path.dx_d, first_singular)
    ratios = result.ratio[np.isfinite(result.ratio)]
    row: dict[str, Any] = {
        "scenario": point.scenario,
        "method": point.method,
        "label": method.label,
        "theta": point.theta,
        "weight": method.weight,
        "implicit": method.implicit,
        "alpha": point.alpha,
        "solver": point.solver,
        "iterations": point.iterations,
        "max_iterations": IterationRule.parse(rule).budget(point.alpha)[0] if method.implicit else 0,
        **decomposition.as_dict(),
        "max_error_norm": result.max_error_norm,
        "final_error_norm": float(np.linalg.norm(result.error[-1])),
        "steps": result.n_steps,
        "diverged": result.diverged,
        "stop_reason": result.stop_reason,
        "converged_steps": int(np.sum(result.converged)),
        "mean_iterations": float(np.mean(result.iterations)) if result.iterations.size else 0.0,
        "max_ratio": float(np.max(ratios)) if ratios.size else math.nan,
        "evaluations": int(np.sum(result.evaluations)),
        "inverse": inverse,
        "seconds": seconds,
    }
    nan_columns = ("eta", "nu", "dtheta_next", "theorem1_bound", "spectral_radius", "lipschitz")
    row.update({name: math.nan for name in nan_columns}, theorem1_holds=None)
    if bound:
        law = ClikLaw(task, scenario.path, point.alpha, inverse=inverse_obj)
        quantities = run_bound(result, law)
        row.update(
            eta=quantities.eta,
            nu=quantities.nu,
            dtheta_next=quantities.dtheta_next,
            theorem1_bound=quantities.bound(method.weight) if method.implicit else math.nan,
            theorem1_holds=quantities.holds(method.weight) if method.implicit else None,
            spectral_radius=quantities.spectral_radius(method.weight) if method.implicit else math.nan,
            lipschitz=quantities.lipschitz(method.weight) if method.implicit else math.nan,
        )
    return row


def sweep(
    points: Sequence[SweepPoint],
    *,
    csv_path: str | Path | None = None,
    executor: Executor | str | None = PROCESS,
    workers: int = DEFAULT_WORKERS,
    resume: bool = False,
    progress: bool | None = None,
    evaluate: Callable[[SweepPoint], dict[str, Any]] | None = None,
    first_singular: npt.ArrayLike | None = None,
    inverse: str = INVERSE,
    chunk_size: int = 4,
    checkpoint_seconds: float = CHECKPOINT_SECONDS,
    description: str = "sweep",
) -> list[dict[str, Any]]:
    """Run every point on :func:`clik_pin.study.sweep.run_sweep` with the schema :data:`SCHEMA`.

    Args:
        points: The grid, e.g. from :func:`grid`.
        csv_path: Write the rows here (atomically, at checkpoints and at the end).
        executor: ``"process"``, ``None`` (serial) or any :class:`~concurrent.futures.Executor`.
        workers: Processes of the default pool; 1 means serial.
        resume: Skip the points already in ``csv_path``.
        progress: Show a tqdm bar; by default only when stderr is a terminal.
        evaluate: ``evaluate(point) -> row``; default :func:`evaluate_point` with
            ``first_singular`` and ``inverse``.
        first_singular: Passed to :func:`evaluate_point` when ``evaluate`` is not given.
        inverse: Passed to :func:`evaluate_point` when ``evaluate`` is not given (checked here).
        chunk_size: Points per submitted task.
        checkpoint_seconds: Seconds between CSV rewrites.
        description: Label of the progress bar.

    Returns:
        The rows, in the order of ``points``.

    Raises:
        InvalidArgument: For a bad executor, worker count or chunk size.
        UnknownName: For an unknown inverse.
        ResultFileError: If ``resume`` finds a CSV that is not a sweep file.
    """
    make_inverse(inverse)  # fail here, not in every worker
    function = evaluate or functools.partial(evaluate_point, first_singular=first_singular, inverse=inverse)
    return run_sweep(
        points,
        function,
        SCHEMA,
        csv_path=csv_path,
        executor=executor,
        workers=workers,
        resume=resume,
        progress=progress,
        chunk_size=chunk_size,
        checkpoint_seconds=checkpoint_seconds,
        description=description,
    )


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write reproduction rows atomically (:func:`clik_pin.study.sweep.write_csv` with :data:`SCHEMA`)."""
    return write_schema_csv(rows, path, SCHEMA)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a reproduction sweep CSV back into typed rows.

    Raises:
        ResultFileError: If the file is missing or lacks the key columns.
    """
    return read_schema_csv(path, SCHEMA)
