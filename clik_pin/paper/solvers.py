"""The paper reproduction's solver figures and table: Algorithm 1 vs Newton vs quasi-Newton.

Two sweeps on :mod:`clik_pin.paper.sweep`:

- **Fig. 1 per solver**: EE, IE, ET and IT over α = 0..21 step 0.1 (the paper's Fig. 1 grid),
  once per implicit solver (explicit methods do not use one). With Algorithm 1 (M = ⌊5(1+α)⌋,
  eq. 52) IE loses stability near α ≈ 1/T_s and IT near 2/T_s; with Newton they do not.
- **Log sweep**: IE, IT and ϑ = 0.65 over α = 0.1..10⁴ (10 points per decade), per solver,
  showing the error maxima and the iterations per step.

Every implicit run uses the iteration rule ``"paper"``: M = ⌊5(1+α)⌋ iterations for
Algorithm 1, and for the Newton solvers a 1e-12 step tolerance with a cap of 50
(:func:`clik_pin.integrators.newton.newton_budget`).

A run counts as stable by the one rule of :mod:`clik_pin.study.stability` (below its method's
onset on the grid, per solver), as in the margins.

Entry point: :func:`write_solver_report` writes the CSVs, two PNGs and a Markdown table into a
directory.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from clik_pin.files import write_text
from clik_pin.integrators import SOLVERS
from clik_pin.paper.constants import DIRECTIONS, FIG1_ALPHA, FIG1_METHODS, FIG2_THETAS
from clik_pin.paper.figures import draw_on, pyplot
from clik_pin.paper.sweep import SweepPoint, evaluate_point, grid, sweep, without_bound
from clik_pin.study.stability import is_stable, onset
from clik_pin.study.sweep import PROCESS, alpha_grid

#: The log sweep's methods (ϑ = 0.65 as in Fig. 2) and range.
LOG_METHODS = ("ie", "it", "theta")
LOG_THETAS = (FIG2_THETAS[3],)
LOG_DECADES = (-1, 4)  # α = 10⁻¹ .. 10⁴ [1/s]
LOG_PER_DECADE = 10
#: Algorithm 1 runs on the log axis only up to this gain [1/s]: it is unstable there already
#: (Theorem 1 needs α < 1/(T_sϑ) ≤ 20), and M = ⌊5(1+α)⌋ would cost 50005 iterations per step
#: at α = 10⁴ while the bounded arm never trips the divergence stop.
FIXED_POINT_LOG_MAX = 100.0  # [1/s]
#: Quick mode (tests): coarse grids.
QUICK_FIG1_STEP = 3.0  # [1/s]
QUICK_PER_DECADE = 1
SOLVER_NAMES: tuple[str, ...] = tuple(SOLVERS)


def log_alphas(per_decade: int = LOG_PER_DECADE) -> list[float]:
    """α = 10^(i/per_decade) from 10⁻¹ to 10⁴ [1/s]."""
    first, last = LOG_DECADES
    return [round(10.0 ** (first + i / per_decade), 10) for i in range((last - first) * per_decade + 1)]


def fig1_points(scenario: str = "paper", quick: bool = False) -> list[SweepPoint]:
    """Fig. 1's grid with every solver of :data:`clik_pin.integrators.SOLVERS`."""
    start, stop, step = FIG1_ALPHA
    alphas = alpha_grid(start, stop, QUICK_FIG1_STEP if quick else step)
    return grid(FIG1_METHODS, alphas, scenarios=[scenario], solvers=SOLVER_NAMES)


def log_points(scenario: str = "paper", quick: bool = False) -> list[SweepPoint]:
    """IE, IT and ϑ = 0.65 on the log α axis with every solver."""
    alphas = log_alphas(QUICK_PER_DECADE if quick else LOG_PER_DECADE)
    points = grid(LOG_METHODS, alphas, thetas=LOG_THETAS, scenarios=[scenario], solvers=SOLVER_NAMES)
    top = FIXED_POINT_LOG_MAX * (1 + 1e-9)
    return [point for point in points if point.solver != "fixed-point" or point.alpha <= top]


def _series(rows: Sequence[dict[str, Any]], label: str, solver: str) -> list[dict[str, Any]]:
    chosen = [row for row in rows if row["label"] == label and row["solver"] in (solver, "-")]
    return sorted(chosen, key=lambda row: float(row["alpha"]))


def first_unstable(rows: Sequence[dict[str, Any]], label: str, solver: str) -> float | None:
    """The onset of one method's series with one solver (the stability rule), or ``None``."""
    return onset(_series(rows, label, solver))


