"""Unit tests of the replay viewer: bad inputs, key frames, the offline recorder."""

from __future__ import annotations

import dataclasses

import meshcat
import numpy as np
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.exceptions import InvalidArgument, RobotLoadError
from clik_pin.paper import run_scenario
from clik_pin.simulate import run
from clik_pin.viewer import Replay, external_references, replay_html, write_replay_html
from clik_pin.viewer.animation import key_indices
from clik_pin.viewer.recorder import RecordingWindow


@pytest.fixture(scope="module")
def paper_run():
    return run_scenario("paper", method="it", alpha=10.0)


def test_missing_result_file_is_one_line_usage_error(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "nope.npz"), "--html", str(tmp_path / "o.html")]) == 2
    err = capsys.readouterr().err.strip()
    assert "does not exist" in err and "\n" not in err


def test_not_a_result_file_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, a=np.zeros(3))
    text = tmp_path / "text.npz"
    text.write_text("hello")
    for path in (bad, text):
        assert main(["replay", str(path), "--html", str(tmp_path / "o.html")]) == 2
        assert "not a clik_pin result" in capsys.readouterr().err


def test_usage_errors_exit_2(tmp_path):
    assert main(["replay", "run.npz", "--port", "0"]) == 2
    assert main(["replay"]) == 2


def test_help_has_a_working_example(capsys):
    assert main(["replay", "--help"]) == 0
    assert "clik-pin replay run.npz" in capsys.readouterr().out


def test_robot_that_cannot_be_loaded(paper_run, tmp_path, capsys):
    broken = dataclasses.replace(paper_run, params={**paper_run.params, "robot": "no_such_robot"})
    with pytest.raises(RobotLoadError, match="no_such_robot"):
        replay_html([broken])
    path = broken.save(tmp_path / "broken.npz")
    assert main(["replay", str(path), "--html", str(tmp_path / "o.html")]) == 2
    assert "no_such_robot" in capsys.readouterr().err


def test_results_of_different_robots_are_refused(paper_run):
    panda = clik_pin.load_robot("panda").describe()
    other = dataclasses.replace(paper_run, params={**paper_run.params, "robot": "panda"},
                                meta={**paper_run.meta, "robot": panda})
    with pytest.raises(InvalidArgument, match="same robot"):
        Replay([paper_run, other])


def test_bad_shapes_are_refused(paper_run):
    with pytest.raises(InvalidArgument, match="at least one"):
        Replay([])
    short = dataclasses.replace(paper_run, x=paper_run.x[:, :2])
    with pytest.raises(InvalidArgument, match="`x` must have shape"):
        Replay([short])
    from types import SimpleNamespace

    fields = {f.name: getattr(paper_run, f.name) for f in dataclasses.fields(paper_run)}
    no_error = SimpleNamespace(**{**fields, "error": paper_run.error[:-1]})  # a result-like object
    with pytest.raises(InvalidArgument, match="`error` must have shape"):
        replay_html([no_error])
    wrong_nq = dataclasses.replace(paper_run, q=np.zeros((len(paper_run.t), 5)))
    with pytest.raises(InvalidArgument, match="nq=3"):
        Replay([wrong_nq])
    with pytest.raises(InvalidArgument, match="not a clik_pin Result|has no `t`"):
        Replay([object()])


def test_unwritable_output(paper_run, tmp_path):
    from clik_pin.exceptions import OutputError

    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OutputError):
        write_replay_html([paper_run], blocker / "sub" / "o.html")


def test_key_indices_keep_ends():
    t = np.linspace(0.0, 10.0, 10001)
    idx = key_indices(t, 100)
    assert idx[0] == 0 and idx[-1] == 10000 and len(idx) <= 100
    assert np.array_equal(key_indices(t[:50], 100), np.arange(50))
    with pytest.raises(InvalidArgument):
        key_indices(t, 1)


