"""Stability margins per method from sweep rows, on any arm: onset, contraction, Theorem 1.

All three margins use one convention, the scan of :mod:`clik_pin.study.stability`: the smallest
α on the sweep's grid at which the criterion fails (so the true crossing lies between the
previous grid value and it). ``None`` means the criterion never fails on the grid.

- ``onset``: the stability rule (:func:`clik_pin.study.stability.onset`).
- ``contraction``: the smallest α at which the fixed-point map of Algorithm 1 is no longer a
  contraction along the run: max_k ρ(∂φ/∂θ[k+1]) ≥ 1, the spectral radius of the exact
  derivative (eqs. 20, 26; see :mod:`clik_pin.study.theorem1`). ``contraction_measured`` is the
  same with the measured ratio of successive alterations (``max_ratio``) instead. Explicit
  methods do not iterate: ``None``.
- ``theorem1``: the smallest α at which condition (17)/(38)/(42)/(46) fails for the run at
  that α, α ≥ 1/(T_s ϑ) − nνη‖Δθ[k+1]‖∞. Below it Theorem 1 guarantees convergence; it
  should therefore not exceed ``contraction``. ``None`` for explicit methods.

Rows need the columns ``label``, ``alpha``, ``implicit``, ``diverged``, ``max_error_norm``,
``spectral_radius``, ``max_ratio``, ``theorem1_holds`` and ``theorem1_bound``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from clik_pin.study.stability import CRITERION_FAILS, ONSET_FACTOR, by_label, first_failure, onset

Entry = dict[str, Any]
#: An extra table column: header → cell text of a method's label and entry.
Column = tuple[str, Callable[[str, Entry], str]]


def margins(rows: Iterable[dict[str, Any]], factor: float = ONSET_FACTOR) -> dict[str, Entry]:
    """The margins table of one sweep's rows (one robot, path, solver and rule), keyed by method label.

    Args:
        rows: Sweep rows.
        factor: The onset factor F of the stability rule.

    Returns:
        ``{label: {"onset", "contraction", "contraction_measured", "theorem1", "implicit",
        "alpha_max", "theorem1_le_contraction", "bound_at_zero"}}``; margins are α values [1/s]
        or ``None`` (criterion never fails up to ``alpha_max``).
    """
    table: dict[str, Entry] = {}
    for label, group in by_label(rows).items():
        implicit = bool(group[0]["implicit"])
        entry: Entry = {
            "onset": onset(group, factor),
            "contraction": None,
            "contraction_measured": None,
            "theorem1": None,
            "implicit": implicit,
            "alpha_max": float(group[-1]["alpha"]),
            "theorem1_le_contraction": None,
            "bound_at_zero": None,
        }
        if implicit:
            for criterion, fails in CRITERION_FAILS.items():
                entry[criterion] = first_failure(group, fails)
            bound_zero = group[0].get("theorem1_bound")
            entry["bound_at_zero"] = float(bound_zero) if bound_zero is not None else None
            entry["theorem1_le_contraction"] = margin_le(entry["theorem1"], entry["contraction"])
        table[label] = entry
    return table


def margin_le(a: float | None, b: float | None) -> bool | None:
    """Margin a ≤ margin b, with ``None`` meaning "beyond the grid" (``None`` if both are)."""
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


def _cells(entry: Entry, explicit: tuple[str, str]) -> list[str]:
    """Onset, contraction, measured contraction, theorem1 of one entry, as table cells."""
    top, implicit = entry["alpha_max"], entry["implicit"]
    return [
        format_value(entry["onset"], top),
        format_value(entry["contraction"], top) if implicit else explicit[0],
        format_value(entry["contraction_measured"], top) if implicit else explicit[1],
        format_value(entry["theorem1"], top) if implicit else explicit[1],
    ]


def markdown_table(table: dict[str, Entry], order: Sequence[str] | None = None, extra: Sequence[Column] = ()) -> str:
    """The margins as a Markdown table (one row per method), with optional extra columns."""
    labels = [label for label in (order or table) if label in table]
    headers = ["method", "onset", "contraction (ρ ≥ 1)", "contraction (measured ratio ≥ 1)", "theorem1",
               "theorem1 ≤ contraction", *(name for name, _ in extra)]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    for label in labels:
        entry = table[label]
        cells = [
            label,
            *_cells(entry, ("n/a (explicit)", "n/a")),
            {True: "yes", False: "**no**", None: "-"}[entry["theorem1_le_contraction"]],
            *(cell(label, entry) for _, cell in extra),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def text_table(table: dict[str, Entry], order: Sequence[str] | None = None, extra: Sequence[Column] = ()) -> str:
    """The margins as a plain-text table for a terminal, with optional extra columns."""
    labels = [label for label in (order or table) if label in table]
    header = f"{'method':<11} {'onset':>7} {'contract.':>9} {'measured':>9} {'theorem1':>9}"
    header += "".join(f" {name:>7}" for name, _ in extra)
    lines = [header, "-" * len(header)]
    for label in labels:
        entry = table[label]
        cells = [*_cells(entry, ("n/a", "n/a")), *(cell(label, entry) for _, cell in extra)]
        lines.append(f"{label:<11} {cells[0]:>7} {cells[1]:>9} {cells[2]:>9} {cells[3]:>9}"
                     + "".join(f" {cell:>7}" for cell in cells[4:]))
    return "\n".join(lines)
