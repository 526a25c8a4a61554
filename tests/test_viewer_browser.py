"""The HTML replay, opened from disk in headless Chromium (network blocked), explains the run.

Each page is opened at two animation times (``#t=...``, the page opens paused there) and
what it shows is read back: pixels from screenshots, text and plot geometry from the DOM.
"""

from __future__ import annotations

import dataclasses
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from browser import bounding_box, color_mask, dump_dom, require_chromium, screenshot

from clik_pin.paper import run_scenario
from clik_pin.simulate import run
from clik_pin.viewer import ARM_COLORS, PATH_COLOR, external_references, write_replay_html
from clik_pin.viewer.replay import GHOST_OPACITY

ARM_PIXELS_MIN = 400  # the elbow arm covers thousands of px at 800x600
PATH_PIXELS_MIN = 20  # the desired path, partly hidden by the arm
MOVED_PIXELS_MIN = 300  # arm pixels that change between the first and the last step
#: The page's panel under the 3-D view (controls and error plot) is at most this high [px].
PANEL_HEIGHT_MAX = 200
#: The framed arm and path span at least this share of the 3-D view's width or height.
FRAMED_SHARE_MIN = 0.5
#: The legend's colour swatches lie inside this top-left corner (rows, columns) [px].
LEGEND_SWATCHES = (120, 40)
#: Readouts are printed with 3 significant digits.
READOUT_RTOL = 5e-3


class Elements(HTMLParser):
    """Collect the elements of a page: tag, attributes and text, by id and by class."""

    def __init__(self, page: str) -> None:
        super().__init__()
        self.by_id: dict[str, dict] = {}
        self.by_class: dict[str, list[dict]] = {}
        self._open: list[dict] = []
        self.feed(page)

    def handle_starttag(self, tag, attrs):
        element = {"tag": tag, "attrs": dict(attrs), "text": ""}
        if "id" in element["attrs"]:
            self.by_id[element["attrs"]["id"]] = element
        for name in (element["attrs"].get("class") or "").split():
            self.by_class.setdefault(name, []).append(element)
        if tag not in ("meta", "input", "br", "img", "link"):
            self._open.append(element)

    def handle_endtag(self, tag):
        while self._open:
            if self._open.pop()["tag"] == tag:
                break

    def handle_data(self, data):
        for element in self._open:
            element["text"] += data


@pytest.fixture(scope="module")
def paper_runs():
    return [run_scenario("paper", method=m, alpha=10.0) for m in ("it", "ee")]


@pytest.fixture(scope="module")
def one_run_page(tmp_path_factory, paper_runs) -> Path:
    require_chromium()
    return write_replay_html(paper_runs[:1], tmp_path_factory.mktemp("replay") / "replay.html")


def view_mask(pixels: np.ndarray) -> np.ndarray:
    """Pixels of the 3-D view (above the panel) showing the arm (its colour) or the path."""
    mask = color_mask(pixels, ARM_COLORS[0][:3]) | color_mask(pixels, PATH_COLOR[:3], tol=0.35)
    mask[pixels.shape[0] - PANEL_HEIGHT_MAX:] = False
    return mask


def test_page_is_self_contained(one_run_page):
    page = one_run_page.read_text(encoding="utf-8")
    assert external_references(page) == []
    assert "MeshCat.Viewer" in page  # the viewer script is embedded
    assert "<script src" not in page.lower()


def test_camera_is_framed_on_the_arm_and_the_path(one_run_page, tmp_path):
    pixels = screenshot(one_run_page, tmp_path / "first.png", "t=0")
    box = bounding_box(view_mask(pixels))
    assert box is not None, "neither arm nor path is visible"
    _, _, height, width = box
    view_height = pixels.shape[0] - PANEL_HEIGHT_MAX
    share = max(height / view_height, width / pixels.shape[1])
    assert share > FRAMED_SHARE_MIN, f"arm and path span only {share:.0%} of the view ({box})"


