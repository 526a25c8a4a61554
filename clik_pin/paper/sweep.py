"""The reproduction's sweeps: points on the paper's scenarios, each summarised as one CSV row.

A :class:`SweepPoint` is (method, ϑ, α, scenario, solver, iteration rule, inverse), usually
built with :func:`grid`. :func:`sweep` runs the points through the studies' one evaluator,
:func:`clik_pin.study.points.evaluate_point` (one run of the named scenario as a study problem,
:func:`clik_pin.paper.scenarios.scenario_problem`), on the engine of :mod:`clik_pin.study.sweep`
(any ``concurrent.futures.Executor``, atomic CSV checkpoints, resume). What is the
reproduction's own is data, :data:`LAYOUT`: its columns (:data:`COLUMN_TYPES`), the error split
into the path directions of :mod:`clik_pin.paper.decomposition` as an extra summary, Theorem 1's
η, ν and ‖Δθ‖∞ for explicit methods too, and errors that propagate (its scenarios must run).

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
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import IterationRule, get_method
from clik_pin.inverse import make_inverse
from clik_pin.paper.constants import INVERSE
from clik_pin.paper.decomposition import Decomposition, decompose, path_basis
from clik_pin.paper.scenarios import get_scenario, scenario_problem
from clik_pin.study.points import Built, Problem, RowLayout, build_problem, evaluate_point
from clik_pin.study.sweep import CHECKPOINT_SECONDS, DEFAULT_WORKERS, PROCESS, Schema, number_key, run_sweep
from clik_pin.study.sweep import read_csv as read_schema_csv
from clik_pin.study.sweep import write_csv as write_schema_csv
from clik_pin.validation import as_vector

__all__ = [
    "COLUMNS", "COLUMN_TYPES", "KEY_COLUMNS", "LAYOUT", "NOT_USED", "SCHEMA", "SweepPoint", "evaluate_point", "grid",
    "read_csv", "row_key", "sweep", "write_csv",
]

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
    "seconds": float,  # wall time of the point: its run and its summaries [s]
}
#: The schema of the reproduction's sweep CSVs: :data:`COLUMN_TYPES`, keyed by :data:`KEY_COLUMNS`.
KEY_COLUMNS = ("scenario", "method", "theta", "alpha", "solver", "iterations")
SCHEMA = Schema(COLUMN_TYPES, KEY_COLUMNS)
#: Column names, in file order.
COLUMNS: tuple[str, ...] = SCHEMA.columns


@functools.lru_cache(maxsize=16)
def _scenario_problem(name: str, inverse: str) -> Problem:
    """The scenario ``name`` on its own robot as a study problem, with the inverse ``inverse``."""
    return scenario_problem(name, get_scenario(name).robot, inverse=inverse)


@functools.lru_cache(maxsize=16)
def _path_basis(problem: Problem, first_singular: tuple[float, ...] | None) -> tuple[npt.NDArray[np.float64], int]:
    """The path basis of the whole of ``problem``'s path, and its first moving row (once per process)."""
    directions = build_problem(problem).path.dx_d
    moving = np.flatnonzero(np.linalg.norm(directions, axis=1) > 0)
    return path_basis(directions, first_singular), int(moving[0]) if moving.size else len(directions)


def decomposition_columns(point: SweepPoint, result: Any, built: Built) -> dict[str, float]:
    """The error of a run split into the path directions: ``max_*`` and ``log10_*`` of reg, sin1, sin2.

    :func:`clik_pin.paper.decomposition.decompose` on the path's Δx_d, with the path's basis
    built once per process: the basis of the first K+1 rows is the first K+1 rows of the whole
    path's (each row depends on the rows before it only).
    """
    basis, first_moving = _path_basis(point.problem, point.first_singular)
    rows = result.error.shape[0]
    if result.error.ndim != 2 or result.error.shape[1] != 3 or rows > basis.shape[0] or rows <= first_moving:
        return decompose(result, built.path.dx_d, point.first_singular).as_dict()  # its checks and messages
    head = basis[:rows]
    errors = np.asarray(result.error, dtype=float)
    return Decomposition(basis=head, components=np.einsum("kij,kj->ki", head, errors)).as_dict()


