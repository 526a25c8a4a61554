"""Stability margins on any arm by bisection on α: a coarse grid brackets, bisection narrows.

For each method and criterion (the onset of :mod:`clik_pin.study.stability`; the contraction
margin, max_k ρ(∂φ/∂θ[k+1]) ≥ 1; the measured contraction, max ratio of alterations ≥ 1;
Theorem 1's condition failing along the run) the margin is the smallest α at which the
criterion fails, as in :mod:`clik_pin.study.margins`, but found in two stages:

1. a coarse grid α = 0, Δ, 2Δ, … up to ``alpha_max`` (one sweep, on any executor) finds the
   first failing grid value α_j, so the margin lies in (α_{j−1}, α_j];
2. bisection halves that bracket until it is at most ``resolution`` wide; every round runs the
   midpoints of all methods and criteria together (one batch on the executor).

The result is the upper end of the final bracket (a gain at which the criterion was seen to
fail), so it is the grid margin of a grid of step ``resolution``, up to the criterion's
non-monotonicity inside the first bracket. For the onset the "best error at a smaller gain"
is taken over every gain run so far below the midpoint (coarse and bisection points alike).
``None``: the criterion never failed up to ``alpha_max``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace
from typing import Any

from clik_pin.exceptions import ClikError, InvalidArgument
from clik_pin.integrators import get_method
from clik_pin.study.margins import margin_le
from clik_pin.study.points import StudyPoint, evaluate_point
from clik_pin.study.stability import CRITERION_FAILS, ONSET_FACTOR
from clik_pin.study.sweep import alpha_grid

Row = dict[str, Any]
#: Criteria searched for implicit methods; explicit methods have the onset only.
CRITERIA = ("onset", "contraction", "contraction_measured", "theorem1")


@dataclass
class _Search:
    """One criterion of one method: its runs so far and its bracket."""

    label: str
    criterion: str
    runs: dict[float, Row] = field(default_factory=dict)
    low: float | None = None  # largest gain known not to fail
    high: float | None = None  # smallest gain known to fail

    def fails(self, row: Row, factor: float) -> bool:
        if self.criterion != "onset":
            return CRITERION_FAILS[self.criterion](row)
        alpha = float(row["alpha"])
        below = [float(other["max_error_norm"]) for a, other in self.runs.items() if a < alpha]
        value = float(row["max_error_norm"])
        return bool(row["diverged"]) or not math.isfinite(value) or (bool(below) and value > factor * min(below))

    def bracket(self, factor: float) -> None:
        """The first failing coarse gain, scanning up (the rule of :mod:`clik_pin.study.stability`)."""
        for alpha in sorted(self.runs):
            if self.fails(self.runs[alpha], factor):
                self.high = alpha
                return
            self.low = alpha

    def midpoint(self, resolution: float) -> float | None:
        """The next gain to run, or ``None`` once the bracket is ``resolution`` wide or no float lies inside it."""
        low, high = self.low, self.high
        if high is None or low is None or high - low <= resolution * (1 + 1e-9):
            return None
        middle = 0.5 * (low + high)
        rounded = round(middle, 12)  # clean gains in the CSV while the bracket is wider than 1e-12
        if low < rounded < high:
            return rounded
        return middle if low < middle < high else None  # the bracket is down to the float spacing


def find_margins(
    points: Sequence[StudyPoint],
    *,
    alpha_max: float,
    coarse_step: float,
    resolution: float,
    executor: Executor | None = None,
    factor: float = ONSET_FACTOR,
    evaluate: Callable[[StudyPoint], Row] = evaluate_point,
    coarse_rows: Iterable[Row] | None = None,
) -> tuple[dict[str, dict[str, Any]], list[Row]]:
    """The margins of each method of ``points`` by coarse grid and bisection (module docstring).

    Args:
        points: One point per method (its α is ignored): the problem, method, ϑ, solver and rule.
        alpha_max: End of the coarse grid [1/s].
        coarse_step: Its step Δ [1/s].
        resolution: Width of the final brackets [1/s].
        executor: Where to run the batches (``None``: serially).
        factor: The onset factor F.
        evaluate: ``evaluate(point) -> row`` (default :func:`evaluate_point`).
        coarse_rows: Rows of the coarse grid already computed (e.g. by a sweep with resume).

    Returns:
        ``(table, rows)``: per label ``{"onset", "contraction", "contraction_measured",
        "theorem1", "<criterion>_bracket", "implicit", "alpha_max", "resolution",
        "theorem1_le_contraction"}`` and every row that was run.

    Raises:
        InvalidArgument: For a bound that is not finite, a resolution not below the coarse step,
            a coarse grid of too many points, or no points.
        ClikError: If no run of a method's coarse grid was valid (every row an ``error``): such
            a method has no margin.
    """
    from clik_pin.validation import positive

    if not points:
        raise InvalidArgument("no methods to search: give at least one method")
    positive(alpha_max, "--alpha-max", " [1/s]")
    positive(coarse_step, "--coarse-step", " [1/s]")
    positive(resolution, "--resolution", " [1/s]")
    if not 0 < resolution < coarse_step:
        raise InvalidArgument(
            f"the resolution must be > 0 and below the coarse step, got {resolution:g} and {coarse_step:g}"
        )
    by_label = {point.label: point for point in points}
    grid = alpha_grid(0.0, alpha_max, coarse_step)
    known: dict[tuple[str, float], Row] = {}
    for row in coarse_rows or ():
        known[(str(row["label"]), float(row["alpha"]))] = row
    todo = [(label, alpha) for label in by_label for alpha in grid if (label, alpha) not in known]
    known.update(_run_batch(by_label, todo, executor, evaluate))
    for label in by_label:
        coarse = [known[(label, alpha)] for alpha in grid]
        if all(row.get("verdict") == "error" for row in coarse):
            raise ClikError(
                f"no run of method {label} was valid ({len(coarse)} gains from 0 to {grid[-1]:g}, all errors), "
                f"so it has no margin; e.g.: {coarse[0].get('stop_reason')}"
            )

    searches: list[_Search] = []
    for label, point in by_label.items():
        implicit = get_method(point.method, point.theta).implicit
        for criterion in CRITERIA if implicit else ("onset",):
            search = _Search(label, criterion, {alpha: known[(label, alpha)] for alpha in grid})
            search.bracket(factor)
            searches.append(search)
    while True:
        wanted = {(search.label, mid) for search in searches if (mid := search.midpoint(resolution)) is not None}
        if not wanted:
            break
        known.update(_run_batch(by_label, [key for key in wanted if key not in known], executor, evaluate))
        for search in searches:
            mid = search.midpoint(resolution)
            if mid is None:
                continue
            row = known[(search.label, mid)]
            if search.fails(row, factor):
                search.high = mid
            else:
                search.low = mid
            search.runs[mid] = row
    return _table(by_label, searches, alpha_max, resolution), list(known.values())


def _run_batch(
    by_label: dict[str, StudyPoint],
    keys: Sequence[tuple[str, float]],
    executor: Executor | None,
    evaluate: Callable[[StudyPoint], Row],
) -> dict[tuple[str, float], Row]:
    points = [replace(by_label[label], alpha=alpha) for label, alpha in keys]
    rows = list(executor.map(evaluate, points)) if executor is not None else [evaluate(point) for point in points]
    return dict(zip(keys, rows, strict=True))


def _table(
    by_label: dict[str, StudyPoint], searches: Sequence[_Search], alpha_max: float, resolution: float
) -> dict[str, dict[str, Any]]:
    table: dict[str, dict[str, Any]] = {}
    for label, point in by_label.items():
        entry: dict[str, Any] = {name: None for name in CRITERIA}
        entry.update(implicit=False, alpha_max=alpha_max, resolution=resolution, method=point.method,
                     theta=point.theta, solver=point.solver, iterations=point.iterations)
        for search in (s for s in searches if s.label == label):
            entry[search.criterion] = search.high
            entry[f"{search.criterion}_bracket"] = [search.low, search.high] if search.high is not None else None
            entry["implicit"] = entry["implicit"] or search.criterion != "onset"
        entry["runs"] = len({alpha for s in searches if s.label == label for alpha in s.runs})
        if entry["implicit"]:
            entry["theorem1_le_contraction"] = margin_le(entry["theorem1"], entry["contraction"])
        table[label] = entry
    return table