def plot_fig1(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Fig. 1 recomputed per solver: log10 max |e| along the three path directions vs α."""
    plt = pyplot()
    figure, axes = plt.subplots(
        3, len(SOLVER_NAMES), figsize=(4.2 * len(SOLVER_NAMES), 8.5), sharex=True, sharey="row", squeeze=False
    )
    for column, solver in enumerate(SOLVER_NAMES):
        for line, direction in enumerate(DIRECTIONS):
            ax = axes[line][column]
            for label in FIG1_METHODS:
                series = _series(rows, label, solver)
                values = np.array([float(row[f"log10_{direction}"]) for row in series])
                values[~np.isfinite(values)] = np.nan
                ax.plot([float(row["alpha"]) for row in series], values, label=label.upper(), linewidth=1.2)
            if not any(np.isfinite(float(row[f"log10_{direction}"])) for row in rows):
                text = f"e_{direction} ≡ 0 (planar motion)"
                ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
            ax.grid(alpha=0.3)
            if line == 0:
                ax.set_title(f"solver: {solver}")
            if column == 0:
                ax.set_ylabel(f"log10 max |e_{direction}|")
            if line == len(DIRECTIONS) - 1:
                ax.set_xlabel("α [1/s]")
    axes[0][0].legend(loc="best", fontsize=8)
    figure.suptitle("Fig. 1 recomputed with each implicit-step solver (EE, ET do not use one)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_log_sweep(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Error maxima and iterations per step on a log α axis, per method and solver."""
    plt = pyplot()
    labels = sorted({row["label"] for row in rows}, key=lambda text: (len(text), text))
    styles = {"fixed-point": "-", "newton": "--", "quasi-newton": ":"}
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.6), squeeze=False)
    error_ax, singular_ax, iteration_ax = axes[0]
    for index, label in enumerate(labels):
        color = f"C{index}"
        for solver in SOLVER_NAMES:
            series = _series(rows, label, solver)
            limit = onset(series)
            alphas = [float(row["alpha"]) for row in series]
            errors = np.array([float(row["max_error_norm"]) if is_stable(row, limit) else np.nan for row in series])
            singular = np.array(
                [
                    max(float(row["max_sin1"]), float(row["max_sin2"])) if is_stable(row, limit) else np.nan
                    for row in series
                ]
            )
            iterations = [float(row["mean_iterations"]) for row in series]
            name = f"{label} / {solver}"
            error_ax.loglog(alphas, errors, styles.get(solver, "-"), color=color, label=name)
            singular_ax.loglog(alphas, singular, styles.get(solver, "-"), color=color, label=name)
            iteration_ax.semilogx(alphas, iterations, styles.get(solver, "-"), color=color, label=name)
    error_ax.set_ylabel("max ‖e‖ [m] (stable runs)")
    singular_ax.set_ylabel("max(|e_sin1|, |e_sin2|) [m] (stable runs)")
    iteration_ax.set_ylabel("mean iterations per step")
    iteration_ax.set_yscale("log")
    for ax in axes[0]:
        ax.set_xlabel("α [1/s]")
        ax.grid(alpha=0.3, which="both")
    iteration_ax.legend(fontsize=7, loc="upper left")
    figure.suptitle("IE, IT and ϑ = 0.65 from α = 0.1 to 10⁴: Algorithm 1 (—), Newton (--), quasi-Newton (···)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _at(rows: Sequence[dict[str, Any]], label: str, solver: str, alpha: float) -> dict[str, Any] | None:
    for row in _series(rows, label, solver):
        if abs(float(row["alpha"]) - alpha) <= 1e-9 * max(1.0, alpha):
            return row
    return None


def solver_table(fig1_rows: Sequence[dict[str, Any]], log_rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: per method and solver, the onsets on both sweeps, max error and iterations at a few gains."""
    probes = (1.0, 10.0, 100.0, 1000.0, 10000.0)
    header = "| method | solver | first unstable α (Fig. 1 grid) | first unstable α (log grid) | " + " | ".join(
        f"max ‖e‖ @ α={alpha:g} (it/step)" for alpha in probes
    ) + " |"
    lines = [header, "|" + "---|" * (4 + len(probes))]
    labels = [label for label in ("ie", "it", "theta=0.65") if any(row["label"] == label for row in log_rows)]
    for label in labels:
        for solver in SOLVER_NAMES:
            in_fig1 = any(r["label"] == label for r in fig1_rows)
            onset_fig1 = first_unstable(fig1_rows, label, solver) if in_fig1 else None
            onset_log = first_unstable(log_rows, label, solver)
            cells = []
            for alpha in probes:
                row, limit = _at(log_rows, label, solver, alpha), onset_log
                if row is None:
                    row, limit = _at(fig1_rows, label, solver, alpha), onset_fig1
                if row is None:
                    cells.append("not run" if solver == "fixed-point" and alpha > FIXED_POINT_LOG_MAX else "—")
                elif not is_stable(row, limit):
                    cells.append(f"unstable ({float(row['mean_iterations']):.1f})")
                else:
                    cells.append(f"{float(row['max_error_norm']):.3e} ({float(row['mean_iterations']):.2f})")
            fig1_text = ("none ≤ 21" if onset_fig1 is None else f"{onset_fig1:g}") if in_fig1 else "—"
            log_text = "none ≤ 1e4" if onset_log is None else f"{onset_log:.3g}"
            lines.append(f"| {label} | {solver} | {fig1_text} | {log_text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_solver_report(
    out_dir: str | Path,
    executor: Executor | str | None = PROCESS,
    *,
    scenario: str = "paper",
    quick: bool = False,
    workers: int = 2,
    resume: bool = True,
    progress: bool | None = None,
    known: Sequence[dict[str, Any]] = (),
    draw: ProcessPoolExecutor | None = None,
    drawing: list[Future[Any]] | None = None,
) -> dict[str, Path]:
    """Run both solver sweeps and write their CSVs, figures and table into ``out_dir``.

    Args:
        out_dir: Output directory (created).
        executor: As :func:`clik_pin.paper.sweep.sweep`: ``"process"``, ``None`` (serial)
            or any :class:`concurrent.futures.Executor`.
        scenario: Scenario name (``"paper"`` or ``"paper-consistent"``).
        quick: Coarse grids (for tests).
        workers: Processes of the default pool.
        resume: Reuse rows already in the CSVs.
        progress: Show progress bars (default: when stderr is a terminal).
        known: Rows of the reproduction's sweep (:func:`clik_pin.paper.reproduce.reproduce`):
            its runs of the points of Fig. 1 per solver (EE, ET, and IE, IT with Algorithm 1 and
            the same inverse) are taken from there, without their Theorem 1 columns, instead of
            being run again.
        draw: A process pool to draw the two figures on (``None``: here, in turn).
        drawing: With ``draw``: the figures' futures are appended here and not waited for (the
            caller waits); by default they are waited for before this returns.

    Returns:
        The written files by role: ``fig1_csv``, ``log_csv``, ``fig1_png``, ``log_png``,
        ``table``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    evaluate = functools.partial(evaluate_point, bound=False)
    suffix = "" if scenario == "paper" else f"_{scenario}"
    paths = {
        "fig1_csv": out / f"solvers_fig1{suffix}.csv",
        "log_csv": out / f"solvers_log{suffix}.csv",
        "fig1_png": out / f"solvers_fig1{suffix}.png",
        "log_png": out / f"solvers_log{suffix}.png",
        "table": out / f"solvers{suffix}.md",
    }
    run = functools.partial(
        sweep, executor=executor, workers=workers, resume=resume, progress=progress, evaluate=evaluate
    )
    # each figure is handed to ``draw`` as soon as its rows are there; the log sweep's (the longer to draw) first,
    # so that on a pool the last figure to wait for is the shorter one
    log_rows = run(log_points(scenario, quick), csv_path=paths["log_csv"], description="log-α solver sweep")
    figures = [draw_on(draw, plot_log_sweep, log_rows, paths["log_png"])]
    points = fig1_points(scenario, quick)
    inverses = {point.inverse for point in points}
    reusable = [without_bound(row) for row in known if row.get("inverse") in inverses]
    fig1_rows = run(points, csv_path=paths["fig1_csv"], description="Fig. 1 per solver",
                    known=reusable)
    figures.insert(0, draw_on(draw, plot_fig1, fig1_rows, paths["fig1_png"]))
    text = "\n".join(
        [
            f"# Implicit-step solvers on scenario `{scenario}`",
            "",
            "Algorithm 1 uses M = ⌊5(1+α)⌋ iterations (eq. 52); Newton and quasi-Newton stop at a 1e-12",
            f"step (cap 50). Algorithm 1 is run on the log axis only up to α = {FIXED_POINT_LOG_MAX:g}.",
            "'Unstable' = at or above the method's onset on that grid (the stability rule of the margins:",
            "the run diverged, or its max ‖e‖ is more than twice the best at a smaller α).",
            "Cells: max ‖e‖ [m] (mean iterations per step).",
            "",
            solver_table(fig1_rows, log_rows),
            "",
            f"![Fig. 1 per solver]({paths['fig1_png'].name})",
            "",
            f"![log sweep]({paths['log_png'].name})",
            "",
        ]
    )
    write_text(paths["table"], text)
    if drawing is not None:
        drawing += figures
    else:
        for figure in figures:
            figure.result()
    return paths
