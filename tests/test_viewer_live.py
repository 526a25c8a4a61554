"""The live viewer: a meshcat server on 127.0.0.1 whose scene holds robot, path, trace."""

from __future__ import annotations

import base64
import re
import socket

import pytest

from clik_pin.cli import main
from clik_pin.simulate import run
from clik_pin.viewer import LiveReplay, PortInUse, ViewerServer, show_replay
from clik_pin.paper import run_scenario

pytest.importorskip("meshcat")
umsgpack = pytest.importorskip("umsgpack")


def scene_commands(server: ViewerServer) -> list[dict]:
    """Decode the commands of the server's stored scene tree (its static page)."""
    page = server.scene_html()
    blobs = re.findall(r"octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def object_paths(commands: list[dict]) -> set[str]:
    return {c["path"] for c in commands if c.get("type") == "set_object"}


@pytest.fixture(scope="module")
def paper_run():
    return run_scenario("paper", method="it", alpha=10.0)


def test_server_holds_robot_path_trace_and_animation(paper_run):
    with ViewerServer() as server:
        assert server.web_url.startswith("http://127.0.0.1:")
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        show_replay(server.visualizer, [paper_run])
        commands = scene_commands(server)
    paths = object_paths(commands)
    root = "/meshcat/clik_pin"
    assert f"{root}/desired path" in paths
    assert f"{root}/target" in paths
    assert f"{root}/it α=10/ee trace" in paths
    assert any(p.startswith(f"{root}/it α=10/robot/visuals/") for p in paths), paths
    assert any(c.get("type") == "set_animation" for c in commands)
    assert not server.running()


def test_live_callback_draws_the_run_as_it_is_computed(paper_run):
    with ViewerServer() as server:
        live = LiveReplay(server.visualizer, paper_run.params["robot"], label="live",
                          frame=paper_run.params["frame"], x_desired=paper_run.x_desired)
        result = run_scenario("paper", method="it", alpha=10.0, callback=live.on_step)
        live.finish()
        commands = scene_commands(server)
    assert result.n_steps == paper_run.n_steps
    traces = [c for c in commands
              if c.get("type") == "set_object" and c["path"].endswith("/live/ee trace")]
    assert traces, object_paths(commands)
    assert any(p.startswith("/meshcat/clik_pin/live/robot/visuals/") for p in object_paths(commands))


def test_live_play_from_file(paper_run):
    with ViewerServer() as server:
        live = LiveReplay(server.visualizer, paper_run.params["robot"],
                          label="from file", x_desired=paper_run.x_desired)
        live.play(paper_run, speed=float("inf"))
        paths = object_paths(scene_commands(server))
    assert "/meshcat/clik_pin/from file/ee trace" in paths


def test_forced_busy_port_is_reported():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(PortInUse, match=f"web port {port} on 127.0.0.1 is already in use"):
            ViewerServer(port=port)
        with pytest.raises(PortInUse, match=f"zmq port {port}"):
            ViewerServer(zmq_port=port)


def test_busy_default_port_is_skipped():
    with ViewerServer() as first, ViewerServer() as second:
        assert first.web_url != second.web_url
        assert first.zmq_url != second.zmq_url


def test_cli_serves_and_prints_url(paper_run, tmp_path, capsys):
    path = paper_run.save(tmp_path / "run.npz")
    assert main(["replay", str(path), "--no-wait"]) == 0
    assert re.search(r"http://127\.0\.0\.1:\d+/static/", capsys.readouterr().out)
    assert main(["replay", str(path), "--live", "--no-wait"]) == 0
