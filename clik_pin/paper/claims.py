"""The paper's qualitative claims (Section 4 and the Conclusions), each checked by computation.

Every claim is a :class:`Claim` with a ``check(data) -> Verdict`` that works on one
scenario's sweep rows and margins (:class:`ScenarioData`). A verdict is ``"agrees"``,
``"partly"`` or ``"disagrees"``, with the numbers it rests on.

Conventions used by the checks (named constants below):

- a method's *stable region* is α below its measured onset (:mod:`clik_pin.study.stability`),
  or the whole grid if it has none;
- "similar"/"the same" performance means within a factor :data:`SAME_FACTOR` (log10
  difference below log10 of it) at every α of the common stable region;
- "better" means smaller error; "two orders of magnitude" means a factor of 100;
- the singular-direction error is max_k |e_sin1| (e_sin2 is identically zero for this path,
  see :mod:`clik_pin.paper.decomposition`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from clik_pin.study.stability import by_label

#: "The same"/"similar": within this factor.
SAME_FACTOR = 2.0  # [-]
#: "Two orders of magnitude".
TWO_ORDERS = 100.0  # [-]
#: "α close to zero" (excluded where the paper excludes it) and "low α" [1/s].
LOW_ALPHA = 1.0
#: The paper's α above which ET behaves like the Euler methods [1/s].
ET_SIMILAR_FROM = 6.0
#: Fraction of grid points a claim must hold on to "partly" agree.
PARTLY_FRACTION = 0.5


@dataclass
class ScenarioData:
    """One scenario's sweep rows and margins.

    Attributes:
        scenario: Scenario name.
        rows: Sweep rows.
        margins: The margins table (label → entry).
        budget_margins: Margins of the same methods with iterations to convergence
            (tolerance rule), if that sweep was run.
    """

    scenario: str
    rows: list[dict[str, Any]]
    margins: dict[str, dict[str, Any]]
    budget_margins: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.groups = by_label(self.rows)
        self._series: dict[tuple[str, str], dict[float, float]] = {}

    def series(self, label: str, column: str) -> dict[float, float]:
        """α → value of ``column`` for one method (built once per method and column: read it, do not change it)."""
        key = (label, column)
        if key not in self._series:
            self._series[key] = {float(row["alpha"]): float(row[column]) for row in self.groups.get(label, [])}
        return self._series[key]

    def stable_until(self, label: str) -> float:
        """The upper end of the method's stable region (its onset, or past the grid)."""
        entry = self.margins.get(label, {})
        return entry["onset"] if entry.get("onset") is not None else math.inf


@dataclass(frozen=True)
class Verdict:
    """The outcome of one check.

    Attributes:
        verdict: ``"agrees"``, ``"partly"``, ``"disagrees"`` or ``"n/a"``.
        numbers: The numbers it rests on, one line.
    """

    verdict: str
    numbers: str


@dataclass(frozen=True)
class Claim:
    """A claim of the paper and its check.

    Attributes:
        key: Short identifier.
        source: Where the paper says it.
        text: The claim, quoted or closely paraphrased.
        check: ``check(data) -> Verdict``.
    """

    key: str
    source: str
    text: str
    check: Callable[[ScenarioData], Verdict]


def _fraction_verdict(holds: Sequence[bool], numbers: str) -> Verdict:
    if not holds:
        return Verdict("n/a", "no grid points in range; " + numbers)
    share = sum(holds) / len(holds)
    verdict = "agrees" if share == 1.0 else "partly" if share >= PARTLY_FRACTION else "disagrees"
    return Verdict(verdict, f"holds at {sum(holds)}/{len(holds)} α; " + numbers)


def _log_gap(
    a: dict[float, float], b: dict[float, float], alphas: Sequence[float]
) -> list[float]:
    return [
        math.log10(a[alpha]) - math.log10(b[alpha]) for alpha in alphas if a.get(alpha, 0) > 0 and b.get(alpha, 0) > 0
    ]


def _common(data: ScenarioData, labels: Sequence[str], low: float = -math.inf) -> list[float]:
    limit = min(data.stable_until(label) for label in labels)
    sets = [set(data.series(label, "max_sin1")) for label in labels]
    return sorted(alpha for alpha in set.intersection(*sets) if low <= alpha < limit)


