r"""The stability rule: at which gain a method stops being stable along a run, on any arm.

One rule, used by the margins (:mod:`clik_pin.study.margins`), the reproduction's solver
reports and every sweep. With E(α) = max_k ‖e[k]‖₂ the largest tracking error of the run at
gain α, and α_0 < α_1 < … the gains tried, the *onset* is the smallest α_j with

.. math::
    \text{the run at } α_j \text{ diverged (stopped early or non-finite)} \quad\text{or}\quad
    j ≥ 1 \text{ and } E(α_j) > F · \min_{i<j} E(α_i),

i.e. the error is more than :data:`ONSET_FACTOR` (F = 2) times the best reached at any
smaller gain. The largest error of a stable method falls (or stays flat) as α grows, so
doubling over the best so far is the first sign of instability: F = 2 is above the wiggles of
the stable region and far below the jumps of an unstable one. E is the norm of the whole
error vector, so the rule does not depend on how the error is split into directions; the
per-direction maxima are not used because singular-direction errors can *rise* with α at
small gains (the arm then barely follows the path), which a running-minimum rule would take
for instability. Runs at gains below the onset are *stable*; ``None`` means none failed.

:func:`first_failure` is the same scan for any per-run criterion (e.g. "the fixed-point map
is no contraction", "Theorem 1's condition fails").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

#: A run whose max error exceeds this many times the best at smaller α marks the onset.
ONSET_FACTOR = 2.0  # [-]

Row = dict[str, Any]


def by_label(rows: Iterable[Row]) -> dict[str, list[Row]]:
    """Rows grouped by method label, each group sorted by α."""
    groups: dict[str, list[Row]] = {}
    for row in rows:
        groups.setdefault(str(row["label"]), []).append(row)
    return {label: sorted(group, key=lambda row: float(row["alpha"])) for label, group in groups.items()}


def first_failure(rows: Sequence[Row], fails: Callable[[Row], bool]) -> float | None:
    """The smallest α of α-sorted rows at which ``fails(row)`` is true, or ``None``."""
    for row in rows:
        if fails(row):
            return float(row["alpha"])
    return None


def onset(rows: Sequence[Row], factor: float = ONSET_FACTOR, column: str = "max_error_norm") -> float | None:
    """The onset α of one method's α-sorted rows (module docstring), or ``None``.

    Args:
        rows: Runs of one method, sorted by α; each needs ``alpha``, ``diverged`` and ``column``.
        factor: F.
        column: The error measure E (default max_k ‖e[k]‖₂).
    """
    best = math.inf

    def fails(row: Row) -> bool:
        nonlocal best
        value = float(row[column])
        if row.get("diverged") or not math.isfinite(value) or value > factor * best:
            return True
        best = min(best, value)
        return False

    return first_failure(rows, fails)


def is_stable(row: Row, onset_alpha: float | None) -> bool:
    """Whether the run of ``row`` lies below its method's onset (``None``: no onset)."""
    return onset_alpha is None or float(row["alpha"]) < onset_alpha


def no_contraction(value: Any) -> bool:
    """Whether a contraction factor fails to be < 1; NaN or ``None`` (not measured) fails too."""
    number = float(value) if value is not None else math.nan
    return not (number < 1.0)


#: When a row fails each criterion besides the onset: the exact contraction lost (ρ of eq. 26's
#: map derivative ≥ 1), the measured contraction lost (an alteration ratio ≥ 1), Theorem 1 broken.
CRITERION_FAILS: dict[str, Callable[[Row], bool]] = {
    "contraction": lambda row: no_contraction(row["spectral_radius"]),
    "contraction_measured": lambda row: row["max_ratio"] is not None and float(row["max_ratio"]) >= 1.0,
    "theorem1": lambda row: row["theorem1_holds"] is False,
}
