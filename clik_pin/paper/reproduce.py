"""``clik-pin paper``: reproduce Section 4 of the paper for both readings of eq. (51).

For each scenario (``paper``: eq. 51 as printed; ``paper-consistent``: the path's true
velocity) this writes into ``<out>/<scenario>/``:

- ``sweep.csv``: every run (Fig. 1 grid: EE, IE, ET, IT, α = 0..21 step 0.1; Fig. 2 grid:
  ϑ ∈ {0.1, 0.35, 0.5, 0.65, 0.9}, α = 0..20 step 0.1; fixed-point solver with the paper's
  M = ⌊5(1+α)⌋ iterations, eq. 52), columns :data:`clik_pin.paper.sweep.COLUMNS`;
- ``fig1.csv`` / ``fig2.csv``: the rows behind each figure (same columns);
- ``fig1.png`` / ``fig2.png``: the figures;
- ``budget.csv``: IE and IT near their onsets with the iteration run to convergence
  (``tol:1e-12,cap:1000``), to tell a lost contraction from a too small budget M;
- ``margins.json`` (label → {onset, contraction, contraction_measured, theorem1, paper,
  ...}, see :func:`clik_pin.paper.margins.margins`) and ``margins.md``;
- ``claims.json``: the claims' verdicts.

and into ``<out>/``: ``claims.md`` (both scenarios side by side), ``margins.md`` (both
tables) and ``summary.json`` (timings, grids, settings).

With ``solver_report=True`` (default) each scenario also gets ``<out>/<scenario>/solvers/``
(Fig. 1 per implicit solver and the log-α sweep, :mod:`clik_pin.paper.solvers`), and with
``replays=True`` (default) ``<out>/replays/`` holds standalone HTML replays of a few telling
runs (:mod:`clik_pin.paper.replays`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clik_pin.exceptions import InvalidArgument
from clik_pin.files import write_json, write_text
from clik_pin.paper.claims import ScenarioData, check_claims, claims_markdown
from clik_pin.paper.constants import (
    BUDGET_GRIDS,
    BUDGET_RULE,
    FIG1_ALPHA,
    FIG1_METHODS,
    FIG2_ALPHA,
    FIG2_LABELS,
    FIG2_THETAS,
    INVERSE,
    ORDER,
    QUICK_STEP,
    SCENARIO_NAMES,
)
from clik_pin.paper.figures import draw_on, gain_sweep_figure
from clik_pin.paper.margins import margins, markdown_table, text_table
from clik_pin.paper.sweep import SweepPoint, grid, row_key, sweep, write_csv
from clik_pin.study.sweep import PROCESS, alpha_grid, process_pool

#: Default output folder.
DEFAULT_OUT = Path("results/paper")


@dataclass(frozen=True)
class ScenarioReport:
    """What :func:`reproduce` computed for one scenario.

    Attributes:
        scenario: Scenario name.
        folder: Its output folder.
        margins: Margins table (label → entry).
        claims: Claim verdicts.
        runs: Number of sweep rows.
        rows: The sweep's rows (Figs. 1 and 2).
    """

    scenario: str
    folder: Path
    margins: dict[str, dict[str, Any]]
    claims: list[dict[str, str]]
    runs: int
    rows: list[dict[str, Any]] = field(default_factory=list, repr=False)


Span = tuple[float, float, float]


@dataclass(frozen=True)
class PaperGrids:
    """The α grids of the reproduction (start, stop, step) [1/s]; the paper's by default.

    Attributes:
        fig1_alpha: Fig. 1's grid (EE, IE, ET, IT).
        fig2_alpha: Fig. 2's grid (the ϑ-methods).
        thetas: Fig. 2's ϑ values.
        budget: The converged-iteration check: method → local grid near its onset.
        quick_step: The α step of both figures with ``quick``.
    """

    fig1_alpha: Span = FIG1_ALPHA
    fig2_alpha: Span = FIG2_ALPHA
    thetas: tuple[float, ...] = FIG2_THETAS
    budget: tuple[tuple[str, Span], ...] = tuple(BUDGET_GRIDS.items())
    quick_step: float = QUICK_STEP


def paper_points(
    scenario: str, *, quick: bool = False, grids: PaperGrids = PaperGrids(), inverse: str = INVERSE
) -> tuple[list[SweepPoint], list[SweepPoint]]:
    """The Fig. 1 and Fig. 2 grids of one scenario (``grids``, with their quick step if ``quick``)."""
    (start1, stop1, step1), (start2, stop2, step2) = grids.fig1_alpha, grids.fig2_alpha
    if quick:
        step1 = step2 = grids.quick_step
    fig1 = grid(FIG1_METHODS, alpha_grid(start1, stop1, step1), scenarios=[scenario], inverse=inverse)
    fig2 = grid(("theta",), alpha_grid(start2, stop2, step2), thetas=grids.thetas, scenarios=[scenario],
                inverse=inverse)
    return fig1, fig2


def figure_sweep(
    figure: str,
    scenario: str,
    out: str | Path,
    *,
    quick: bool = False,
    workers: int = 2,
    progress: bool | None = None,
    grids: PaperGrids = PaperGrids(),
) -> dict[str, dict[str, Any]]:
    """Run one figure's grid for one scenario alone and write ``<figure>.csv`` and ``<figure>.png``.

    Args:
        figure: ``"fig1"`` (EE, IE, ET, IT) or ``"fig2"`` (the ϑ-methods).
        scenario: Scenario name.
        out: Output folder.
        quick: α step 0.5 instead of 0.1.
        workers: Processes (1: serial).
        progress: Progress bar (default: when stderr is a terminal).
        grids: The α grids.

    Returns:
        The margins table of the figure's methods.

    Raises:
        InvalidArgument: For an unknown ``figure``.
    """
    fig1, fig2 = paper_points(scenario, quick=quick, grids=grids)
    choices = {"fig1": (fig1, FIG1_METHODS, "Fig. 1"), "fig2": (fig2, FIG2_LABELS, "Fig. 2")}
    if figure not in choices:
        raise InvalidArgument(f"figure must be 'fig1' or 'fig2', got {figure!r}")
    points, labels, name = choices[figure]
    folder = Path(out)
    rows = sweep(points, csv_path=folder / f"{figure}.csv", workers=workers, progress=progress, description=name)
    table = margins(rows)
    onsets = {label: entry["onset"] for label, entry in table.items()}
    gain_sweep_figure(rows, labels, folder / f"{figure}.png", title=f"{name}, scenario {scenario!r}", onsets=onsets)
    return table


def budget_points(scenario: str, grids: PaperGrids = PaperGrids(), inverse: str = INVERSE) -> list[SweepPoint]:
    """IE and IT near their onsets, iterated to convergence (``BUDGET_RULE`` of the constants)."""
    points = []
    for method, (start, stop, step) in grids.budget:
        points += grid((method,), alpha_grid(start, stop, step), scenarios=[scenario], iterations=[BUDGET_RULE],
                       inverse=inverse)
    return points


def _start_workers(pool: Executor) -> None:
    """Start the pool's processes now, before the sweeps start their threads (a fork copies only the forking one)."""
    pool.submit(int).result()


