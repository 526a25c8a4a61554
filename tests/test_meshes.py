"""Mesh files reach the replay page's blob table in the form meshcat's browser loaders read (no browser here).

The browser side is tested in ``test_replay_every_robot.py``; these are the Python halves: how each
format is handed over, and the OBJ / Collada rewrites that keep three.js's part merging working.
"""

from __future__ import annotations

import re

import pytest
import umsgpack
from test_replay_every_robot import write_meshes

from clik_pin.viewer._meshcat import require_meshcat
from clik_pin.viewer.meshes import mesh_file_geometry, plain_dae, uniform_obj
from clik_pin.viewer.recorder import BLOB_PREFIX, UINT8_EXT, RecordingWindow


@pytest.fixture(scope="module")
def meshcat():
    return require_meshcat()


@pytest.mark.parametrize(("file", "kind"), [("binary.stl", "binary"), ("ascii.stl", "binary"),
                                            ("cube.obj", "text"), ("cube.dae", "text")])
def test_every_format_goes_into_the_blob_table_with_its_bytes(meshcat, tmp_path, file, kind):
    path = write_meshes(tmp_path)[file]
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    vis["arm/link"].set_object(mesh_file_geometry(path), meshcat.geometry.MeshLambertMaterial(color=0xff0000))
    (blob_kind, raw), = window.blobs()
    assert blob_kind == kind
    if path.suffix == ".stl":
        assert raw == path.read_bytes()  # the file itself, binary or ASCII: the viewer's STLLoader tells them apart
    command = umsgpack.unpackb(window.commands()[0])
    assert command["object"]["geometries"][0]["data"] == f"{BLOB_PREFIX}0"


def test_meshcats_own_stl_extension_and_text_stl_become_binary_blobs(meshcat, tmp_path):
    """``StlMeshGeometry`` packs the file as a uint8 msgpack extension (the old crash); STL text is bytes too."""
    stl = write_meshes(tmp_path)["ascii.stl"]
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    geometry = meshcat.geometry.StlMeshGeometry.from_file(str(stl))
    assert isinstance(geometry.contents, umsgpack.Ext) and geometry.contents.type == UINT8_EXT
    vis["a"].set_object(geometry)
    vis["b"].set_object(meshcat.geometry.MeshGeometry(stl.read_text(), "stl"))
    assert window.blobs() == [("binary", stl.read_bytes())]  # one blob: both are the same file


def test_obj_faces_with_and_without_texture_coordinates_become_uniform():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\ng a\nf 1/1/1 2/1/1 3/1/1\ng b\nf 1//1 2//1 3//1\n"
    out = uniform_obj(text)
    faces = [line for line in out.splitlines() if line.startswith("f ")]
    assert faces == ["f 1//1 2//1 3//1", "f 1//1 2//1 3//1"]  # the texture coordinates go, the normals stay
    mixed_normals = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 2 3\n"
    assert [line for line in uniform_obj(mixed_normals).splitlines() if line.startswith("f ")] == ["f 1 2 3"] * 2
    uniform = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    assert uniform_obj(uniform) is uniform


def test_collada_loses_images_textures_and_texture_coordinates_but_keeps_its_index_strides():
    dae = """<COLLADA><library_images><image id="i"><init_from>skin.jpg</init_from><extra/></image></library_images>
<library_effects><effect><diffuse><texture texture="i" texcoord="UV"/></diffuse></effect></library_effects>
<vertices id="v"><input semantic="POSITION" source="#p"/><input semantic="TEXCOORD" source="#t"/></vertices>
<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><input semantic="NORMAL" source="#n" offset="1"/>
<input semantic="TEXCOORD" source="#t" offset="2" set="0"/><input semantic="COLOR" source="#c" offset="3"/>
<p>0 0 0 0 1 0 1 0 2 0 2 0</p></triangles></COLLADA>"""
    out = plain_dae(dae)
    for gone in ("skin.jpg", "image", "<texture", "TEXCOORD", "COLOR"):
        assert gone not in out
    offsets = sorted(int(m) for m in re.findall(r'offset="(\d+)"', out))
    assert offsets == [0, 1, 2, 3]  # every primitive input keeps its offset: the <p> stride stays 4
    assert 'semantic="NORMAL"' in out and 'semantic="POSITION"' in out
