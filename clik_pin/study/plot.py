"""The plot of a margins study: max tracking error against α per method, with the margins marked."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clik_pin.files import atomic_write
from clik_pin.study.stability import by_label


def margins_figure(
    rows: Sequence[dict[str, Any]], table: dict[str, dict[str, Any]], path: str | Path, *, title: str
) -> Path:
    """Write a PNG: log10 max_k ‖e[k]‖ against α, one line per method, onsets as dots (matplotlib, Agg).

    Runs that failed by themselves or diverged are left out of the lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(7.5, 4.5))
    for index, (label, group) in enumerate(by_label(rows).items()):
        color = f"C{index}"
        kept = [row for row in group if not row["diverged"] and math.isfinite(float(row["max_error_norm"]))]
        alphas = [float(row["alpha"]) for row in kept]
        errors = [max(float(row["max_error_norm"]), 1e-300) for row in kept]
        axis.semilogy(alphas, errors, ".-", color=color, label=label, linewidth=1.0, markersize=3)
        onset = table.get(label, {}).get("onset")
        if onset is not None:
            axis.axvline(onset, color=color, linestyle="--", linewidth=0.8)
    axis.set_xlabel("α [1/s]")
    axis.set_ylabel("max ‖e‖ along the run")
    axis.set_title(title, fontsize=9)
    axis.grid(alpha=0.3, which="both")
    axis.legend(fontsize=8)
    figure.tight_layout()
    target = Path(path)
    atomic_write(target, lambda handle: figure.savefig(handle, format="png", dpi=110), overwrite=True)
    plt.close(figure)
    return target