def _scenario(
    scenario: str,
    folder: Path,
    draw: ProcessPoolExecutor | None,
    options: dict[str, Any],
    *,
    quick: bool,
    budget: bool,
    inverse: str,
    grids: PaperGrids,
) -> tuple[ScenarioReport, float, list[Future[Any]]]:
    """One scenario's sweeps (on ``options["executor"]``), CSVs, figures (drawn on ``draw``), margins and claims.

    Returns:
        Its report, its wall time [s] and its figures (still being drawn on ``draw``).
    """
    started = time.perf_counter()
    target = folder / scenario
    fig1, fig2 = paper_points(scenario, quick=quick, grids=grids, inverse=inverse)
    rows = sweep(fig1 + fig2, csv_path=target / "sweep.csv", description=f"{scenario} Figs. 1-2", **options)
    keys1 = {point.key for point in fig1}
    rows1 = [row for row in rows if row_key(row) in keys1]
    rows2 = [row for row in rows if row_key(row) not in keys1]
    write_csv(rows1, target / "fig1.csv")
    write_csv(rows2, target / "fig2.csv")
    table = margins(rows)
    onsets = {label: entry["onset"] for label, entry in table.items()}  # the budget check adds no onset
    title = f"scenario {scenario!r}"
    figures = [  # to the pool now, so that it draws them while this process waits for the budget check
        draw_on(draw, gain_sweep_figure, rows1, FIG1_METHODS, target / "fig1.png",
              title=f"Fig. 1 (EE, IE, ET, IT), {title}", onsets=onsets),
        draw_on(draw, gain_sweep_figure, rows2, FIG2_LABELS, target / "fig2.png",
              title=f"Fig. 2 (ϑ-method), {title}", onsets=onsets),
    ]
    budget_table: dict[str, dict[str, Any]] = {}
    if budget:
        budget_rows = sweep(
            budget_points(scenario, grids, inverse),
            csv_path=target / "budget.csv",
            description=f"{scenario} converged iteration",
            **options,
        )
        budget_table = margins(budget_rows)
        for label, entry in budget_table.items():
            if label in table:
                table[label]["onset_converged_iteration"] = entry["onset"]
    claims = check_claims(ScenarioData(scenario, rows, table, budget_table))
    write_json(target / "margins.json", table)
    write_text(target / "margins.md", markdown_table(table, ORDER) + "\n")
    write_json(target / "claims.json", claims)
    report = ScenarioReport(scenario, target, table, claims, len(rows), rows)
    return report, time.perf_counter() - started, figures