#: The reproduction's rows: :data:`SCHEMA`, ``steps`` = K (the steps done), the decomposition,
#: and a run that raises stops the sweep (see :class:`clik_pin.study.points.RowLayout`).
LAYOUT = RowLayout(SCHEMA, sources=(("steps", "steps_done"),), failures="raise",
                   summaries=(decomposition_columns,))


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
        inverse: Name of the generalized inverse (:func:`clik_pin.inverse.make_inverse`).
        first_singular: Reference vector of the first singular direction, shape (3,) (see
            :mod:`clik_pin.paper.decomposition`); world z by default.
    """

    method: str
    alpha: float
    theta: float | None = None
    scenario: str = "paper"
    solver: str = "fixed-point"
    iterations: str = "paper"
    inverse: str = INVERSE
    first_singular: tuple[float, ...] | None = None

    #: The reproduction's rows (:data:`LAYOUT`).
    layout: ClassVar[RowLayout] = LAYOUT

    @property
    def label(self) -> str:
        """``"it"``, ``"theta=0.65"`` ...: the method as tables and legends name it."""
        return get_method(self.method, self.theta).label

    @functools.cached_property
    def key(self) -> tuple[str, ...]:
        """The point's identity in a CSV: scenario, method, ϑ, α, solver, iterations as text (computed once)."""
        return SCHEMA.key({name: getattr(self, name) for name in KEY_COLUMNS})

    @property
    def problem(self) -> Problem:
        """The scenario as a study problem (robot, frame, task, path, θ[0], inverse; no joint limits)."""
        return _scenario_problem(self.scenario, self.inverse)

    def fields(self) -> dict[str, Any]:
        """The point's own columns."""
        return {
            "scenario": self.scenario,
            "method": self.method,
            "label": self.label,
            "theta": self.theta,
            "alpha": self.alpha,
            "solver": self.solver,
            "iterations": self.iterations,
            "inverse": self.inverse,
        }

    def work_key(self) -> tuple[object, ...]:
        """What the run computes: points with equal work keys give the same trajectory."""
        method = get_method(self.method, self.theta)
        return (self.scenario, method.weight, method.implicit, number_key(self.alpha), self.solver, self.iterations,
                self.inverse, self.first_singular)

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
    inverse: str = INVERSE,
    first_singular: npt.ArrayLike | None = None,
) -> list[SweepPoint]:
    """The full grid of points (methods × ϑ × α × scenarios × solvers × iteration rules).

    ``"theta"`` expands over ``thetas``; explicit methods (ee, et) get one point per
    (α, scenario), with solver and iterations ``"-"``. Every point runs with the inverse
    ``inverse`` and decomposes its error with ``first_singular`` (see :class:`SweepPoint`).

    Raises:
        InvalidArgument: If ``"theta"`` is asked for without ``thetas``, or a name, ϑ or
            ``first_singular`` is invalid.
        UnknownName: For an unknown scenario or inverse (or one that needs more than a name).
    """
    make_inverse(inverse)  # fail here, not in every worker
    reference = None
    if first_singular is not None:
        reference = tuple(float(v) for v in as_vector(first_singular, "first_singular", 3))
        if not any(reference):
            raise InvalidArgument("first_singular must be a non-zero vector, e.g. (0, 0, 1)")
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
                            point = SweepPoint(method, alpha, theta, scenario, solver, rule, inverse, reference)
                            if point.key not in seen:
                                seen.add(point.key)
                                points.append(point)
    return points


def sweep(
    points: Sequence[SweepPoint],
    *,
    csv_path: str | Path | None = None,
    executor: Executor | str | None = PROCESS,
    workers: int = DEFAULT_WORKERS,
    resume: bool = False,
    progress: bool | None = None,
    evaluate: Callable[[SweepPoint], dict[str, Any]] | None = None,
    chunk_size: int | None = None,
    checkpoint_seconds: float = CHECKPOINT_SECONDS,
    description: str = "sweep",
    known: Sequence[dict[str, Any]] = (),
) -> list[dict[str, Any]]:
    """Run every point on :func:`clik_pin.study.sweep.run_sweep` with the schema :data:`SCHEMA`.

    Args:
        points: The grid, e.g. from :func:`grid`.
        csv_path: Write the rows here (atomically, at checkpoints and at the end).
        executor: ``"process"``, ``None`` (serial) or any :class:`~concurrent.futures.Executor`.
        workers: Processes of the default pool; 1 means serial.
        resume: Skip the points already in ``csv_path``.
        progress: Show a tqdm bar; by default only when stderr is a terminal.
        evaluate: ``evaluate(point) -> row``; default :func:`evaluate_point` (the points carry
            their inverse and decomposition reference, see :func:`grid`).
        chunk_size: Points per submitted task; ``None``: the engine's default, about
            :data:`~clik_pin.study.sweep.AUTO_CHUNKS` tasks per sweep (fewer round trips to the
            workers than a few points per task, the runs still sorted most expensive first).
        checkpoint_seconds: Seconds between CSV rewrites.
        description: Label of the progress bar.
        known: Rows already computed (another sweep's), used for the points they key instead of
            running those again (see :func:`clik_pin.study.sweep.run_sweep`).

    Returns:
        The rows, in the order of ``points``.

    Raises:
        InvalidArgument: For a bad executor, worker count or chunk size.
        ResultFileError: If ``resume`` finds a CSV that is not a sweep file.
    """
    return run_sweep(
        points,
        evaluate or evaluate_point,
        SCHEMA,
        csv_path=csv_path,
        executor=executor,
        workers=workers,
        resume=resume,
        progress=progress,
        chunk_size=chunk_size,
        checkpoint_seconds=checkpoint_seconds,
        description=description,
        known=known,
    )


#: The columns of Theorem 1's quantities, NaN (``theorem1_holds``: empty) in a row made with ``bound=False``.
BOUND_COLUMNS = ("eta", "nu", "dtheta_next", "theorem1_bound", "theorem1_holds", "spectral_radius", "lipschitz")


def without_bound(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` as :func:`evaluate_point` makes it with ``bound=False``: the same run, no Theorem 1 columns."""
    return {**row, **{name: None if name == "theorem1_holds" else math.nan for name in BOUND_COLUMNS}}


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write reproduction rows atomically (:func:`clik_pin.study.sweep.write_csv` with :data:`SCHEMA`)."""
    return write_schema_csv(rows, path, SCHEMA)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a reproduction sweep CSV back into typed rows.

    Raises:
        ResultFileError: If the file is missing or lacks the key columns.
    """
    return read_schema_csv(path, SCHEMA)
