"""Figs. 1 and 2 of the paper as PNGs: log10 of the error maxima against α, per direction.

Each figure has one panel per path direction (regular, first and second singular; see
:mod:`clik_pin.paper.decomposition`), one line per method, the paper's reported
instability points as dashed vertical lines in the method's colour, and our measured onsets
as dots on the regular-direction panel. A panel whose component is identically zero for every
method (sin2 for the paper's planar path) says so instead of plotting nothing. Matplotlib
runs on the Agg backend (no display needed), imported when a figure is drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

from clik_pin.files import atomic_write
from clik_pin.paper.constants import DIRECTIONS, PAPER_MARGINS
from clik_pin.study.stability import by_label

#: Long names for legends.
NAMES = {"ee": "EE", "ie": "IE", "et": "ET", "it": "IT"}
PANEL_TITLES = {"reg": "regular direction", "sin1": "first singular direction", "sin2": "second singular direction"}


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (no display), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_on(pool: Executor | None, function: Callable[..., Any], *args: Any, **kwargs: Any) -> Future[Any]:
    """``function(*args, **kwargs)`` (work that writes a file: a figure, a replay) in a process of ``pool``, or here.

    Matplotlib's pyplot is not thread-safe, so ``pool`` must be a process pool (or ``None``:
    draw now, in this thread); the figure's bytes are the same either way.
    """
    if pool is not None:
        return pool.submit(function, *args, **kwargs)
    done: Future[Any] = Future()
    done.set_result(function(*args, **kwargs))
    return done


def legend_name(label: str) -> str:
    """``"EE"`` for ``"ee"``, ``"ϑ = 0.65"`` for ``"theta=0.65"``."""
    if label.startswith("theta="):
        return f"ϑ = {label.split('=', 1)[1]}"
    return NAMES.get(label, label)


def gain_sweep_figure(
    rows: Sequence[dict[str, Any]],
    labels: Sequence[str],
    path: str | Path,
    *,
    title: str,
    onsets: dict[str, float | None] | None = None,
    paper_marks: dict[str, float | None] | None = None,
) -> Path:
    """Write a Fig. 1/2-style PNG: log10 max |e_c| against α, one panel per direction.

    Args:
        rows: Sweep rows (any scenario filtering done by the caller).
        labels: Method labels to plot, in legend order.
        path: PNG file to write (atomically).
        title: Figure title.
        onsets: Measured onset α per label, drawn as dots; optional.
        paper_marks: The paper's instability α per label, drawn as dashed lines; defaults
            to :data:`~clik_pin.paper.constants.PAPER_MARGINS`.

    Returns:
        The written path.
    """
    groups = by_label(rows)
    marks = paper_marks if paper_marks is not None else {label: value for label, (value, _) in PAPER_MARGINS.items()}
    plt = pyplot()
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    figure, axes = plt.subplots(len(DIRECTIONS), 1, figsize=(7.5, 9.0), sharex=True)
    for panel, (axis, direction) in enumerate(zip(axes, DIRECTIONS, strict=True)):
        plotted = False
        for index, label in enumerate(labels):
            group = groups.get(label, [])
            alphas = [float(row["alpha"]) for row in group]
            values = [float(row[f"log10_{direction}"]) for row in group]
            colour = colours[index % len(colours)]
            finite = [(a, v) for a, v in zip(alphas, values, strict=True) if math.isfinite(v)]
            if finite:
                plotted = True
                axis.plot(
                    alphas,
                    [v if math.isfinite(v) else math.nan for v in values],
                    color=colour,
                    lw=1.2,
                    label=legend_name(label),
                )
            mark = marks.get(label)
            if mark is not None:
                axis.axvline(mark, color=colour, ls="--", lw=0.9, alpha=0.8)
            if panel == 0 and onsets and onsets.get(label) is not None:
                onset = float(onsets[label])  # type: ignore[arg-type]
                near = min(group, key=lambda row: abs(float(row["alpha"]) - onset), default=None)
                if near is not None and math.isfinite(float(near["log10_reg"])):
                    axis.plot([onset], [float(near["log10_reg"])], "o", color=colour, ms=5, mfc="white")
        if not plotted:
            axis.text(
                0.5,
                0.5,
                f"e_{direction} ≡ 0 for every method and α\n(the motion stays in the plane of the path)",
                ha="center",
                va="center",
                transform=axis.transAxes,
            )
        axis.set_ylabel(f"log10 max|e_{direction}| [m]")
        axis.set_title(PANEL_TITLES[direction], fontsize=10)
        axis.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, ncol=2)
    axes[-1].set_xlabel("feedback gain α [1/s]")
    figure.suptitle(title + "\n(dashed: paper's instability points; circles: our onsets)", fontsize=10)
    figure.tight_layout()
    target = Path(path)

    def write(handle: Any) -> None:
        figure.savefig(handle, format="png", dpi=110)

    try:
        return atomic_write(target, write, overwrite=True)
    finally:
        plt.close(figure)