def reproduce(
    out: str | Path = DEFAULT_OUT,
    *,
    scenarios: Sequence[str] = SCENARIO_NAMES,
    executor: Executor | str | None = PROCESS,
    workers: int = 2,
    quick: bool = False,
    resume: bool = False,
    progress: bool | None = None,
    budget: bool = True,
    inverse: str = INVERSE,
    solver_report: bool = True,
    replays: bool = True,
    grids: PaperGrids = PaperGrids(),
    echo: Callable[[str], None] | None = print,
) -> list[ScenarioReport]:
    """Run the whole reproduction and write every file (module docstring).

    On its own process pool (``executor="process"`` with ``workers`` > 1) the figures and the
    replays are drawn in the pool's processes (the replays first) while this process goes on with
    the next sweep, so the pool does not wait for this process to draw. Otherwise (``executor=None``,
    one worker, or an executor given) the figures are drawn here, in turn. The files are the same
    either way. Ctrl-C keeps each sweep's finished rows, as before.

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
        inverse: Inverse implementation of the runs (a name of :data:`clik_pin.inverse.INVERSE_NAMES`).
        solver_report: Also write the solver comparison into ``<out>/<scenario>/solvers/``.
        replays: Also write the HTML replays into ``<out>/replays/``.
        grids: The α grids of the figures and of the budget check (the paper's by default).
        echo: Where to print the margins tables (``None``: silent).

    Returns:
        One report per scenario.
    """
    from clik_pin.paper.replays import replay_stems, write_replays
    from clik_pin.paper.solvers import write_solver_report

    folder = Path(out)
    started = time.perf_counter()
    own_pool = None
    pool: Executor | None
    if executor == PROCESS and workers > 1:
        pool = own_pool = process_pool(workers)
    elif executor == PROCESS or executor is None:
        pool = None
    else:
        assert not isinstance(executor, str)
        pool = executor
    # the figures and replays are drawn in the processes of its own pool (pyplot is not thread-safe; a given
    # executor gets the runs only)
    processes = own_pool
    timings: dict[str, float] = {}
    options: dict[str, Any] = {"executor": pool, "workers": workers, "resume": resume, "progress": progress}
    settings: dict[str, Any] = {"quick": quick, "budget": budget, "inverse": inverse, "grids": grids}

    figures: list[Future[Any]] = []  # drawn in the pool's processes while this process goes on
    try:
        if processes is not None:
            _start_workers(processes)
            if replays and replay_stems(list(scenarios)):  # the longest job first, as one: one worker pays
                figures.append(processes.submit(write_replays, folder, list(scenarios)))  # meshcat's import
        reports = []
        for scenario in scenarios:
            report, seconds, drawn = _scenario(scenario, folder, processes, options, **settings)
            reports.append(report)
            figures += drawn
            timings[scenario] = seconds
        extras_started = time.perf_counter()
        if solver_report:
            for report in reports:  # Fig. 1 per solver reuses the sweep's runs of Algorithm 1 and the explicit methods
                write_solver_report(folder / report.scenario / "solvers", pool, scenario=report.scenario,
                                    quick=quick, resume=False, progress=progress, known=report.rows,
                                    draw=processes, drawing=figures)
        if replays and processes is None:
            write_replays(folder, list(scenarios))
        for figure in figures:
            figure.result()
        timings["extra_reports"] = time.perf_counter() - extras_started
        write_text(
            folder / "claims.md", claims_markdown({report.scenario: report.claims for report in reports}) + "\n"
        )
        write_text(
            folder / "margins.md",
            "\n\n".join(f"### `{report.scenario}`\n\n{markdown_table(report.margins, ORDER)}" for report in reports)
            + "\n",
        )
    finally:
        if own_pool is not None:
            own_pool.shutdown(cancel_futures=True)
    total = time.perf_counter() - started
    write_json(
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