def test_arm_and_path_are_drawn_and_the_arm_moves(one_run_page, paper_runs, tmp_path):
    result = paper_runs[0]
    first = screenshot(one_run_page, tmp_path / "first.png", "t=0")
    last = screenshot(one_run_page, tmp_path / "last.png", f"t={result.t[-1] - result.t[0]:.3f}")
    arm_first = color_mask(first, ARM_COLORS[0][:3])
    arm_last = color_mask(last, ARM_COLORS[0][:3])
    path = color_mask(first, PATH_COLOR[:3], tol=0.35)
    assert arm_first.sum() > ARM_PIXELS_MIN, f"arm pixels: {arm_first.sum()}"
    assert arm_last.sum() > ARM_PIXELS_MIN, f"arm pixels: {arm_last.sum()}"
    assert path.sum() > PATH_PIXELS_MIN, f"path pixels: {path.sum()}"
    moved = np.logical_xor(arm_first, arm_last).sum()
    assert moved > MOVED_PIXELS_MIN, f"only {moved} arm pixels changed"


def _readout(page: str) -> tuple[float, int, int]:
    text = Elements(page).by_id["clik-time"]["text"]
    match = re.search(r"t = ([0-9.]+) s\s+·\s+k = (\d+) / (\d+)", text)
    assert match, f"no time readout in {text!r}"
    return float(match.group(1)), int(match.group(2)), int(match.group(3))


def _legend(page: str) -> list[str]:
    legend = Elements(page).by_id["clik-legend"]["text"]
    return [line for line in re.split(r"(?=elbow3r ·)", legend) if line.strip()]


def _error_readout(line: str) -> float:
    match = re.search(r"‖e‖ = ([0-9.e+-]+)", line)
    assert match, f"no error readout in {line!r}"
    return float(match.group(1))


def test_legend_and_time_readout_follow_the_animation(tmp_path, paper_runs):
    require_chromium()
    html = write_replay_html(paper_runs, tmp_path / "compare.html")
    dt = paper_runs[0].params["dt"]
    seen = {}
    for time in (0.5, 2.0):
        page = dump_dom(html, f"t={time}")
        t, k, n = _readout(page)
        assert t == pytest.approx(time)
        assert k == round(time / dt) and n == paper_runs[0].n_steps  # k = t / T_s
        lines = _legend(page)
        assert len(lines) == len(paper_runs)
        for line, result in zip(lines, paper_runs, strict=True):
            assert f"· {result.params['method']} ·" in line and "α=10" in line
            assert f"· {result.status} ·" in line and result.status == "missed"  # the paper reading ends 3 cm off
            assert _error_readout(line) == pytest.approx(np.linalg.norm(result.error[k]), rel=READOUT_RTOL)
        seen[time] = (t, k, lines)
    assert seen[0.5] != seen[2.0]


def test_plot_cursor_moves_along_a_linear_time_axis(one_run_page, paper_runs):
    duration = paper_runs[0].t[-1] - paper_runs[0].t[0]
    x = {}
    for time in (0.0, 0.5, 2.0):
        elements = Elements(dump_dom(one_run_page, f"t={time}"))
        x[time] = float(elements.by_id["clik-cursor"]["attrs"]["x1"])
        curves = elements.by_class["clik-curve"]
        assert len(curves) == 1 and curves[0]["attrs"]["d"].startswith("M")
    assert x[0.0] < x[0.5] < x[2.0]
    ratio = (x[2.0] - x[0.0]) / (x[0.5] - x[0.0])
    assert ratio == pytest.approx(2.0 / 0.5, rel=0.02), ratio  # pixels ∝ time
    assert duration > 2.0


def test_trace_grows_with_the_animation(one_run_page, tmp_path):
    """With the arms hidden, the arm colour is the trace (and the small end-effector marker)."""
    counts = []
    for time in (0.5, 2.5):
        pixels = screenshot(one_run_page, tmp_path / f"trace{time}.png", f"t={time}&hide=arms")
        counts.append(int(color_mask(pixels[: pixels.shape[0] - PANEL_HEIGHT_MAX], ARM_COLORS[0][:3]).sum()))
    assert counts[1] > 1.5 * counts[0] and counts[1] - counts[0] > 200, counts


