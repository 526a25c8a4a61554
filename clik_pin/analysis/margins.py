r"""Stability margins per method from sweep rows: onset, contraction, Theorem 1, and the paper's.

All three computed margins use one convention: the smallest α on the sweep's grid at which
the criterion fails (so the true crossing lies between the previous grid value and it).
``None`` means the criterion never fails on the grid.

- ``onset`` (the paper's "the tracking errors start to increase"): with
  E(α) = max_k ‖e[k]‖₂ the largest tracking error of the run at gain α, the smallest α_j
  (j ≥ 1) with

  .. math::
      E(α_j) > F · \min_{i<j} E(α_i),

  i.e. the error is more than :data:`ONSET_FACTOR` (F = 2) times the best reached at any
  smaller gain on the grid; a run that stopped early (diverged) also counts. The largest
  error of a stable method falls (or stays flat) as α grows, so doubling over the best so
  far is the first sign of instability: F = 2 is above the wiggles of the stable region
  and far below the jumps (to E ≈ 1 m) of an unstable one. E is the norm of the error
  vector, so the onset does not depend on the choice of the singular directions; the
  per-direction maxima are not used because the singular errors *rise* with α at small
  gains (the arm then barely follows the path at all), which a running-minimum rule would
  mistake for instability. One definition for every method and both readings of eq. (51).
- ``contraction``: the smallest α at which the fixed-point map of Algorithm 1 is no longer a
  contraction along the run: max_k ρ(∂φ/∂θ[k+1]) ≥ 1, the spectral radius of the exact
  derivative (eqs. 20, 26; see :mod:`clik_pin.analysis.theorem1`). ``contraction_measured``
  is the same with the measured ratio of successive alterations (``max_ratio``) instead.
  Explicit methods do not iterate: ``None``.
- ``theorem1``: the smallest α at which condition (17)/(38)/(42)/(46) fails for the run at
  that α, α ≥ 1/(T_s ϑ) − nνη‖Δθ[k+1]‖∞. Below it Theorem 1 guarantees convergence; it
  should therefore not exceed ``contraction``. ``None`` for explicit methods.
- ``paper``: what the paper reports (:data:`PAPER_MARGINS`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

#: An error component more than this many times its best value at smaller α marks the onset.
ONSET_FACTOR = 2.0  # [-]
#: The paper's reported margins (Section 4): label → (value or None, note).
PAPER_MARGINS: dict[str, tuple[float | None, str]] = {
    "ee": (20.0, "2/T_s: 'stable operation for α < 20'"),
    "et": (20.0, "2/T_s: 'stable operation for α < 20'"),
    "ie": (9.3, "'errors start to increase at α = 9.3'"),
    "it": (18.5, "'errors start to increase at α = 18.5'"),
    "theta=0.1": (None, "ϑ < 0.5: 'did not become unstable' up to α = 20"),
    "theta=0.35": (None, "ϑ < 0.5: 'did not become unstable' up to α = 20"),
    "theta=0.5": (18.5, "ϑ = 0.5 is the implicit trapezoid"),
    "theta=0.65": (14.5, "'starts to increase at α = 14.5'"),
    "theta=0.9": (10.2, "'starts to increase at α = 10.2'"),
}


def by_label(rows: Iterable[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Rows grouped by method label, each group sorted by α."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(str(row["label"]), []).append(row)
    return {label: sorted(group, key=lambda row: float(row["alpha"])) for label, group in groups.items()}


def onset(rows: Sequence[dict[str, Any]], factor: float = ONSET_FACTOR, column: str = "max_error_norm") -> float | None:
    """The onset α of one method's α-sorted rows (module docstring), or ``None``.

    Args:
        rows: Sweep rows of one method, sorted by α.
        factor: F.
        column: The error measure E (default max_k ‖e[k]‖₂).
    """
    best = math.inf
    for index, row in enumerate(rows):
        value = float(row[column])
        if row.get("diverged") or not math.isfinite(value):
            return float(row["alpha"])
        if index > 0 and value > factor * best:
            return float(row["alpha"])
        best = min(best, value)
    return None


def first_alpha(rows: Sequence[dict[str, Any]], fails: Any) -> float | None:
    """The smallest α of α-sorted rows at which ``fails(row)`` is true, or ``None``."""
    for row in rows:
        if fails(row):
            return float(row["alpha"])
    return None


def _not_below_one(value: Any) -> bool:
    number = float(value) if value is not None else math.nan
    return not (number < 1.0)  # NaN (not measurable) does not count as a failure below


def margins(rows: Iterable[dict[str, Any]], factor: float = ONSET_FACTOR) -> dict[str, dict[str, Any]]:
    """The margins table of one scenario's sweep rows, keyed by method label.

    Args:
        rows: Sweep rows (see :data:`clik_pin.analysis.sweep.COLUMNS`) of one scenario,
            solver and iteration rule.
        factor: The onset factor F.

    Returns:
        ``{label: {"onset", "contraction", "contraction_measured", "theorem1", "paper",
        "paper_note", "theorem1_le_contraction", "alpha_max", "bound_at_zero", "implicit"}}``;
        margins are α values [1/s] or ``None`` (criterion never fails up to ``alpha_max``).
    """
    table: dict[str, dict[str, Any]] = {}
    for label, group in by_label(rows).items():
        implicit = bool(group[0]["implicit"])
        entry: dict[str, Any] = {
            "onset": onset(group, factor),
            "contraction": None,
            "contraction_measured": None,
            "theorem1": None,
            "paper": PAPER_MARGINS.get(label, (None, ""))[0],
            "paper_note": PAPER_MARGINS.get(label, (None, "not in the paper"))[1],
            "implicit": implicit,
            "alpha_max": float(group[-1]["alpha"]),
            "theorem1_le_contraction": None,
            "bound_at_zero": None,
        }
        if implicit:
            entry["contraction"] = first_alpha(group, lambda row: _not_below_one(row["spectral_radius"]))
            entry["contraction_measured"] = first_alpha(
                group, lambda row: row["max_ratio"] is not None and float(row["max_ratio"]) >= 1.0
            )
            entry["theorem1"] = first_alpha(group, lambda row: row["theorem1_holds"] is False)
            bound_zero = group[0].get("theorem1_bound")
            entry["bound_at_zero"] = float(bound_zero) if bound_zero is not None else None
            entry["theorem1_le_contraction"] = _le(entry["theorem1"], entry["contraction"])
        table[label] = entry
    return table


def _le(a: float | None, b: float | None) -> bool | None:
    """A ≤ b, with ``None`` meaning "beyond the grid"."""
    if a is None and b is None:
        return None
    if a is None:
        return False
    if b is None:
        return True
    return a <= b


def format_value(value: float | None, alpha_max: float | None = None) -> str:
    """A margin for a table: ``"9.3"``, or ``"> 20"`` when it never failed on the grid."""
    if value is None:
        return f"> {alpha_max:g}" if alpha_max is not None else "-"
    return f"{value:.4g}"


def markdown_table(table: dict[str, dict[str, Any]], order: Sequence[str] | None = None) -> str:
    """The margins as a Markdown table (one row per method)."""
    labels = [label for label in (order or table) if label in table]
    lines = [
        "| method | onset | contraction (ρ ≥ 1) | contraction (measured ratio ≥ 1) "
        "| theorem1 | theorem1 ≤ contraction | paper |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in labels:
        entry = table[label]
        top = entry["alpha_max"]
        implicit = entry["implicit"]
        paper = entry["paper"]
        paper_text = f"{paper:g}" if paper is not None else "> 20 (stable)"
        cells = [
            label,
            format_value(entry["onset"], top),
            format_value(entry["contraction"], top) if implicit else "n/a (explicit)",
            format_value(entry["contraction_measured"], top) if implicit else "n/a",
            format_value(entry["theorem1"], top) if implicit else "n/a",
            {True: "yes", False: "**no**", None: "-"}[entry["theorem1_le_contraction"]],
            paper_text,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def text_table(table: dict[str, dict[str, Any]], order: Sequence[str] | None = None) -> str:
    """The margins as a plain-text table for a terminal."""
    labels = [label for label in (order or table) if label in table]
    header = f"{'method':<11} {'onset':>7} {'contract.':>9} {'measured':>9} {'theorem1':>9} {'paper':>7}"
    lines = [header, "-" * len(header)]
    for label in labels:
        entry = table[label]
        top = entry["alpha_max"]
        paper = entry["paper"]
        cells = [
            format_value(entry["onset"], top),
            format_value(entry["contraction"], top) if entry["implicit"] else "n/a",
            format_value(entry["contraction_measured"], top) if entry["implicit"] else "n/a",
            format_value(entry["theorem1"], top) if entry["implicit"] else "n/a",
            f"{paper:g}" if paper is not None else "> 20",
        ]
        lines.append(f"{label:<11} {cells[0]:>7} {cells[1]:>9} {cells[2]:>9} {cells[3]:>9} {cells[4]:>7}")
    return "\n".join(lines)
