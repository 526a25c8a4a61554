"""Tests of the stability margins: the onset rule on known data, and IE/IT onsets on fine local grids."""

from __future__ import annotations

import pytest

from clik_pin.paper.margins import margins
from clik_pin.study.stability import ONSET_FACTOR, onset
from clik_pin.paper.sweep import grid, sweep
from clik_pin.study.sweep import alpha_grid


def _rows(values: list[float], diverged_at: int | None = None) -> list[dict]:
    return [
        {"alpha": float(i), "max_error_norm": value, "diverged": i == diverged_at} for i, value in enumerate(values)
    ]


def test_onset_is_the_first_doubling_over_the_best_so_far() -> None:
    assert onset(_rows([1.0, 0.5, 0.4, 0.7, 0.81, 5.0])) == 4.0  # 0.81 > 2 × 0.4
    assert onset(_rows([1.0, 0.5, 0.4, 0.79])) is None
    assert onset(_rows([1.0, 0.5, 0.5], diverged_at=2)) == 2.0
    assert onset(_rows([1.0, float("nan")])) == 1.0
    assert ONSET_FACTOR == 2.0


def _local(method: str, scenario: str, start: float, stop: float) -> dict:
    points = grid([method], alpha_grid(start, stop, 0.1), scenarios=[scenario])
    return margins(sweep(points, workers=2, chunk_size=2))[method]


@pytest.mark.parametrize("scenario", ["paper", "paper-consistent"])
def test_implicit_euler_onset_lies_between_9_and_10(scenario: str) -> None:
    entry = _local("ie", scenario, 8.5, 10.5)
    assert entry["onset"] is not None and 9.0 <= entry["onset"] <= 10.0
    assert entry["paper"] == 9.3


def test_implicit_trapezoid_onset_lies_between_18_and_19_5_with_the_consistent_path() -> None:
    entry = _local("it", "paper-consistent", 17.5, 19.9)
    assert entry["onset"] is not None and 18.0 <= entry["onset"] <= 19.5


def test_implicit_trapezoid_onset_with_eq_51_as_printed_is_later() -> None:
    """A finding, not the paper: the small Δx_d of eq. (51) hides IT's rise until about 19.6."""
    entry = _local("it", "paper", 18.5, 20.0)
    assert entry["onset"] is not None and 19.0 < entry["onset"] <= 20.0


@pytest.mark.parametrize("scenario", ["paper", "paper-consistent"])
def test_it_singular_error_is_ten_times_below_ee_at_alpha_10(scenario: str) -> None:
    rows = {row["label"]: row for row in sweep(grid(["ee", "it"], [10.0], scenarios=[scenario]), executor=None)}
    assert rows["it"]["max_sin1"] * 10.0 <= rows["ee"]["max_sin1"]


def test_margins_entry_keys_and_explicit_methods() -> None:
    table = margins(sweep(grid(["ee", "ie"], [0.0, 5.0]), executor=None))
    for key in ("onset", "contraction", "theorem1", "paper"):
        assert key in table["ee"] and key in table["ie"]
    assert table["ee"]["contraction"] is None and table["ee"]["theorem1"] is None and table["ee"]["paper"] == 20.0
