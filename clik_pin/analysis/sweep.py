"""The sweep engine: many independent CLIK runs over a grid, in parallel, into one CSV.

A sweep is a list of :class:`SweepPoint` (method, ϑ, α, scenario, solver, iteration rule),
usually built with :func:`grid`. :func:`sweep` runs each point through an ``evaluate``
function (default :func:`evaluate_point`: one run of :func:`clik_pin.run` on the named
scenario, summarised into one row of :data:`COLUMNS`) on any
:class:`concurrent.futures.Executor`, shows a tqdm progress bar, and writes the rows to a CSV.

Example:
    .. code-block:: python

        from clik_pin.analysis.sweep import alpha_grid, grid, sweep

        points = grid(["ee", "it", "theta"], alpha_grid(0, 20, 0.1), thetas=[0.35, 0.65],
                      scenarios=["paper"], iterations=["paper"])
        rows = sweep(points, csv_path="out/sweep.csv", workers=2, resume=True)
        # rows: list of dicts with the keys of COLUMNS (plus any extra keys of `evaluate`)

Execution:
    - ``executor="process"`` (default): a :class:`~concurrent.futures.ProcessPoolExecutor`
      with ``workers`` processes, created and shut down by :func:`sweep` (its workers ignore
      SIGINT, so Ctrl-C reaches only the parent); ``workers=1`` runs serially instead.
    - ``executor=None``: serially, in this process (for tests and debugging).
    - Any :class:`~concurrent.futures.Executor` instance (a thread pool, Dask's
      ``client.get_executor()``, Ray's, MPI's ...): used as given and not shut down. The
      ``evaluate`` function and the points must then be picklable, which the defaults are.

Files:
    The CSV has one row per point, in the order of ``points`` (rows of a resumed file that
    are not in ``points`` are kept after them). It is rewritten atomically (temporary file +
    rename) at checkpoints every ``checkpoint_seconds``, at the end, and when the sweep is
    interrupted (Ctrl-C keeps the finished rows, then re-raises ``KeyboardInterrupt``). With
    ``resume=True`` the rows already in the CSV are read (:func:`read_csv`) and their points
    are not run again; a point's identity is :attr:`SweepPoint.key`.

Work sharing:
    Points that compute the same thing run once: ϑ = ½ is the implicit trapezoid and ϑ = 1
    implicit Euler (same weight, same solver), and explicit methods ignore the solver and
    the iteration rule (recorded as ``"-"``). Each point still gets its own row.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from clik_pin.analysis.decomposition import DIRECTIONS, decompose, safe_log10
from clik_pin.analysis.theorem1 import run_bound
from clik_pin.exceptions import InvalidArgument, ResultFileError
from clik_pin.integrators import IterationRule, get_method
from clik_pin.law import ClikLaw
from clik_pin.result import atomic_write
from clik_pin.robot import load_robot
from clik_pin.scenarios import get_scenario
from clik_pin.simulate import run
from clik_pin.tasks import make_task
from clik_pin.validation import non_negative, positive

#: Solver and iteration fields of explicit methods, which use neither.
NOT_USED = "-"
#: Default number of worker processes.
DEFAULT_WORKERS = 2
#: Default seconds between atomic rewrites of the CSV.
CHECKPOINT_SECONDS = 5.0  # [s]
#: Sentinel for "make a process pool" (the default ``executor``).
PROCESS = "process"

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
    "seconds": float,  # wall time of the run [s]
}
#: Column names, in file order.
COLUMNS: tuple[str, ...] = tuple(COLUMN_TYPES)
#: Columns that identify a point (its :attr:`SweepPoint.key`).
KEY_COLUMNS = ("scenario", "method", "theta", "alpha", "solver", "iterations")


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        method: ``"ee"``, ``"ie"``, ``"et"``, ``"it"`` or ``"theta"``.
        alpha: Feedback gain α ≥ 0 [1/s].
        theta: ϑ for ``method="theta"``, else ``None``.
        scenario: Scenario name (see :data:`clik_pin.scenarios.SCENARIOS`).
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
        return (self.scenario, self.method, _number_key(self.theta), _number_key(self.alpha), self.solver, self.iterations)

    def work_key(self) -> tuple[object, ...]:
        """What the run computes: points with equal work keys give the same trajectory."""
        method = get_method(self.method, self.theta)
        return (self.scenario, method.weight, method.implicit, _number_key(self.alpha), self.solver, self.iterations)

    def cost(self) -> float:
        """A rough relative cost (kinematics passes per step) for scheduling."""
        method = get_method(self.method, self.theta)
        if not method.implicit:
            return 1.0
        return 1.0 + IterationRule.parse(self.iterations).budget(self.alpha)[0]


def _number_key(value: float | None) -> str:
    return "" if value is None else f"{float(value):.10g}"


def alpha_grid(start: float, stop: float, step: float) -> list[float]:
    """start, start+step, …, stop (inclusive), rounded to 10 decimals so 0.1 steps print cleanly.

    Raises:
        InvalidArgument: If ``step`` ≤ 0, ``start`` < 0 or ``stop`` < ``start``.
    """
    step = positive(step, "alpha step", " [1/s]")
    start = non_negative(start, "alpha start", " [1/s]")
    if stop < start:
        raise InvalidArgument(f"alpha stop must be >= start, got start={start:g}, stop={stop:g}")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [round(start + i * step, 10) for i in range(count)]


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
                get_scenario(scenario)
                for solver in solver_list if implicit else [NOT_USED]:
                    for rule in rule_list if implicit else [NOT_USED]:
                        for alpha in alpha_list:
                            point = SweepPoint(method, alpha, theta, scenario, solver, rule)
                            if point.key not in seen:
                                seen.add(point.key)
                                points.append(point)
    return points


@functools.lru_cache(maxsize=8)
def _scenario_context(name: str) -> tuple[Any, Any, Any]:
    """The scenario, its loaded robot and its task, once per process."""
    scenario = get_scenario(name)
    robot = load_robot(scenario.robot)
    task = make_task(scenario.task, robot.model, scenario.frame)
    return scenario, robot, task


def evaluate_point(point: SweepPoint, first_singular: npt.ArrayLike | None = None, bound: bool = True) -> dict[str, Any]:
    """Run one point and summarise it as a row of :data:`COLUMNS`.

    The run uses ``on_singular="stop"``: a run that blows up or meets a singular Jacobian is
    kept and marked ``diverged``.

    Args:
        point: What to run.
        first_singular: Reference vector of the first singular direction (see
            :mod:`clik_pin.analysis.decomposition`); world z by default.
        bound: Also evaluate Theorem 1's quantities and the exact contraction along the run
            (about 30 kinematic Hessians; NaN columns when false).

    Returns:
        The row.
    """
    scenario, robot, task = _scenario_context(point.scenario)
    method = get_method(point.method, point.theta)
    solver = point.solver if method.implicit else "fixed-point"
    rule = point.iterations if method.implicit else "paper"
    started = time.perf_counter()
    result = run(
        robot, scenario.frame, scenario.path, scenario.q0,
        method=point.method, theta=point.theta, alpha=point.alpha, task=task,
        solver=solver, iterations=rule, on_singular="stop",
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
        "seconds": seconds,
    }
    nan_columns = ("eta", "nu", "dtheta_next", "theorem1_bound", "spectral_radius", "lipschitz")
    row.update({name: math.nan for name in nan_columns}, theorem1_holds=None)
    if bound:
        law = ClikLaw(task, scenario.path, point.alpha)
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


def _evaluate_chunk(evaluate: Callable[[SweepPoint], dict[str, Any]], points: Sequence[SweepPoint]) -> list[dict[str, Any]]:
    return [evaluate(point) for point in points]


def _ignore_sigint() -> None:  # pragma: no cover - runs in worker processes
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
    chunk_size: int = 4,
    checkpoint_seconds: float = CHECKPOINT_SECONDS,
    description: str = "sweep",
) -> list[dict[str, Any]]:
    """Run every point (see the module docstring for execution, files and resume).

    Args:
        points: The grid, e.g. from :func:`grid`.
        csv_path: Write the rows here (atomically, at checkpoints and at the end); ``None``
            keeps them in memory only.
        executor: ``"process"`` (a process pool of ``workers``), ``None`` (serial, in
            process) or any :class:`~concurrent.futures.Executor`.
        workers: Processes of the default pool; 1 means serial.
        resume: Read ``csv_path`` if it exists and skip the points it already holds.
        progress: Show a tqdm bar; by default only when stderr is a terminal.
        evaluate: ``evaluate(point) -> row``; default :func:`evaluate_point` with
            ``first_singular``. Must be picklable for process or cluster executors.
        first_singular: Passed to :func:`evaluate_point` when ``evaluate`` is not given.
        chunk_size: Points per submitted task (fewer, larger tasks cut executor overhead).
        checkpoint_seconds: Seconds between CSV rewrites.
        description: Label of the progress bar.

    Returns:
        The rows, in the order of ``points`` (resumed rows not in ``points`` follow).

    Raises:
        InvalidArgument: For a bad ``executor``, ``workers`` or ``chunk_size``.
        ResultFileError: If ``resume`` finds a CSV that is not a sweep file.
        KeyboardInterrupt: After writing the finished rows, if interrupted.
    """
    from tqdm import tqdm

    if isinstance(executor, str) and executor != PROCESS:
        raise InvalidArgument(f"executor must be 'process', None or a concurrent.futures.Executor, got {executor!r}")
    if workers < 1 or chunk_size < 1:
        raise InvalidArgument(f"workers and chunk_size must be >= 1, got {workers} and {chunk_size}")
    function = evaluate or functools.partial(evaluate_point, first_singular=first_singular)
    target = Path(csv_path) if csv_path is not None else None

    done: dict[tuple[str, ...], dict[str, Any]] = {}
    if resume and target is not None and target.exists():
        for row in read_csv(target):
            done[row_key(row)] = row
    wanted = [point for point in points if point.key not in done]

    # One run per work key; each point gets a copy of the row with its own method fields.
    by_work: dict[tuple[object, ...], list[SweepPoint]] = {}
    for point in wanted:
        by_work.setdefault(point.work_key(), []).append(point)
    leaders = sorted((group[0] for group in by_work.values()), key=lambda point: -point.cost())
    chunks = [leaders[i : i + chunk_size] for i in range(0, len(leaders), chunk_size)]

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=len(wanted), desc=description, disable=not show, unit="run", dynamic_ncols=True)
    last_write = time.monotonic()

    def accept(rows: list[dict[str, Any]], chunk: Sequence[SweepPoint]) -> None:
        nonlocal last_write
        for leader, row in zip(chunk, rows):
            for point in by_work[leader.work_key()]:
                copy = dict(row)
                copy.update(method=point.method, theta=point.theta, label=point.label)
                done[point.key] = copy
                bar.update(1)
        if target is not None and time.monotonic() - last_write >= checkpoint_seconds:
            write_csv(_ordered(points, done), target)
            last_write = time.monotonic()

    own_pool = None
    pool: Executor | None
    if executor == PROCESS:
        pool = own_pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint) if workers > 1 and len(chunks) > 1 else None
    else:
        pool = executor  # type: ignore[assignment]
    try:
        if pool is None:
            for chunk in chunks:
                accept(_evaluate_chunk(function, chunk), chunk)
        else:
            futures: dict[Future[list[dict[str, Any]]], list[SweepPoint]] = {
                pool.submit(_evaluate_chunk, function, chunk): chunk for chunk in chunks
            }
            for future in as_completed(futures):
                accept(future.result(), futures[future])
    except BaseException:
        if own_pool is not None:
            own_pool.shutdown(wait=False, cancel_futures=True)
            own_pool = None
        if target is not None:
            write_csv(_ordered(points, done), target)
        bar.close()
        raise
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    bar.close()
    rows = _ordered(points, done)
    if target is not None:
        write_csv(rows, target)
    return rows


def _ordered(points: Sequence[SweepPoint], done: dict[tuple[str, ...], dict[str, Any]]) -> list[dict[str, Any]]:
    keys = [point.key for point in points if point.key in done]
    inside = set(keys)
    return [done[key] for key in keys] + [row for key, row in done.items() if key not in inside]


def row_key(row: dict[str, Any]) -> tuple[str, ...]:
    """The :attr:`SweepPoint.key` of a row."""
    return (
        str(row["scenario"]),
        str(row["method"]),
        _number_key(row.get("theta")),
        _number_key(row["alpha"]),
        str(row["solver"]),
        str(row["iterations"]),
    )


def point_of(row: dict[str, Any]) -> SweepPoint:
    """The point a row was computed for."""
    return SweepPoint(row["method"], float(row["alpha"]), row.get("theta"), row["scenario"], row["solver"], row["iterations"])


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def _parse(text: str, kind: type) -> Any:
    if text == "":
        return None if kind is not str else ""
    if kind is bool:
        return text == "true"
    if kind is int:
        return int(text)
    if kind is float:
        return float(text)
    return text


def csv_text(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV text: :data:`COLUMNS` first, then any extra keys in order of appearance."""
    names = list(COLUMNS)
    for row in rows:
        names.extend(name for name in row if name not in names)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        writer.writerow([_format(row.get(name)) for name in names])
    return buffer.getvalue()


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Write rows atomically (temporary file + rename), replacing ``path``.

    Raises:
        OutputError: If the folder cannot be written.
    """
    data = csv_text(rows).encode()
    return atomic_write(Path(path), lambda handle: handle.write(data), overwrite=True)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a sweep CSV back into typed rows (floats, ints, bools; empty cells as ``None``).

    Raises:
        ResultFileError: If the file is missing or lacks the key columns.
    """
    source = Path(path)
    try:
        text = source.read_text()
    except OSError as error:
        raise ResultFileError(f"cannot read sweep file {str(source)!r} ({error.strerror}); give a CSV written by a sweep") from None
    reader = csv.DictReader(io.StringIO(text))
    missing = [name for name in KEY_COLUMNS if name not in (reader.fieldnames or [])]
    if missing:
        raise ResultFileError(f"{str(source)!r} is not a sweep CSV (missing columns {missing}); delete it or drop --resume")
    return [{name: _parse(value or "", COLUMN_TYPES.get(name, str)) for name, value in row.items()} for row in reader]


__all__ = [
    "COLUMNS",
    "COLUMN_TYPES",
    "DIRECTIONS",
    "SweepPoint",
    "alpha_grid",
    "csv_text",
    "evaluate_point",
    "grid",
    "point_of",
    "read_csv",
    "row_key",
    "safe_log10",
    "sweep",
    "write_csv",
]
