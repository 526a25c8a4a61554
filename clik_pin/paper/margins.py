"""The reproduction's margins: :func:`clik_pin.study.margins.margins` beside the paper's own numbers."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from clik_pin.paper.constants import PAPER_MARGINS
from clik_pin.study.margins import margins as study_margins
from clik_pin.study.margins import markdown_table as study_markdown
from clik_pin.study.margins import text_table as study_text
from clik_pin.study.stability import ONSET_FACTOR

Entry = dict[str, Any]


def margins(rows: Iterable[dict[str, Any]], factor: float = ONSET_FACTOR) -> dict[str, Entry]:
    """The margins table of one scenario's sweep rows with the paper's values.

    Returns:
        :func:`clik_pin.study.margins.margins`'s entries with ``paper`` (the paper's margin
        [1/s] or ``None``: stable up to its grid's end) and ``paper_note`` (its words) after
        ``theorem1``.
    """
    table: dict[str, Entry] = {}
    for label, entry in study_margins(rows, factor).items():
        paper, note = PAPER_MARGINS.get(label, (None, "not in the paper"))
        ordered = {name: entry[name] for name in ("onset", "contraction", "contraction_measured", "theorem1")}
        table[label] = {**ordered, "paper": paper, "paper_note": note, **entry}
    return table


def _paper_markdown(label: str, entry: Entry) -> str:
    return f"{entry['paper']:g}" if entry["paper"] is not None else "> 20 (stable)"


def _paper_text(label: str, entry: Entry) -> str:
    return f"{entry['paper']:g}" if entry["paper"] is not None else "> 20"


def markdown_table(table: dict[str, Entry], order: Sequence[str] | None = None) -> str:
    """The margins as a Markdown table, with the paper's column."""
    return study_markdown(table, order, extra=[("paper", _paper_markdown)])


def text_table(table: dict[str, Entry], order: Sequence[str] | None = None) -> str:
    """The margins as a plain-text table, with the paper's column."""
    return study_text(table, order, extra=[("paper", _paper_text)])