def test_keys_at_run_time_stamps(paper_run):
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    replay = Replay([paper_run])
    replay.draw(vis)
    anim = replay.animation(vis)
    lowered = anim.lower()
    times = {k["time"] for clip in lowered for track in clip["clip"]["tracks"] for k in track["keys"]}
    np.testing.assert_allclose(sorted(times), paper_run.t - paper_run.t[0], rtol=0, atol=1e-12)
    assert all(clip["clip"]["fps"] == 1 for clip in lowered)  # key time = seconds


def test_legend_names_in_scene_tree(paper_run):
    other = run_scenario("paper", method="ee", alpha=10.0)
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    Replay([paper_run, other, other]).draw(vis)
    paths = window.paths()
    for name in ("it α=10", "ee α=10", "ee α=10 #2"):
        assert f"/meshcat/clik_pin/{name}/ee trace" in paths


def test_external_references_detects_loads():
    assert external_references('<script src="https://x.org/a.js"></script>')
    assert external_references("<style>@import 'x.css';</style>")
    assert external_references('<link href="//cdn.example/x.css">')
    assert not external_references('<svg xmlns="http://www.w3.org/2000/svg"></svg>')


def test_panda_replay_from_the_cli_embeds_its_meshes_and_loads_nothing(tmp_path):
    """A real robot: example-robot-data meshes come from the installed package, no network."""
    import clik_pin
    from clik_pin.arms import home_configuration

    robot = clik_pin.load_robot("panda")
    q0 = home_configuration(robot.model, "panda")
    task = clik_pin.PositionTask(robot.model, "panda_hand")
    path = clik_pin.straight_line(task.value(robot.model.createData(), q0), [0.0, 0.1, 0.0], 10, 0.1)
    saved = run(robot, "panda_hand", path, q0, method="it", alpha=5.0).save(tmp_path / "panda.npz")
    page = tmp_path / "panda.html"
    assert main(["replay", str(saved), "--html", str(page)]) == 0
    text = page.read_text(encoding="utf-8")
    window = RecordingWindow()
    Replay([clik_pin.load(saved)]).draw(meshcat.Visualizer(window=window))
    mesh_paths = [p for p in window.paths() if "/robot/" in p]
    assert len(mesh_paths) >= robot.visual_model.ngeoms  # every visual geometry of the arm is drawn
    assert not external_references(text)
    assert page.stat().st_size > 1_000_000  # the meshes are embedded in the page itself


def test_desired_path_tube_follows_the_path():
    """Each tube cylinder's axis (meshcat's y) runs along its path segment, centred on it."""
    from clik_pin.viewer.scene import MAX_TUBE_SEGMENTS, _rotation_y_to, draw_tube

    rng = np.random.default_rng(5)
    for _ in range(20):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        rotation = _rotation_y_to(direction)
        np.testing.assert_allclose(rotation @ [0.0, 1.0, 0.0], direction, atol=1e-12)
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    window = RecordingWindow()
    points = np.cumsum(rng.normal(size=(5000, 3)), axis=0)
    draw_tube(meshcat.Visualizer(window=window)["tube"], points, 0.01, (0.0, 1.0, 0.0, 1.0))
    segments = [path for path in window.paths() if "/segment " in path]
    assert 0 < len(set(segments)) <= MAX_TUBE_SEGMENTS  # long paths are thinned


# -- the replay page: framing, data, sizes -----------------------------------------------


def test_framing_holds_every_point_and_looks_at_a_planar_motion_face_on():
    from clik_pin.viewer.framing import FACE_ON_WEIGHT, frame_clouds, view_direction

    rng = np.random.default_rng(7)
    normal = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])  # a tilted plane seen from above
    basis = np.linalg.svd(normal[None, :])[2][1:]  # two unit vectors orthogonal to the normal
    points = rng.normal(size=(500, 2)) @ basis + [0.3, -0.2, 0.5]
    direction = view_direction(points)
    np.testing.assert_allclose(np.linalg.norm(direction), 1.0, rtol=0, atol=1e-12)
    # w·n + (1-w)·d0 with n·d0 >= 0, normalised: its cosine to n is at least w
    assert direction @ normal >= FACE_ON_WEIGHT - 1e-9
    framing = frame_clouds([points[:250], points[250:]], direction)
    assert np.all(np.linalg.norm(points - framing.center, axis=1) <= framing.radius)
    assert np.all(points >= framing.lower) and np.all(points <= framing.upper)
    assert framing.ground_z <= points[:, 2].min()