def _fmt(value: float | None) -> str:
    return "none on the grid" if value is None else f"{value:g}"


def _onset_claim(label: str, paper: float, tolerance: float = 0.5) -> Callable[[ScenarioData], Verdict]:
    def check(data: ScenarioData) -> Verdict:
        measured = data.margins.get(label, {}).get("onset")
        if measured is None:
            return Verdict("disagrees", f"onset {_fmt(measured)} (paper {paper:g})")
        gap = measured - paper
        verdict = "agrees" if abs(gap) <= tolerance else "partly" if abs(gap) <= 2 * tolerance else "disagrees"
        return Verdict(
            verdict,
            f"onset {measured:g} vs paper {paper:g} (difference {gap:+.1f}; agreement means within ±{tolerance:g})",
        )

    return check


def _explicit_stable(data: ScenarioData) -> Verdict:
    onsets = {label: data.margins.get(label, {}).get("onset") for label in ("ee", "et")}
    holds = [value is None or value >= 20.0 for value in onsets.values()]
    verdict = "agrees" if all(holds) else "partly" if any(holds) else "disagrees"
    return Verdict(verdict, "onsets: " + ", ".join(f"{label.upper()} {_fmt(value)}" for label, value in onsets.items()))


def _regular_similar(data: ScenarioData) -> Verdict:
    labels = ("ee", "ie", "et", "it")
    alphas = _common(data, labels)
    spreads = []
    for alpha in alphas:
        values = [math.log10(data.series(label, "max_reg")[alpha]) for label in labels]
        spreads.append(max(values) - min(values))
    worst = max(spreads) if spreads else math.nan
    holds = [spread <= math.log10(SAME_FACTOR) for spread in spreads]
    return _fraction_verdict(
        holds, f"largest spread of log10 max|e_reg| across EE/IE/ET/IT: {worst:.2f} (α < {max(alphas, default=0):g})"
    )


def _euler_same_singular(data: ScenarioData) -> Verdict:
    alphas = _common(data, ("ee", "ie"))
    gaps = _log_gap(data.series("ee", "max_sin1"), data.series("ie", "max_sin1"), alphas)
    holds = [abs(gap) <= math.log10(SAME_FACTOR) for gap in gaps]
    return _fraction_verdict(
        holds, f"max |log10 EE/IE| in sin1: {max(map(abs, gaps), default=math.nan):.2f} for α < IE's onset"
    )


def _et_better_low(data: ScenarioData) -> Verdict:
    ee, et = data.series("ee", "max_sin1"), data.series("et", "max_sin1")
    alphas = [alpha for alpha in sorted(ee) if 0 < alpha <= LOW_ALPHA and alpha in et]
    gaps = _log_gap(ee, et, alphas)
    holds = [gap >= math.log10(SAME_FACTOR) for gap in gaps]
    return _fraction_verdict(
        holds,
        f"log10(EE/ET) in sin1 for 0 < α ≤ {LOW_ALPHA:g}: "
        f"{min(gaps, default=math.nan):.2f} .. {max(gaps, default=math.nan):.2f}",
    )


def _et_similar_high(data: ScenarioData) -> Verdict:
    alphas = [alpha for alpha in _common(data, ("ee", "et")) if alpha > ET_SIMILAR_FROM]
    gaps = _log_gap(data.series("ee", "max_sin1"), data.series("et", "max_sin1"), alphas)
    holds = [abs(gap) <= math.log10(SAME_FACTOR) for gap in gaps]
    return _fraction_verdict(
        holds,
        f"max |log10 EE/ET| in sin1 for {ET_SIMILAR_FROM:g} < α < onsets: {max(map(abs, gaps), default=math.nan):.2f}",
    )


def _it_two_orders(data: ScenarioData) -> Verdict:
    it = data.series("it", "max_sin1")
    limit = data.stable_until("it")
    holds, ratios = [], []
    for alpha in sorted(it):
        if not (LOW_ALPHA <= alpha < limit):
            continue
        others = [
            data.series(label, "max_sin1")[alpha]
            for label in ("ee", "ie", "et")
            if alpha < data.stable_until(label) and alpha in data.series(label, "max_sin1")
        ]
        if not others:
            continue
        ratio = min(others) / it[alpha] if it[alpha] > 0 else math.inf
        ratios.append(ratio)
        holds.append(ratio >= TWO_ORDERS)
    return _fraction_verdict(
        holds,
        f"best other stable method / IT in sin1, {LOW_ALPHA:g} ≤ α < IT onset: "
        f"min {min(ratios, default=math.nan):.3g}, median {float(np.median(ratios)) if ratios else math.nan:.3g}",
    )


