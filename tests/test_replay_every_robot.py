"""Every example-robot-data robot with meshes replays: its page loads in Chromium with every mesh drawn.

The robots are enumerated from the installed example-robot-data package (not a list of ours), so
a robot added there is tested here too. For each one a short run (a few steps of a position task
on its last frame) becomes a replay page, which one headless Chromium session (:mod:`cdp`,
network blocked) opens; the test asserts that the page reports no error and that every geometry
of the robot's visual model sits in meshcat's scene tree as a drawable mesh with vertices.
Robots are skipped, with the reason, only when they cannot be loaded here (no network is used)
or have no mesh files. One page per robot, a 400x300 window, 6 steps, and the next page built in
a thread while Chromium loads the current one keep the whole file at a few minutes on 2 cores;
``-s`` prints each page's size and time.

The mesh formats meshcat draws all occur here (binary STL: talos, bravo7; DAE: ur5, panda;
OBJ: solo8, laikago); ASCII STL, which no loadable robot uses, is covered by
:func:`test_every_mesh_format_of_a_handwritten_urdf_is_drawn`.
"""

from __future__ import annotations

import json
import struct
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from cdp import Session

from clik_pin.exceptions import RobotLoadError
from clik_pin.inverse import make_inverse
from clik_pin.paths import straight_line
from clik_pin.robot import example_robot_names, load_robot
from clik_pin.simulate import run
from clik_pin.viewer import write_replay_html
from clik_pin.viewer.replay import Replay

#: The mesh file suffixes meshcat draws (pinocchio's ``meshcat_visualizer.hasMeshFileInfo``).
MESH_SUFFIXES = (".stl", ".dae", ".obj")
STEPS = 6

#: JavaScript: for each scene path, whether meshcat holds a drawable mesh there, and why not.
MESH_CHECK = """
(function (paths) {
  return paths.map(function (path) {
    var node = window.viewer.scene_tree.find(["meshcat"].concat(path.split("/").filter(function (s) { return s; })));
    var holder = node.children["<object>"];
    var object = holder && holder.object;
    if (!object) { return path + ": no object"; }
    var meshes = [];
    object.traverse(function (o) { if (o.isMesh) { meshes.push(o); } });
    if (!meshes.length) { return path + ": " + object.type + " without a mesh"; }
    var vertices = 0;
    meshes.forEach(function (m) {
      var p = m.geometry && m.geometry.attributes && m.geometry.attributes.position;
      vertices += p ? p.count : 0;
    });
    return vertices > 0 ? "" : path + ": a mesh without vertices";
  }).filter(function (s) { return s; });
})(%s)
"""


@pytest.fixture(scope="module")
def browser():
    with Session() as session:
        yield session


@dataclass
class Built:
    """One robot's page, or why there is none."""

    robot: object = None
    result: object = None
    page: Path | None = None
    skip: str = ""
    seconds: float = 0.0


def build(name: str, folder: Path) -> Built:
    """Load ``name``, run it a few steps and write its replay page into ``folder``."""
    started = time.monotonic()
    try:
        robot = load_robot(name)
    except RobotLoadError as error:
        return Built(skip=f"{name} cannot be loaded here: {error}")
    if not mesh_geometries(robot):
        return Built(skip=f"{name} has no mesh files (nothing of this test's kind to draw)")
    result = short_run(robot)
    page = write_replay_html([result], folder / f"{name}.html", robot=robot)
    return Built(robot, result, page, seconds=time.monotonic() - started)


@pytest.fixture(scope="module")
def pages(request, tmp_path_factory):
    """Pages built one robot ahead, in a thread, while Chromium loads the current one (2 cores, half the time)."""
    folder = tmp_path_factory.mktemp("robots")
    order = [item.callspec.params["name"] for item in request.session.items
             if getattr(item, "originalname", "") == "test_replay_page_of_every_robot_with_meshes_draws_them"]
    futures: dict[str, Future] = {}
    with ThreadPoolExecutor(max_workers=1) as pool:
        def get(name: str) -> Built:
            if name not in futures:
                futures[name] = pool.submit(build, name, folder)
            if name in order and order.index(name) + 1 < len(order):
                upcoming = order[order.index(name) + 1]
                if upcoming not in futures:
                    futures[upcoming] = pool.submit(build, upcoming, folder)
            built = futures.pop(name).result()
            return built

        yield get


def mesh_geometries(robot) -> list[str]:
    """Names of the visual geometries that come from a mesh file meshcat draws."""
    if robot.visual_model is None:
        return []
    return [g.name for g in robot.visual_model.geometryObjects
            if Path(g.meshPath).suffix.lower() in MESH_SUFFIXES]


def short_run(robot):
    """A few steps of a position task on the frame of the robot's last joint, from its start posture."""
    model = robot.model
    frame = max(range(model.nframes), key=lambda i: (model.frames[i].parentJoint, i))
    name = model.frames[frame].name
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    start = data.oMf[frame].translation.copy()
    path = straight_line(start, [0.01, 0.0, 0.01], STEPS, 0.01)
    # a damped inverse: robots with fewer than 3 joints (double_pendulum) cannot track 3 axes exactly
    return run(robot, name, path, q0, task="position", on_singular="stop", warn=False, limits="off",
               inverse=make_inverse("damped", 0.01))


def geometry_paths(result, robot) -> list[str]:
    """Scene paths of every visual geometry of the (one) arm of ``result``'s replay."""
    arm = Replay([result], robot).views[0].arm
    return [f"{arm}/visuals/{g.name}" for g in robot.visual_model.geometryObjects]


