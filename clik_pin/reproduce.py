"""``clik-pin paper``: reproduce Section 4 of the paper for both readings of eq. (51).

For each scenario (``paper``: eq. 51 as printed; ``paper-consistent``: the path's true
velocity) this writes into ``<out>/<scenario>/``:

- ``sweep.csv``: every run (Fig. 1 grid: EE, IE, ET, IT, α = 0..21 step 0.1; Fig. 2 grid:
  ϑ ∈ {0.1, 0.35, 0.5, 0.65, 0.9}, α = 0..20 step 0.1; fixed-point solver with the paper's
  M = ⌊5(1+α)⌋ iterations, eq. 52), columns :data:`clik_pin.analysis.sweep.COLUMNS`;
- ``fig1.csv`` / ``fig2.csv``: the rows behind each figure (same columns);
- ``fig1.png`` / ``fig2.png``: the figures;
- ``budget.csv``: IE and IT near their onsets with the iteration run to convergence
  (``tol:1e-12,cap:1000``), to tell a lost contraction from a too small budget M;
- ``margins.json`` (label → {onset, contraction, contraction_measured, theorem1, paper,
  ...}, see :func:`clik_pin.analysis.margins.margins`) and ``margins.md``;
- ``claims.json``: the claims' verdicts.

and into ``<out>/``: ``claims.md`` (both scenarios side by side), ``margins.md`` (both
tables) and ``summary.json`` (timings, grids, settings).

Other reports hook in through :data:`EXTRA_REPORTS`: callables
``report(out, executor, scenarios, quick)`` run after the paper's, with the output folder,
the executor (``None`` = serial), the scenarios and the quick flag. By default these are the
solver comparison and the replays of :mod:`clik_pin.paper_extras`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from clik_pin.analysis.claims import ScenarioData, check_claims, claims_markdown
from clik_pin.analysis.figures import FIG1_LABELS, FIG2_LABELS, gain_sweep_figure
from clik_pin.analysis.margins import margins, markdown_table, text_table
from clik_pin.analysis.sweep import PROCESS, alpha_grid, grid, process_pool, row_key, sweep, write_csv
from clik_pin.exceptions import InvalidArgument
from clik_pin.result import atomic_write

#: Default output folder.
DEFAULT_OUT = Path("results/paper")
#: Both readings of eq. (51).
SCENARIOS = ("paper", "paper-consistent")
#: Figure grids of the paper: Fig. 1 α = 0..21, Fig. 2 α = 0..20, step 0.1 [1/s].
FIG1_ALPHA = (0.0, 21.0, 0.1)
FIG2_ALPHA = (0.0, 20.0, 0.1)
FIG2_THETAS = (0.1, 0.35, 0.5, 0.65, 0.9)
#: Coarser grids for ``--quick`` (same ranges, step 0.5).
QUICK_STEP = 0.5
#: The converged-iteration check near the onsets: rule and local grids (start, stop, step).
BUDGET_RULE = "tol:1e-12,cap:1000"
BUDGET_GRIDS = {"ie": (8.6, 10.0, 0.2), "it": (17.6, 20.0, 0.2)}
#: Generalized inverse of the reproduction's runs (the library's default).
INVERSE = "minimum-norm"
#: Table order of the methods.
ORDER = ("ee", "ie", "et", "it", *(f"theta={theta:g}" for theta in FIG2_THETAS))

#: Extra reports run after the paper's: ``report(out_folder, executor_or_None, scenarios, quick)``.
ExtraReport = Callable[[Path, "Executor | None", Sequence[str], bool], None]
EXTRA_REPORTS: list[ExtraReport] = []


@dataclass(frozen=True)
class ScenarioReport:
    """What :func:`reproduce` computed for one scenario.

    Attributes:
        scenario: Scenario name.
        folder: Its output folder.
        margins: Margins table (label → entry).
        claims: Claim verdicts.
        runs: Number of sweep rows.
    """

    scenario: str
    folder: Path
    margins: dict[str, dict[str, Any]]
    claims: list[dict[str, str]]
    runs: int


def _write_text(path: Path, text: str) -> None:
    data = text.encode()
    atomic_write(path, lambda handle: handle.write(data), overwrite=True)


def _write_json(path: Path, value: Any) -> None:
    _write_text(path, json.dumps(value, indent=2, allow_nan=False, default=_json_default) + "\n")


def _json_default(value: Any) -> Any:
    return str(value)


def _clean(value: Any) -> Any:
    """JSON without NaN/inf: non-finite floats become ``None``."""
    if isinstance(value, float):
        return value if value == value and abs(value) != float("inf") else None
    if isinstance(value, dict):
        return {key: _clean(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(item) for item in value]
    return value


def paper_points(scenario: str, *, quick: bool = False) -> tuple[list[Any], list[Any]]:
    """The Fig. 1 and Fig. 2 grids of one scenario (paper's grids, or step 0.5 with ``quick``)."""
    step1 = QUICK_STEP if quick else FIG1_ALPHA[2]
    step2 = QUICK_STEP if quick else FIG2_ALPHA[2]
    fig1 = grid(("ee", "ie", "et", "it"), alpha_grid(FIG1_ALPHA[0], FIG1_ALPHA[1], step1), scenarios=[scenario])
    fig2 = grid(("theta",), alpha_grid(FIG2_ALPHA[0], FIG2_ALPHA[1], step2), thetas=FIG2_THETAS, scenarios=[scenario])
    return fig1, fig2


def figure_sweep(
    figure: str,
    scenario: str,
    out: str | Path,
    *,
    quick: bool = False,
    workers: int = 2,
    progress: bool | None = None,
) -> dict[str, dict[str, Any]]:
    """Run one figure's grid for one scenario alone and write ``<figure>.csv`` and ``<figure>.png``.

    Args:
        figure: ``"fig1"`` (EE, IE, ET, IT) or ``"fig2"`` (the ϑ-methods).
        scenario: Scenario name.
        out: Output folder.
        quick: α step 0.5 instead of 0.1.
        workers: Processes (1: serial).
        progress: Progress bar (default: when stderr is a terminal).

    Returns:
        The margins table of the figure's methods.

    Raises:
        InvalidArgument: For an unknown ``figure``.
    """
    fig1, fig2 = paper_points(scenario, quick=quick)
    choices = {"fig1": (fig1, FIG1_LABELS, "Fig. 1"), "fig2": (fig2, FIG2_LABELS, "Fig. 2")}
    if figure not in choices:
        raise InvalidArgument(f"figure must be 'fig1' or 'fig2', got {figure!r}")
    points, labels, name = choices[figure]
    folder = Path(out)
    rows = sweep(points, csv_path=folder / f"{figure}.csv", workers=workers, progress=progress, description=name)
    table = margins(rows)
    onsets = {label: entry["onset"] for label, entry in table.items()}
    gain_sweep_figure(rows, labels, folder / f"{figure}.png", title=f"{name}, scenario {scenario!r}", onsets=onsets)
    return table


def budget_points(scenario: str) -> list[Any]:
    """IE and IT near their onsets, iterated to convergence (:data:`BUDGET_RULE`)."""
    points = []
    for method, (start, stop, step) in BUDGET_GRIDS.items():
        points += grid((method,), alpha_grid(start, stop, step), scenarios=[scenario], iterations=[BUDGET_RULE])
    return points


def reproduce(
    out: str | Path = DEFAULT_OUT,
    *,
    scenarios: Sequence[str] = SCENARIOS,
    executor: Executor | str | None = PROCESS,
    workers: int = 2,
    quick: bool = False,
    resume: bool = False,
    progress: bool | None = None,
    budget: bool = True,
    inverse: str = INVERSE,
    extra_reports: Sequence[ExtraReport] | None = None,
    echo: Callable[[str], None] | None = print,
) -> list[ScenarioReport]:
    """Run the whole reproduction and write every file (module docstring).

    Args:
        out: Output folder (one subfolder per scenario).
        scenarios: Scenario names.
        executor: ``"process"`` (a pool of ``workers`` shared by all sweeps), ``None``
            (serial) or any :class:`~concurrent.futures.Executor`.
        workers: Processes of the default pool.
        quick: Coarse α grids (step 0.5) for a fast check; the figures then show fewer points.
        resume: Reuse rows already in the scenarios' ``sweep.csv``.
        progress: Progress bars (default: when stderr is a terminal).
        budget: Also run the converged-iteration check near IE's and IT's onsets.
        inverse: Inverse implementation of the runs (a key of :data:`clik_pin.inverse.INVERSES`).
        extra_reports: Reports to run after the paper's; :data:`EXTRA_REPORTS` by default.
        echo: Where to print the margins tables (``None``: silent).

    Returns:
        One report per scenario.
    """
    folder = Path(out)
    started = time.perf_counter()
    own_pool = None
    pool: Executor | str | None = executor
    if executor == PROCESS and workers > 1:
        pool = own_pool = process_pool(workers)
    elif executor == PROCESS:
        pool = None
    reports: list[ScenarioReport] = []
    timings: dict[str, float] = {}
    sweep_options: dict[str, Any] = {
        "executor": pool, "workers": workers, "resume": resume, "progress": progress, "inverse": inverse
    }
    try:
        for scenario in scenarios:
            scenario_started = time.perf_counter()
            target = folder / scenario
            fig1, fig2 = paper_points(scenario, quick=quick)
            rows = sweep(
                fig1 + fig2, csv_path=target / "sweep.csv", description=f"{scenario} Figs. 1-2", **sweep_options
            )
            keys1 = {point.key for point in fig1}
            rows1 = [row for row in rows if row_key(row) in keys1]
            rows2 = [row for row in rows if row_key(row) not in keys1]
            write_csv(rows1, target / "fig1.csv")
            write_csv(rows2, target / "fig2.csv")
            table = margins(rows)
            budget_table: dict[str, dict[str, Any]] = {}
            if budget:
                budget_rows = sweep(
                    budget_points(scenario),
                    csv_path=target / "budget.csv",
                    description=f"{scenario} converged iteration",
                    **sweep_options,
                )
                budget_table = margins(budget_rows)
                for label, entry in budget_table.items():
                    if label in table:
                        table[label]["onset_converged_iteration"] = entry["onset"]
            onsets = {label: entry["onset"] for label, entry in table.items()}
            title = f"scenario {scenario!r}"
            gain_sweep_figure(
                rows1, FIG1_LABELS, target / "fig1.png", title=f"Fig. 1 (EE, IE, ET, IT), {title}", onsets=onsets
            )
            gain_sweep_figure(
                rows2, FIG2_LABELS, target / "fig2.png", title=f"Fig. 2 (ϑ-method), {title}", onsets=onsets
            )
            claims = check_claims(ScenarioData(scenario, rows, table, budget_table))
            _write_json(target / "margins.json", _clean(table))
            _write_text(target / "margins.md", markdown_table(table, ORDER) + "\n")
            _write_json(target / "claims.json", _clean(claims))
            timings[scenario] = time.perf_counter() - scenario_started
            reports.append(ScenarioReport(scenario, target, table, claims, len(rows)))
        _write_text(
            folder / "claims.md", claims_markdown({report.scenario: report.claims for report in reports}) + "\n"
        )
        _write_text(
            folder / "margins.md",
            "\n\n".join(f"### `{report.scenario}`\n\n{markdown_table(report.margins, ORDER)}" for report in reports)
            + "\n",
        )
        hooks = EXTRA_REPORTS if extra_reports is None else extra_reports
        extras_started = time.perf_counter()
        for hook in hooks:
            hook(folder, pool if not isinstance(pool, str) else None, list(scenarios), quick)
        timings["extra_reports"] = time.perf_counter() - extras_started
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    total = time.perf_counter() - started
    _write_json(
        folder / "summary.json",
        {
            "scenarios": list(scenarios),
            "quick": quick,
            "workers": workers if executor == PROCESS else None,
            "inverse": inverse,
            "iterations": "paper (M = floor(5(1+alpha)), eq. 52)",
            "runs": {report.scenario: report.runs for report in reports},
            "seconds": {**{name: round(value, 2) for name, value in timings.items()}, "total": round(total, 2)},
        },
    )
    if echo is not None:
        for report in reports:
            echo(f"\nstability margins, scenario {report.scenario!r} (α [1/s]; '> x': none up to x):")
            echo(text_table(report.margins, ORDER))
        echo(f"\nwrote {folder}/ in {total:.1f} s")
    return reports


def _register_default_reports() -> None:
    from clik_pin.paper_extras import replay_reports, solver_reports

    EXTRA_REPORTS.extend([solver_reports, replay_reports])


_register_default_reports()