def _half_best(data: ScenarioData) -> Verdict:
    thetas = ("theta=0.1", "theta=0.35", "theta=0.65", "theta=0.9")
    half = data.series("theta=0.5", "max_sin1")
    holds, margins = [], []
    for alpha in sorted(half):
        if alpha <= 0 or alpha >= data.stable_until("theta=0.5"):
            continue
        others = [
            data.series(label, "max_sin1")[alpha]
            for label in thetas
            if alpha < data.stable_until(label) and alpha in data.series(label, "max_sin1")
        ]
        if others:
            holds.append(half[alpha] <= min(others))
            margins.append(min(others) / half[alpha] if half[alpha] > 0 else math.inf)
    return _fraction_verdict(holds, f"best other stable ϑ / ϑ=0.5 in sin1: min {min(margins, default=math.nan):.3g}")


def _distance_order(data: ScenarioData) -> Verdict:
    pairs = (("theta=0.5",), ("theta=0.35", "theta=0.65"), ("theta=0.1", "theta=0.9"))
    labels = [label for group in pairs for label in group]
    alphas = [alpha for alpha in _common(data, labels) if alpha > 0]
    holds = []
    for alpha in alphas:
        levels = [max(data.series(label, "max_sin1")[alpha] for label in group) for group in pairs]
        floors = [min(data.series(label, "max_sin1")[alpha] for label in group) for group in pairs]
        holds.append(levels[0] < floors[1] and levels[1] < floors[2])
    return _fraction_verdict(
        holds,
        f"ordering ϑ=0.5 < {{0.35, 0.65}} < {{0.1, 0.9}} in sin1 "
        f"over the common stable region α < {max(alphas, default=0):g}",
    )


def _pairs_same(data: ScenarioData) -> Verdict:
    notes: list[str] = []
    all_holds: list[bool] = []
    for a, b in (("theta=0.1", "theta=0.9"), ("theta=0.35", "theta=0.65")):
        alphas = [alpha for alpha in _common(data, (a, b)) if alpha > 0]
        for column in ("max_reg", "max_sin1"):
            gaps = _log_gap(data.series(a, column), data.series(b, column), alphas)
            all_holds.extend(abs(gap) <= math.log10(SAME_FACTOR) for gap in gaps)
            notes.append(f"{a[6:]}/{b[6:]} {column[4:]}: max |Δlog10| {max(map(abs, gaps), default=math.nan):.2f}")
    return _fraction_verdict(all_holds, "; ".join(notes))


def _low_theta_stable(data: ScenarioData) -> Verdict:
    entries = {label: data.margins.get(label, {}) for label in ("theta=0.1", "theta=0.35")}
    holds = [entry.get("onset") is None or entry["onset"] >= 20.0 for entry in entries.values()]
    holds += [entry.get("contraction") is None or entry["contraction"] >= 20.0 for entry in entries.values()]
    text = ", ".join(
        f"ϑ={label[6:]}: onset {_fmt(entry.get('onset'))}, contraction {_fmt(entry.get('contraction'))}"
        for label, entry in entries.items()
    )
    return Verdict("agrees" if all(holds) else "disagrees", text)


def _implicit_smaller(data: ScenarioData) -> Verdict:
    onsets = {label: data.margins.get(label, {}).get("onset") for label in ("ee", "ie", "et", "it")}
    value = {label: (v if v is not None else math.inf) for label, v in onsets.items()}
    holds = [value["ie"] < value["ee"], value["it"] < value["et"]]
    verdict = "agrees" if all(holds) else "partly" if any(holds) else "disagrees"
    return Verdict(verdict, "onsets " + ", ".join(f"{label.upper()} {_fmt(v)}" for label, v in onsets.items()))


