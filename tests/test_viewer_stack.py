"""Replay of a task stack (issue 22, item 5): each task its own path, trace, legend line and curve.

Held against independent truths: a relative task's desired path is its value mapped to the world
by frame B's placement (Pinocchio's ``SE3.act`` at each step), and the run's own actual value,
mapped the same way, lands on frame A's origin; traces are Pinocchio's forward kinematics and
centre of mass of ``q``; error curves are the norms of the task's rows per unit.
"""

from __future__ import annotations

import html as html_lib
import json
import re

import numpy as np
import pinocchio as pin
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import DampedLeastSquares
from clik_pin.result import load_result
from clik_pin.tasks import (
    CenterOfMassTask,
    OrientationTask,
    PoseTask,
    PositionTask,
    RelativePositionTask,
    StackedTask,
    TaskStack,
)
from clik_pin.viewer import TASK_COLORS, replay_html
from clik_pin.viewer.page import page_data
from clik_pin.viewer.replay import Replay
from clik_pin.viewer.tasks import task_tracks

Q0 = np.array([0.3, 0.5, -0.9])


@pytest.fixture(scope="module")
def elbow():
    return clik_pin.load_robot("elbow3r")


def elbow_stack(model) -> TaskStack:
    """Three tasks of three kinds on the 3-joint arm: the tip's position, the upper arm's
    orientation, the elbow's position in the turning first link's frame (one level, weighted)."""
    return TaskStack([
        StackedTask(PositionTask(model, "ee"), "tip", 1.0),
        StackedTask(OrientationTask(model, "link2"), "upper", 0.1),
        StackedTask(RelativePositionTask(model, "link3", "link1"), "elbow", 0.5),
    ])


def run_stack(robot, stack: TaskStack, offset=(0.2, -0.2, -0.2), member: str = "tip", q0=Q0):
    start = stack.value(robot.model.createData(), q0)
    target = start.copy()
    values = stack.member(member).values
    target[values.start:values.start + 3] += np.asarray(offset)
    return clik_pin.run(robot, None, target, q0, task=stack, inverse=DampedLeastSquares(0.05), warn=False)


@pytest.fixture(scope="module")
def stack_run(elbow):
    return run_stack(elbow, elbow_stack(elbow.model))


