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