def _it_small_decrease(data: ScenarioData) -> Verdict:
    it, ie = data.margins.get("it", {}).get("onset"), data.margins.get("ie", {}).get("onset")
    it_value = 20.0 if it is None else it
    ie_value = 20.0 if ie is None else ie
    holds = [it_value >= 0.9 * 20.0, ie_value <= 0.6 * 20.0]
    verdict = "agrees" if all(holds) else "partly" if any(holds) else "disagrees"
    return Verdict(verdict, f"IT onset {_fmt(it)} (≥ 18 = 90% of 2/T_s?), IE onset {_fmt(ie)} (≤ 12 = 60%?)")


def _second_order_better(data: ScenarioData) -> Verdict:
    notes, holds = [], []
    for second, first in (("et", "ee"), ("it", "ie")):
        alphas = [alpha for alpha in _common(data, (second, first)) if alpha > 0]
        gaps = _log_gap(data.series(first, "max_error_norm"), data.series(second, "max_error_norm"), alphas)
        better = [gap > 0 for gap in gaps]
        holds.extend(better)
        notes.append(
            f"{second.upper()} < {first.upper()} in max‖e‖ at {sum(better)}/{len(better)} α "
            f"(median log10 ratio {float(np.median(gaps)) if gaps else math.nan:+.2f})"
        )
    return _fraction_verdict(holds, "; ".join(notes))


def _theorem_below(data: ScenarioData) -> Verdict:
    implicit = {label: entry for label, entry in data.margins.items() if entry.get("implicit")}
    failing = [label for label, entry in implicit.items() if entry.get("theorem1_le_contraction") is False]
    text = ", ".join(
        f"{label}: {_fmt(entry.get('theorem1'))} ≤ {_fmt(entry.get('contraction'))}"
        for label, entry in implicit.items()
    )
    return Verdict("agrees" if not failing else "disagrees", text + (f"; fails for {failing}" if failing else ""))


def _budget_cause(data: ScenarioData) -> Verdict:
    if not data.budget_margins:
        return Verdict("n/a", "budget sweep not run")
    notes, holds = [], []
    for label, entry in data.budget_margins.items():
        paper_rule = data.margins.get(label, {})
        budget_onset, rule_onset, contraction = (
            entry.get("onset"),
            paper_rule.get("onset"),
            paper_rule.get("contraction"),
        )
        later = budget_onset is None or (rule_onset is not None and budget_onset > rule_onset)
        holds.append(later)
        notes.append(
            f"{label}: onset {_fmt(rule_onset)} with M = ⌊5(1+α)⌋, "
            f"{_fmt(budget_onset)} iterating to convergence, contraction lost at {_fmt(contraction)}"
        )
    verdict = "disagrees" if all(holds) else "partly" if any(holds) else "agrees"
    return Verdict(verdict, "; ".join(notes))


def _theta_to_ie(data: ScenarioData) -> Verdict:
    onset_09, onset_ie = data.margins.get("theta=0.9", {}).get("onset"), data.margins.get("ie", {}).get("onset")
    if onset_09 is None or onset_ie is None:
        return Verdict("n/a", f"onsets ϑ=0.9 {_fmt(onset_09)}, IE {_fmt(onset_ie)}")
    holds = onset_09 > onset_ie and onset_09 - onset_ie < 2.0
    return Verdict(
        "agrees" if holds else "disagrees",
        f"ϑ=0.9 onset {onset_09:g} > IE onset {onset_ie:g} (gap {onset_09 - onset_ie:.1f})",
    )