def test_side_by_side_offsets_separate_the_runs():
    from clik_pin.viewer.framing import side_by_side_offsets

    rng = np.random.default_rng(3)
    cloud = rng.uniform(-0.4, 0.4, size=(300, 3))
    direction = np.array([1.0, 0.0, 0.3]) / np.linalg.norm([1.0, 0.0, 0.3])
    offsets = side_by_side_offsets([cloud, cloud, cloud], direction)
    across = np.cross([0.0, 0.0, 1.0], direction)
    across /= np.linalg.norm(across)
    spans = sorted(((cloud + o) @ across).min() for o in offsets)
    width = np.ptp(cloud @ across)
    assert all(b - a > width for a, b in zip(spans, spans[1:], strict=False))  # no overlap
    np.testing.assert_allclose(np.sum(offsets, axis=0), 0.0, atol=1e-12)  # centred
    assert all(abs(o @ direction) < 1e-12 for o in offsets)  # across the view, not along it


def test_page_data_tells_each_run_its_error_and_warnings(paper_run):
    from clik_pin.viewer.page import page_data, run_status

    @dataclasses.dataclass(frozen=True, eq=False)
    class WithContract(type(paper_run)):  # type: ignore[misc]
        status: str = "missed"
        warnings: tuple = ({"step": 7, "kind": "near-singular", "message": "close to singular"},
                           {"step": None, "kind": "near-singular-start", "message": "starts close"})
        task_scale: np.ndarray = dataclasses.field(
            default_factory=lambda: np.where(np.arange(30) // 3 == 4, 0.5, 1.0))

    contract = {"status", "warnings", "saturated", "task_scale"}  # the subclass's defaults, not the base's
    fields = {f.name: getattr(paper_run, f.name) for f in dataclasses.fields(paper_run) if f.name not in contract}
    rich = WithContract(**fields)
    replay = Replay([paper_run, rich])
    data = page_data(replay)
    plain, marked = data["runs"]
    # the paper's reading of eq. (51) ends off its line: the page shows that run's own verdict
    assert plain["status"] == run_status(paper_run) == paper_run.status == "missed"
    assert [(w["k"], w["kind"]) for w in plain["warnings"]] == [(paper_run.n_steps, "missed")]
    assert marked["status"] == "missed"
    dt = paper_run.params["dt"]
    assert [w["t"] for w in marked["warnings"]] == pytest.approx([7 * dt, 0.0])
    assert marked["limited"] == [pytest.approx([12 * dt, 15 * dt])]  # steps 12..14 scaled
    np.testing.assert_allclose(plain["plot"]["e"], np.linalg.norm(paper_run.error, axis=1), rtol=1e-3)
    np.testing.assert_allclose(np.reshape(plain["trace"]["p"], (-1, 3)), paper_run.x[:, :3], atol=1e-6)
    assert data["duration"] == pytest.approx(paper_run.t[-1] - paper_run.t[0])
    assert data["errorUnit"] == "m" and data["runs"][1]["ghost"] and not data["runs"][0]["ghost"]
    # an older file's result: no status of its own, so the stop decides it
    unset = {"status": ""} if "status" in {f.name for f in dataclasses.fields(paper_run)} else {}
    stopped = dataclasses.replace(paper_run, diverged=True, stop_step=12, stop_reason="singular Jacobian", **unset)
    assert run_status(stopped) == "diverged"
    assert page_data(Replay([stopped]))["runs"][0]["warnings"][-1]["kind"] == "stopped"


def test_plot_series_keeps_the_peaks():
    from clik_pin.viewer.page import plot_series

    t = np.linspace(0.0, 10.0, 100001)
    values = np.exp(-t)
    spike = 54321
    values[spike] = 7.0
    steps, times, kept = plot_series(t, values, points=500)
    assert len(kept) <= 500 and steps[0] == 0 and steps[-1] == len(t) - 1
    assert kept.max() == 7.0  # a one-step spike survives thinning
    np.testing.assert_allclose(times, t[steps], rtol=0, atol=0)


@pytest.fixture(scope="module")
def panda_runs():
    """Three methods on the Panda along a short circle (as a comparison page would hold)."""
    import clik_pin
    from clik_pin.arms import home_configuration

    robot = clik_pin.load_robot("panda")
    q0 = home_configuration(robot.model, "panda")
    task = clik_pin.PositionTask(robot.model, "panda_hand")
    x0 = np.asarray(task.value(robot.model.createData(), q0))
    path = clik_pin.circle(x0 - [0.15, 0.0, 0.0], 0.15, 200, 0.01)
    return robot, [run(robot, "panda_hand", path, q0, method=m, alpha=20.0, solver=s)
                   for m, s in (("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton"))]


def test_each_mesh_is_embedded_once_however_many_arms(panda_runs):
    robot, results = panda_runs
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    Replay(results, robot).draw(vis)
    mesh_files = {g.meshPath for g in robot.visual_model.geometryObjects}
    assert len(window.blobs()) == len(mesh_files)  # finger.dae serves both fingers of all three arms
    raw = sum(len(c) for c in window.commands())
    assert raw < sum(len(b) for _, b in window.blobs())  # the commands no longer carry the meshes


def test_a_three_run_comparison_page_is_not_much_larger_than_one_run(panda_runs, tmp_path):
    robot, results = panda_runs
    one = write_replay_html(results[:1], tmp_path / "one.html", robot).stat().st_size
    three = write_replay_html(results, tmp_path / "three.html", robot).stat().st_size
    assert three <= 1.3 * one, (one, three)


def _page_data(page: str) -> dict:
    import json
    import re

    match = re.search(r'<script type="application/json" id="clik-pin-data">(.*?)</script>', page, re.S)
    assert match, "the page carries no data"
    return json.loads(match.group(1).replace("<\\/", "</"))


def test_cli_side_by_side_and_paused_pages(paper_run, tmp_path):
    other = run_scenario("paper", method="ee", alpha=10.0)
    files = [paper_run.save(tmp_path / "it.npz"), other.save(tmp_path / "ee.npz")]
    page = tmp_path / "side.html"
    assert main(["replay", *map(str, files), "--html", str(page), "--side-by-side", "--paused"]) == 0
    data = _page_data(page.read_text(encoding="utf-8"))
    assert data["layout"] == "side-by-side" and data["play"] is False
    offsets = np.array([run["offset"] for run in data["runs"]])
    assert np.linalg.norm(offsets[0] - offsets[1]) > 0 and not any(run["ghost"] for run in data["runs"])
    page = tmp_path / "overlay.html"
    assert main(["replay", *map(str, files), "--html", str(page)]) == 0
    data = _page_data(page.read_text(encoding="utf-8"))
    assert data["layout"] == "overlay" and data["play"] is True
    assert [run["ghost"] for run in data["runs"]] == [False, True]
    np.testing.assert_allclose([run["offset"] for run in data["runs"]], 0.0)
    with pytest.raises(InvalidArgument, match="layout"):
        Replay([paper_run], layout="stacked")


def test_bare_recorder_page_is_self_contained(paper_run):
    window = RecordingWindow()
    Replay([paper_run]).show(meshcat.Visualizer(window=window))
    page = window.static_html()
    assert _page_data(page) is None  # meshcat alone: no legend, plot or traces
    assert not external_references(page) and 'id="clik-pin-payload"' in page


def test_the_same_results_make_the_same_page(paper_run):
    """meshcat's time-based uuids are numbered and the gzip stream has no time stamp."""
    assert replay_html([paper_run]) == replay_html([paper_run])