def check_page(session: Session, robot, page: Path, expected: list[str]) -> dict:
    opened = session.open(page, fragment="t=0")  # paused: SwiftShader draws one frame, not an animation
    assert opened.errors == [], f"{robot.name}: the page reported errors: {opened.errors[:5]}"
    assert opened.ready == "1", f"{robot.name}: the page never became ready ({opened.ready!r})"
    missing = session.evaluate(MESH_CHECK % json.dumps(expected))
    assert missing == [], f"{robot.name}: {len(missing)} of {len(expected)} geometries not drawn: {missing[:5]}"
    return {"seconds": opened.seconds}


@pytest.mark.parametrize("name", example_robot_names())
def test_replay_page_of_every_robot_with_meshes_draws_them(name, browser, pages):
    built = pages(name)
    if built.skip:
        pytest.skip(built.skip)
    timing = check_page(browser, built.robot, built.page, geometry_paths(built.result, built.robot))
    print(f"\n{name}: page {built.page.stat().st_size / 1e6:.2f} MB, {len(mesh_geometries(built.robot))} meshes, "
          f"built in {built.seconds:.1f} s, loaded in {timing['seconds']:.1f} s")
    built.page.unlink()


# -- every format, from a URDF of our own --------------------------------------------------------

CUBE = [  # a unit cube's 12 triangles, as (normal, 3 vertices)
    ((0, 0, -1), [(0, 0, 0), (1, 1, 0), (1, 0, 0)]), ((0, 0, -1), [(0, 0, 0), (0, 1, 0), (1, 1, 0)]),
    ((0, 0, 1), [(0, 0, 1), (1, 0, 1), (1, 1, 1)]), ((0, 0, 1), [(0, 0, 1), (1, 1, 1), (0, 1, 1)]),
    ((0, -1, 0), [(0, 0, 0), (1, 0, 0), (1, 0, 1)]), ((0, -1, 0), [(0, 0, 0), (1, 0, 1), (0, 0, 1)]),
    ((0, 1, 0), [(0, 1, 0), (1, 1, 1), (1, 1, 0)]), ((0, 1, 0), [(0, 1, 0), (0, 1, 1), (1, 1, 1)]),
    ((-1, 0, 0), [(0, 0, 0), (0, 0, 1), (0, 1, 1)]), ((-1, 0, 0), [(0, 0, 0), (0, 1, 1), (0, 1, 0)]),
    ((1, 0, 0), [(1, 0, 0), (1, 1, 0), (1, 1, 1)]), ((1, 0, 0), [(1, 0, 0), (1, 1, 1), (1, 0, 1)]),
]


def write_meshes(folder: Path) -> dict[str, Path]:
    """A cube as binary STL, ASCII STL, OBJ and DAE files (each format as its spec writes it)."""
    files = {}
    binary = bytearray(b"clik_pin cube".ljust(80, b" ") + struct.pack("<I", len(CUBE)))
    for normal, vertices in CUBE:
        binary += struct.pack("<12fH", *normal, *(c for v in vertices for c in v), 0)
    files["binary.stl"] = bytes(binary)
    lines = ["solid cube"]
    for normal, vertices in CUBE:
        lines += [f"facet normal {normal[0]} {normal[1]} {normal[2]}", "outer loop"]
        lines += [f"vertex {x} {y} {z}" for x, y, z in vertices] + ["endloop", "endfacet"]
    files["ascii.stl"] = ("\n".join(lines + ["endsolid cube"]) + "\n").encode()
    points = sorted({v for _, vs in CUBE for v in vs})
    obj = [f"v {x} {y} {z}" for x, y, z in points]
    obj += ["f " + " ".join(str(points.index(v) + 1) for v in vs) for _, vs in CUBE]
    files["cube.obj"] = ("\n".join(obj) + "\n").encode()
    flat = " ".join(f"{c}" for v in points for c in v)
    indices = " ".join(str(points.index(v)) for _, vs in CUBE for v in vs)
    files["cube.dae"] = f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="cube" name="cube"><mesh>
    <source id="cube-pos"><float_array id="cube-pos-array" count="{3 * len(points)}">{flat}</float_array>
      <technique_common><accessor source="#cube-pos-array" count="{len(points)}" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="cube-vtx"><input semantic="POSITION" source="#cube-pos"/></vertices>
    <triangles count="{len(CUBE)}"><input semantic="VERTEX" source="#cube-vtx" offset="0"/><p>{indices}</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="node">
    <instance_geometry url="#cube"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
""".encode()
    for file, content in files.items():
        (folder / file).write_bytes(content)
    return {file: folder / file for file in files}


def test_every_mesh_format_of_a_handwritten_urdf_is_drawn(browser, tmp_path):
    """Binary and ASCII STL, OBJ and DAE on one 4-link arm: each link's mesh is drawn (ASCII STL is rare)."""
    meshes = write_meshes(tmp_path)
    links, joints = ['<link name="base"/>'], []
    for i, path in enumerate(meshes.values()):
        links.append(f'<link name="l{i}"><visual><geometry><mesh filename="{path}" scale="0.05 0.05 0.05"/>'
                     f'</geometry></visual></link>')
        parent = "base" if i == 0 else f"l{i - 1}"
        joints.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
                      f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
                      f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    urdf = tmp_path / "formats.urdf"
    urdf.write_text(f'<robot name="formats">{"".join(links)}{"".join(joints)}</robot>')
    robot = load_robot(urdf)
    assert sorted(Path(m).name for m in (g.meshPath for g in robot.visual_model.geometryObjects)) == sorted(meshes)
    result = short_run(robot)
    page = write_replay_html([result], tmp_path / "formats.html", robot=robot)
    check_page(browser, robot, page, geometry_paths(result, robot))
    assert np.all(np.isfinite(result.q))
