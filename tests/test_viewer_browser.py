"""The HTML replay, opened from disk in headless Chromium, shows and moves the arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from browser import color_mask, require_chromium, screenshot

from clik_pin.simulate import run
from clik_pin.viewer import ARM_COLORS, PATH_COLOR, external_references, write_replay_html
from clik_pin.paper import run_scenario

ARM_PIXELS_MIN = 400  # the elbow arm covers thousands of px at 800x600
PATH_PIXELS_MIN = 20  # a 1-px polyline over a few hundred px, partly hidden by the arm
MOVED_PIXELS_MIN = 300  # arm pixels that change between the first and the last step


@pytest.fixture(scope="module")
def replay_page(tmp_path_factory) -> tuple[Path, object]:
    require_chromium()
    result = run_scenario("paper", method="it", alpha=10.0)
    out = tmp_path_factory.mktemp("replay") / "replay.html"
    write_replay_html([result], out)
    return out, result


def test_page_is_self_contained(replay_page):
    page = replay_page[0].read_text(encoding="utf-8")
    assert external_references(page) == []
    assert "MeshCat.Viewer" in page  # the viewer script is embedded
    assert "<script src" not in page.lower()


def test_arm_and_path_are_drawn_and_the_arm_moves(replay_page, tmp_path):
    html, result = replay_page
    first = screenshot(html, tmp_path / "first.png", "t=0")
    last = screenshot(html, tmp_path / "last.png", f"t={result.t[-1] - result.t[0]:.3f}")
    arm_first = color_mask(first, ARM_COLORS[0][:3])
    arm_last = color_mask(last, ARM_COLORS[0][:3])
    path = color_mask(first, PATH_COLOR[:3], tol=0.35)
    assert arm_first.sum() > ARM_PIXELS_MIN, f"arm pixels: {arm_first.sum()}"
    assert arm_last.sum() > ARM_PIXELS_MIN, f"arm pixels: {arm_last.sum()}"
    assert path.sum() > PATH_PIXELS_MIN, f"path pixels: {path.sum()}"
    moved = np.logical_xor(arm_first, arm_last).sum()
    assert moved > MOVED_PIXELS_MIN, f"only {moved} arm pixels changed"


def test_comparison_draws_two_coloured_arms(tmp_path):
    require_chromium()
    results = [run_scenario("paper", method=m, alpha=10.0) for m in ("ee", "it")]
    html = write_replay_html(results, tmp_path / "compare.html")
    pixels = screenshot(html, tmp_path / "compare.png", "t=1.5")
    for color in ARM_COLORS[:2]:
        count = color_mask(pixels, color[:3]).sum()
        assert count > ARM_PIXELS_MIN / 4, f"{color}: {count} px"