#: Every claim checked, in the order of the paper.
CLAIMS: tuple[Claim, ...] = (
    Claim(
        "explicit-stable",
        "Sec. 4, Fig. 1",
        "The explicit methods provide stable operation for α < 20.",
        _explicit_stable,
    ),
    Claim(
        "ie-onset",
        "Sec. 4, Fig. 1",
        "The tracking errors start to increase at α = 9.3 for IE.",
        _onset_claim("ie", 9.3),
    ),
    Claim(
        "it-onset",
        "Sec. 4, Fig. 1",
        "The tracking errors start to increase for IT at α = 18.5.",
        _onset_claim("it", 18.5),
    ),
    Claim(
        "iteration-cause",
        "Sec. 4",
        "The onsets of IE and IT happen because the iteration of Algorithm 1 becomes unstable "
        "(not because of the finite iteration budget M).",
        _budget_cause,
    ),
    Claim(
        "regular-similar",
        "Sec. 4, Fig. 1",
        "All four methods have similar performance in their stable region in the regular path direction.",
        _regular_similar,
    ),
    Claim(
        "euler-same",
        "Sec. 4, Fig. 1",
        "EE and IE have the same performance in the singular directions until IE becomes unstable.",
        _euler_same_singular,
    ),
    Claim(
        "et-better-low",
        "Sec. 4, Fig. 1",
        "For low α, ET is better than the Euler methods in the singular directions.",
        _et_better_low,
    ),
    Claim(
        "et-similar-high",
        "Sec. 4, Fig. 1",
        "For α > 6, ET's singular-direction performance becomes similar to the Euler methods'.",
        _et_similar_high,
    ),
    Claim(
        "it-two-orders",
        "Sec. 4, Fig. 1",
        "IT is at least two orders of magnitude better than the other methods in the singular directions "
        "(except α close to 0) until it becomes unstable.",
        _it_two_orders,
    ),
    Claim(
        "half-best",
        "Sec. 4, Fig. 2; Conclusions",
        "ϑ = 0.5 gives the best tracking (singular directions) among the ϑ-methods.",
        _half_best,
    ),
    Claim(
        "distance-order", "Sec. 4, Fig. 2", "As |ϑ − 0.5| grows, the singular-direction error grows.", _distance_order
    ),
    Claim(
        "pairs-same",
        "Sec. 4, Fig. 2",
        "The pairs ϑ ∈ {0.1, 0.9} and {0.35, 0.65} perform the same in their stable region.",
        _pairs_same,
    ),
    Claim(
        "low-theta-stable",
        "Sec. 4, Fig. 2",
        "For ϑ < 0.5 the iteration does not become unstable below α = 20.",
        _low_theta_stable,
    ),
    Claim(
        "theta065-onset",
        "Sec. 4, Fig. 2",
        "For ϑ = 0.65 the tracking error starts to increase at α = 14.5.",
        _onset_claim("theta=0.65", 14.5),
    ),
    Claim(
        "theta09-onset",
        "Sec. 4, Fig. 2",
        "For ϑ = 0.9 the tracking error starts to increase at α = 10.2.",
        _onset_claim("theta=0.9", 10.2),
    ),
    Claim("theta-to-ie", "Sec. 4", "As ϑ → 1 the margin tends to IE's (9.3).", _theta_to_ie),
    Claim(
        "second-order-better",
        "Conclusions",
        "Second-order methods (ET, IT) track better than first-order ones (EE, IE).",
        _second_order_better,
    ),
    Claim(
        "implicit-smaller-margin",
        "Sec. 3.1; Conclusions",
        "Implicit methods decrease the stability range (IE below EE, IT below ET).",
        _implicit_smaller,
    ),
    Claim(
        "it-small-decrease",
        "Conclusions",
        "The decrease of the margin is small for IT and large for IE.",
        _it_small_decrease,
    ),
    Claim(
        "theorem1-bounds",
        "Sec. 3, Theorem 1",
        "Theorem 1's bound lies below the gain at which the iteration stops contracting.",
        _theorem_below,
    ),
)


def check_claims(data: ScenarioData) -> list[dict[str, str]]:
    """Every claim's verdict for one scenario: ``[{key, source, claim, verdict, numbers}]``."""
    out = []
    for claim in CLAIMS:
        verdict = claim.check(data)
        out.append(
            {
                "key": claim.key,
                "source": claim.source,
                "claim": claim.text,
                "verdict": verdict.verdict,
                "numbers": verdict.numbers,
            }
        )
    return out


def claims_markdown(results: dict[str, list[dict[str, str]]]) -> str:
    """One Markdown table, one row per claim and one verdict column per scenario."""
    scenarios = list(results)
    header = "| claim | source | " + " | ".join(f"`{name}`" for name in scenarios) + " |"
    lines = [header, "|---|---|" + "---|" * len(scenarios)]
    for index, claim in enumerate(CLAIMS):
        cells = []
        for name in scenarios:
            entry = results[name][index]
            cells.append(f"**{entry['verdict']}**: {entry['numbers']}")
        lines.append(f"| {claim.text} | {claim.source} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