def test_overlaid_identical_runs_blend_instead_of_fighting(tmp_path, paper_runs):
    """The same run twice: every pixel of the arm shows the ghost over it, none the bare arm."""
    require_chromium()
    html = write_replay_html([paper_runs[0], paper_runs[0]], tmp_path / "same.html")
    pixels = screenshot(html, tmp_path / "same.png", "t=1.5")[:-PANEL_HEIGHT_MAX]
    base, ghost = np.array(ARM_COLORS[0][:3]), np.array(ARM_COLORS[1][:3])
    blend = GHOST_OPACITY * ghost + (1 - GHOST_OPACITY) * base
    bare = color_mask(pixels, tuple(base), tol=0.12).sum()
    blended = color_mask(pixels, tuple(blend), tol=0.12).sum()
    assert blended > ARM_PIXELS_MIN and bare < 0.05 * blended, (bare, blended)


def test_side_by_side_comparison_draws_two_coloured_arms(tmp_path, paper_runs):
    require_chromium()
    html = write_replay_html(paper_runs, tmp_path / "compare.html", layout="side-by-side")
    pixels = screenshot(html, tmp_path / "compare.png", "t=1.5")[:-PANEL_HEIGHT_MAX].copy()
    pixels[:LEGEND_SWATCHES[0], :LEGEND_SWATCHES[1]] = 255  # the legend's colour swatches
    columns = []
    for color in ARM_COLORS[:2]:
        mask = color_mask(pixels, color[:3])
        assert mask.sum() > ARM_PIXELS_MIN / 2, f"{color}: {mask.sum()} px"
        columns.append(np.nonzero(mask)[1])
    # apart, not overlapping (percentiles: the thin red x axis at the origin looks orange-ish)
    first, second = sorted(columns, key=np.median)
    assert np.percentile(first, 98) < np.percentile(second, 2), (np.median(first), np.median(second))


def test_warnings_and_status_are_on_the_time_axis(tmp_path, paper_runs):
    """A result carrying the status/warnings contract: each warning is a marker, the status in the legend."""
    require_chromium()
    base = paper_runs[0]
    n_steps = base.n_steps
    saturated = np.zeros((n_steps, base.q.shape[1]), dtype=bool)
    saturated[10:14, 1] = True
    saturated[20, 0] = True

    @dataclasses.dataclass(frozen=True, eq=False)
    class Limited(type(base)):  # type: ignore[misc]
        status: str = "limited"
        warnings: tuple = ({"step": 5, "kind": "near-singular", "message": "sigma_min small"},
                           {"step": 11, "kind": "limit", "message": "joint 2 at its limit"})
        saturated: np.ndarray = dataclasses.field(default_factory=lambda: saturated)

    contract = {"status", "warnings", "saturated", "task_scale"}  # the subclass's defaults, not the base's
    limited = Limited(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base) if f.name not in contract})
    html = write_replay_html([limited], tmp_path / "limited.html")
    elements = Elements(dump_dom(html, "t=1"))
    marks = elements.by_class["clik-warning"]
    assert len(marks) == 2
    assert "near-singular at k=5" in marks[0]["text"] and "joint 2" in marks[1]["text"]
    assert len(elements.by_class["clik-limited"]) == 2  # steps 10..13 and step 20
    assert "limited" in elements.by_class["clik-status"][0]["text"]
    xs = [float(re.match(r"M([0-9.]+)", m["attrs"]["d"]).group(1)) for m in marks]
    assert xs[0] < xs[1]  # k=5 before k=11


def test_the_page_plays_by_itself_at_the_speed_of_its_clock(one_run_page, paper_runs):
    """Opened without a time, the page plays: 1 s more virtual time is 1 s more of the run."""
    dt = paper_runs[0].params["dt"]
    seen = []
    for budget_ms in (1200, 2200):
        t, k, _ = _readout(dump_dom(one_run_page, budget_ms=budget_ms))
        assert 0 < t <= budget_ms / 1000
        assert k == int(t / dt + 1e-6)
        seen.append(t)
    assert seen[1] - seen[0] == pytest.approx(1.0, abs=0.1)