def test_a_relative_task_desired_path_lands_where_frame_b_puts_it(elbow, stack_run):
    model = elbow.model
    tracks = {t.name: t for t in task_tracks(model, stack_run)}
    elbow_task = tracks["elbow"]
    assert elbow_task.kind == "relative-position" and elbow_task.relative_to == "link1"
    entry = next(e for e in stack_run.params["stack"] if e["name"] == "elbow")
    v0 = entry["values"][0]
    data = model.createData()
    a, b = model.getFrameId("link3"), model.getFrameId("link1")
    moved = 0.0
    for k in range(0, len(stack_run.t), 7):
        pin.framesForwardKinematics(model, data, stack_run.q[k])
        placement_b = data.oMf[b]
        np.testing.assert_allclose(elbow_task.desired[k], placement_b.act(stack_run.x_desired[k, v0:v0 + 3]),
                                   rtol=0, atol=1e-12)
        # the run's own value of A in B, put in the world by B, is A's origin
        np.testing.assert_allclose(placement_b.act(stack_run.x[k, v0:v0 + 3]), data.oMf[a].translation,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(elbow_task.trace[k], data.oMf[a].translation, rtol=0, atol=1e-12)
        moved = max(moved, float(np.linalg.norm(elbow_task.desired[k] - elbow_task.desired[0])))
    # B moves, so the world desired path moves although the value in B is held
    assert np.ptp(stack_run.x_desired[:, v0:v0 + 3], axis=0).max() < 1e-12 and moved > 1e-3
    # and the value in B is not a world position: drawing x_desired as one would be far off
    assert np.linalg.norm(elbow_task.desired[0] - stack_run.x_desired[0, v0:v0 + 3]) > 0.1


def test_world_tasks_draw_their_value_and_orientation_tasks_only_their_trace(elbow, stack_run):
    model = elbow.model
    tracks = {t.name: t for t in task_tracks(model, stack_run)}
    data = model.createData()
    pin.framesForwardKinematics(model, data, stack_run.q[-1])
    tip, upper = tracks["tip"], tracks["upper"]
    np.testing.assert_array_equal(tip.desired, stack_run.x_desired[:, :3])
    np.testing.assert_allclose(tip.trace, stack_run.x[:, :3], rtol=0, atol=1e-12)  # FK is the run's value
    np.testing.assert_allclose(upper.trace[-1], data.oMf[model.getFrameId("link2")].translation, rtol=0, atol=1e-12)
    assert upper.desired is None
    assert [t.color for t in tracks.values()] == list(TASK_COLORS[:3])
    assert len({t.color for t in tracks.values()}) == 3


def test_error_curves_are_the_norms_of_each_task_rows_per_unit(elbow, stack_run):
    tracks = task_tracks(elbow.model, stack_run)
    for track, entry in zip(tracks, stack_run.params["stack"], strict=True):
        r0, r1 = entry["rows"]
        assert len(track.curves) == 1 and track.curves[0].unit == entry["axis_units"][0]
        np.testing.assert_allclose(track.curves[0].values, np.linalg.norm(stack_run.error[:, r0:r1], axis=1))
    assert [c.unit for t in tracks for c in t.curves] == ["m", "rad", "m"]
    final = {t.name: t.final_errors() for t in tracks}
    errors = {e["name"]: e["errors"] for e in stack_run.task_errors()}
    for name, per_unit in final.items():  # the norm of the rows lies between the largest |e| and √3 times it
        for unit, value in per_unit.items():
            assert errors[name][unit]["final"] <= value <= np.sqrt(3) * errors[name][unit]["final"] + 1e-15


def test_a_pose_task_has_a_metre_curve_and_a_radian_curve_and_the_com_its_own_trace():
    from clik_pin.arms import home_configuration

    panda = clik_pin.load_robot("panda")  # elbow3r has no masses: no centre of mass
    model = panda.model
    stack = TaskStack([StackedTask(PoseTask(model, "panda_hand"), "hand"),
                       StackedTask(CenterOfMassTask(model), "com", 0.2)])
    result = run_stack(panda, stack, offset=(0.0, 0.03, 0.0), member="com", q0=home_configuration(model, "panda"))
    pose, com = task_tracks(model, result)
    assert [(c.unit, len(c.values)) for c in pose.curves] == [("m", len(result.t)), ("rad", len(result.t))]
    np.testing.assert_allclose(pose.curves[0].values, np.linalg.norm(result.error[:, 0:3], axis=1))
    np.testing.assert_allclose(pose.curves[1].values, np.linalg.norm(result.error[:, 3:6], axis=1))
    for k in (0, len(result.t) // 2, len(result.t) - 1):
        np.testing.assert_allclose(com.trace[k], pin.centerOfMass(model, model.createData(), result.q[k]),
                                   rtol=0, atol=1e-12)
    v0 = result.params["stack"][1]["values"][0]
    np.testing.assert_array_equal(com.desired, result.x_desired[:, v0:v0 + 3])


def test_a_stack_that_does_not_fit_its_arrays_is_refused_by_name(elbow, stack_run):
    import dataclasses

    entries = [dict(e) for e in stack_run.params["stack"]]
    entries[2]["rows"] = [6, 12]
    bad = dataclasses.replace(stack_run, params={**stack_run.params, "stack": entries})
    with pytest.raises(InvalidArgument, match=r"task 'elbow': `rows` must be \[start, stop\).*<= 9"):
        Replay([bad])


def _page_data(page: str) -> dict:
    match = re.search(r'<script type="application/json" id="clik-pin-data">(.*?)</script>', page, re.S)
    assert match
    return json.loads(html_lib.unescape(match.group(1)).replace("<\\/", "</"))


def test_page_data_has_a_legend_line_and_curves_per_task(elbow, stack_run):
    single = clik_pin.run(elbow, "ee", stack_run.x_desired[-1, :3], Q0, warn=False)
    replay = Replay([stack_run, single, stack_run])
    data = page_data(replay)
    first, plain, second = data["runs"]
    assert "tasks" not in plain and plain["trace"]["p"]  # a run of one task: as before
    for run in (first, second):
        assert [(t["name"], t["kind"], t["where"], t["level"], t["weight"]) for t in run["tasks"]] == [
            ("tip", "position", "ee", 1, 1.0), ("upper", "orientation", "link2", 1, 0.1),
            ("elbow", "relative-position", "link3 in link1", 1, 0.5)]
        assert [list(t["final"]) for t in run["tasks"]] == [["m"], ["rad"], ["m"]]
        assert all(t["node"].startswith(run["group"] + "/tasks/") for t in run["tasks"])
        assert run["trace"]["p"] == []  # no run-level end-effector trace: x of a stack is not one point
    assert first["group"] != second["group"]  # one group per run
    assert data["runs"][0]["tasks"][2]["final"]["m"] == pytest.approx(
        np.linalg.norm(stack_run.error[-1, 6:9]), rel=1e-3)


def test_the_scene_has_each_task_under_its_run(elbow, stack_run):
    from clik_pin.viewer._meshcat import require_meshcat
    from clik_pin.viewer.recorder import RecordingWindow

    meshcat = require_meshcat()
    replay = Replay([stack_run, stack_run], layout="side-by-side")
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    replay.show(vis)
    text = b"".join(window.commands())
    for view in replay.views:
        for name in ("tip", "upper", "elbow"):
            assert f"/meshcat/{view.group}/tasks/{name}/now".encode() in text
        assert f"/meshcat/{view.group}/tasks/tip/desired path".encode() in text
        assert f"/meshcat/{view.group}/tasks/upper/desired path".encode() not in text  # orientation: no path
        assert f"/meshcat/{view.group}/ee trace".encode() not in text


def test_a_saved_stack_replays_from_the_cli(elbow, stack_run, tmp_path):
    path = stack_run.save(tmp_path / "stack.npz")
    assert load_result(path).params["stack"] == stack_run.params["stack"]
    out = tmp_path / "stack.html"
    assert main(["replay", str(path), str(path), "--html", str(out), "-q"]) == 0
    data = _page_data(out.read_text(encoding="utf-8"))
    assert [len(run["tasks"]) for run in data["runs"]] == [3, 3]
    assert replay_html([stack_run]).count("clik_pin/") > 0


# ---- in a real browser (headless Chromium, from disk) ------------------------------------------

def _task_lines(page: str) -> list[str]:
    """The text of each task line of the legend (``<li class="clik-task">``)."""
    items = re.findall(r'<li class="clik-task[^"]*"[^>]*>(.*?)</li>', page, re.S)
    return [html_lib.unescape(re.sub(r"<[^>]+>", "", item)) for item in items]


def test_a_three_task_stack_shows_a_legend_line_and_an_error_curve_per_task(stack_run, tmp_path):
    from browser import color_mask, dump_dom, require_chromium, screenshot

    require_chromium()
    page = tmp_path / "stack.html"
    page.write_text(replay_html([stack_run]), encoding="utf-8")
    k = 150
    dom = dump_dom(page, f"t={stack_run.t[k] - stack_run.t[0]:.3f}")
    lines = _task_lines(dom)
    assert len(lines) == 3, lines
    expected = [("tip · position · ee · level 1 · w=1", "m", slice(0, 3)),
                ("upper · orientation · link2 · level 1 · w=0.1", "rad", slice(3, 6)),
                ("elbow · relative-position · link3 in link1 · level 1 · w=0.5", "m", slice(6, 9))]
    for line, (head, unit, rows) in zip(lines, expected, strict=True):
        assert line.startswith(head), line
        match = re.search(r"‖e‖ = ([0-9.e+-]+) (m|rad) \(final ([0-9.e+-]+) (m|rad)\)", line)
        assert match and match.group(2) == match.group(4) == unit, line
        assert float(match.group(1)) == pytest.approx(np.linalg.norm(stack_run.error[k, rows]), rel=5e-3)
        assert float(match.group(3)) == pytest.approx(np.linalg.norm(stack_run.error[-1, rows]), rel=5e-3)
    curves = re.findall(r'<path [^>]*class="clik-curve"[^>]*>', dom)
    assert len(curves) == 3, curves
    strokes = [re.search(r'stroke="(#[0-9a-f]{6})"', c).group(1) for c in curves]
    assert strokes == [f"#{round(255 * c[0]):02x}{round(255 * c[1]):02x}{round(255 * c[2]):02x}"
                       for c in TASK_COLORS[:3]]
    # the moving tasks' traces are on screen in their colours (arms hidden; the upper arm's frame
    # sits on the first joint's axis, at the world origin, a point under the axes)
    pixels = screenshot(page, tmp_path / "stack.png", "t=2.5&hide=arms", size=(800, 900))[:-200].copy()
    pixels[:120, :40] = 255  # the legend's swatches
    for color in (TASK_COLORS[0], TASK_COLORS[2]):
        assert color_mask(pixels, color[:3], tol=0.25).sum() > 100, color


def test_two_stacks_overlaid_keep_one_legend_group_per_run(stack_run, tmp_path):
    from browser import dump_dom, require_chromium

    require_chromium()
    page = tmp_path / "two.html"
    page.write_text(replay_html([stack_run, stack_run], labels=["first", "second"]), encoding="utf-8")
    dom = dump_dom(page, "t=1")
    legend = re.search(r'<ul id="clik-legend">(.*?)</ul>', dom, re.S).group(1)
    items = re.findall(r'<li( class="clik-task[^"]*")?[^>]*>', legend)
    # a run's line, its three tasks, the next run's line, its three tasks
    assert [bool(cls) for cls in items] == [False, True, True, True, False, True, True, True]
    assert len(re.findall(r'class="clik-curve"', dom)) == 6


def test_a_masked_out_axis_is_drawn_where_the_task_is():
    """talos's centre of mass held in x and y only: its desired height is the trace's, x and y the target's."""
    from clik_pin import defaults
    from clik_pin.tasks import MaskedTask

    talos = clik_pin.load_robot("talos")
    model = talos.model
    stack = TaskStack([StackedTask(PoseTask(model, "left_sole_link"), "left_foot"),
                       StackedTask(MaskedTask(CenterOfMassTask(model), [1, 1, 0]), "com"),
                       StackedTask(PositionTask(model, "gripper_left_base_link"), "hand", 1.0, 2)])
    q0 = defaults.start_posture(talos).q
    target = stack.value(model.createData(), q0).copy()
    target[stack.member("hand").values] += [0.10, 0.0, 0.0]
    result = clik_pin.run(talos, None, target, q0, task=stack, free_base=True, warn=False)
    com = task_tracks(model, result)[1]
    v0 = result.params["stack"][1]["values"][0]
    np.testing.assert_array_equal(com.desired[:, :2], result.x_desired[:, v0:v0 + 2])
    np.testing.assert_array_equal(com.desired[:, 2], com.trace[:, 2])
    assert np.ptp(com.trace[:, 2]) > 1e-4  # the height moved: drawing x_desired's z would be off


def test_live_play_of_a_stack_draws_each_task(elbow, stack_run, tmp_path):
    from test_viewer_live import object_paths, scene_commands

    from clik_pin.viewer import LiveReplay, ViewerServer

    with ViewerServer() as server:
        live = LiveReplay(server.visualizer, elbow, label="stack", trace_every=50)
        live.play(stack_run, speed=float("inf"))
        paths = object_paths(scene_commands(server))
    root = "/meshcat/clik_pin/stack"
    for name in ("tip", "upper", "elbow"):
        assert f"{root}/tasks/{name}/trace" in paths and f"{root}/tasks/{name}/now" in paths
    assert f"{root}/tasks/elbow/desired path" in paths and f"{root}/tasks/upper/desired path" not in paths
    assert f"{root}/ee trace" not in paths and f"{root}/ee" not in paths
    # and from the CLI (the live viewer of a saved stack)
    path = stack_run.save(tmp_path / "stack.npz")
    assert main(["replay", str(path), "--live", "--no-wait", "-q"]) == 0