def test_three_panda_arms_from_shared_meshes_are_all_drawn(tmp_path):
    """Three arms of one mesh robot: each parsed mesh serves all three (one upload, three arms)."""
    import clik_pin
    from clik_pin.arms import home_configuration

    require_chromium()
    robot = clik_pin.load_robot("panda")
    q0 = home_configuration(robot.model, "panda")
    task = clik_pin.PositionTask(robot.model, "panda_hand")
    x0 = np.asarray(task.value(robot.model.createData(), q0))
    path = clik_pin.circle(x0 - [0.15, 0.0, 0.0], 0.15, 100, 0.01)
    results = [run(robot, "panda_hand", path, q0, method=m, alpha=20.0) for m in ("ee", "it", "ie")]
    html = write_replay_html(results, tmp_path / "panda.html", robot, layout="side-by-side")
    pixels = screenshot(html, tmp_path / "panda.png", "t=0.5")[:-PANEL_HEIGHT_MAX].copy()
    pixels[:LEGEND_SWATCHES[0], :LEGEND_SWATCHES[1]] = 255
    for color in ARM_COLORS[:3]:
        assert color_mask(pixels, color[:3], tol=0.3).sum() > ARM_PIXELS_MIN, color


#: A user's click at the middle of the plot's time axis, then a switch to a linear error axis.
CLICK_MIDDLE_AND_LINEAR = """<script>
setTimeout(function () {
  var plot = document.getElementById("clik-plot");
  var axis = plot.querySelector("svg rect").getBoundingClientRect();
  var at = {clientX: axis.left + 0.5 * axis.width, clientY: axis.top + 0.5 * axis.height, bubbles: true};
  plot.dispatchEvent(new MouseEvent("mousedown", at));
  window.dispatchEvent(new MouseEvent("mouseup", at));
  var log = document.getElementById("clik-log");
  log.checked = false;
  log.dispatchEvent(new Event("change"));
}, 500);
</script>"""


def test_clicking_the_plot_seeks_and_the_error_axis_switches_to_linear(one_run_page, paper_runs, tmp_path):
    duration = paper_runs[0].t[-1] - paper_runs[0].t[0]
    page = one_run_page.read_text(encoding="utf-8")
    clicked = tmp_path / "clicked.html"
    clicked.write_text(page.replace("</body>", CLICK_MIDDLE_AND_LINEAR + "</body>"), encoding="utf-8")
    before = Elements(dump_dom(one_run_page, "t=0.3"))
    after_page = dump_dom(clicked, "t=0.3", budget_ms=2500)
    after = Elements(after_page)
    t, _, _ = _readout(after_page)
    assert t == pytest.approx(duration / 2, abs=duration / 200)  # a pixel or so of the axis
    assert "play" in after.by_id["clik-play"]["text"]  # seeking pauses
    ticks = lambda e: [x["text"] for x in e.by_class.get("clik-tick", [])]  # noqa: E731
    assert any("e-" in label for label in ticks(before)) and not any("e-" in label for label in ticks(after))


def test_arrow_keys_step_one_step(one_run_page, paper_runs, tmp_path):
    dt = paper_runs[0].params["dt"]
    press = ('<script>setTimeout(function () { ["ArrowRight", "ArrowRight", "ArrowLeft", "ArrowRight"].forEach('
             'function (key) { window.dispatchEvent(new KeyboardEvent("keydown", {key: key})); }); }, 500);</script>')
    pressed = tmp_path / "pressed.html"
    pressed.write_text(one_run_page.read_text(encoding="utf-8").replace("</body>", press + "</body>"), encoding="utf-8")
    t, k, _ = _readout(dump_dom(pressed, "t=1.0", budget_ms=2500))
    assert k == round(1.0 / dt) + 2 and t == pytest.approx(k * dt)
