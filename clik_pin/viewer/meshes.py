"""Mesh files as meshcat geometry: STL (binary or ASCII), OBJ and DAE, as the viewer's loaders need them.

meshcat's browser side parses a mesh file with three.js's loaders and merges the parts into one
geometry (``merge_geometries``), which fails, with a ``console.error`` and the part missing, when
the parts do not carry the same vertex attributes. OBJ files do that often: a CAD export gives
one group texture coordinates and the next none (example-robot-data's ``SakePalmLink.obj``).
:func:`uniform_obj` rewrites such a file's faces to the attributes every face has; the
arm is painted in one colour, so nothing visible is lost.

How each format is handed over (meshcat's ``geometry`` module, pinocchio's ``meshcat_visualizer``):
STL as the file's bytes in a msgpack extension (ASCII STL too: three.js's ``STLLoader`` tells them
apart), OBJ and DAE as text. Collada files of a recoloured arm go without their textures
(:func:`plain_dae`), which a page on disk could not load anyway.
"""

from __future__ import annotations

import re
from pathlib import Path

from clik_pin.viewer._meshcat import require_meshcat

#: The mesh file suffixes meshcat draws (pinocchio's ``hasMeshFileInfo``).
MESH_SUFFIXES = (".stl", ".obj", ".dae")


def uniform_obj(text: str) -> str:
    """Return OBJ ``text`` with every face carrying the same attributes (texture coordinates, normals).

    A face vertex is ``v``, ``v/vt``, ``v/vt/vn`` or ``v//vn``. When some face vertices have a
    texture coordinate and others not, all lose theirs; the same for normals (three.js computes
    the normals of faces without them). A file whose faces already agree is returned unchanged.

    Args:
        text: The OBJ file's contents.

    Returns:
        The file with uniform faces.
    """
    lines = text.replace("\\\r\n", " ").replace("\\\n", " ").splitlines()
    uv_counts = [0, 0]  # face vertices without, with a texture coordinate
    normal_counts = [0, 0]
    faces = []
    for index, line in enumerate(lines):
        parts = line.split()
        if not parts or parts[0] != "f":
            continue
        faces.append(index)
        for vertex in parts[1:]:
            fields = vertex.split("/")
            uv_counts[len(fields) > 1 and fields[1] != ""] += 1
            normal_counts[len(fields) > 2 and fields[2] != ""] += 1
    mixed_uv = all(uv_counts)
    mixed_normals = all(normal_counts)
    if not (mixed_uv or mixed_normals):
        return text
    keep_uv = uv_counts[1] > 0 and not mixed_uv
    keep_normal = normal_counts[1] > 0 and not mixed_normals
    for index in faces:
        out = ["f"]
        for vertex in lines[index].split()[1:]:
            fields = vertex.split("/") + ["", ""]
            v, vt, vn = fields[0], fields[1] if keep_uv else "", fields[2] if keep_normal else ""
            out.append(v + (f"/{vt}" if vt or vn else "") + (f"/{vn}" if vn else ""))
        lines[index] = " ".join(out)
    return "\n".join(lines) + "\n"


#: Vertex attributes a recoloured Collada mesh does without (texture coordinates, vertex colours).
_DAE_UNUSED = r"(?:TEXCOORD|COLOR)\d*"
_DAE_IMAGES = re.compile(r"<library_images\b[^>]*?(?:/>|>.*?</library_images>)", re.S)
_DAE_TEXTURES = re.compile(r"<texture\b[^>]*?(?:/>|>.*?</texture>)", re.S)
_DAE_VERTICES = re.compile(r"<vertices\b.*?</vertices>", re.S)
_DAE_VERTEX_INPUT = re.compile(rf"<input\b[^>]*\bsemantic=\"{_DAE_UNUSED}\"[^>]*?/>")
_DAE_INPUT_SEMANTIC = re.compile(rf"(<input\b[^>]*\bsemantic=\"){_DAE_UNUSED}(\")")


def plain_dae(text: str) -> str:
    """Return Collada ``text`` as bare geometry: no images, textures, texture coordinates or vertex colours.

    The arm is painted in one colour, so these only do harm in a page: three.js's ``ColladaLoader``
    would fetch the image files (blocked from a page on disk) and, when only some parts have texture
    coordinates, fail to merge the parts. The inputs of a primitive keep their offsets (a dropped
    attribute's input is renamed to a semantic the loader ignores), so its index list still reads right.

    Args:
        text: The ``.dae`` file's contents.

    Returns:
        The file without those parts.
    """
    text = _DAE_IMAGES.sub("", text)
    text = _DAE_TEXTURES.sub("", text)
    text = _DAE_VERTICES.sub(lambda m: _DAE_VERTEX_INPUT.sub("", m.group(0)), text)
    return _DAE_INPUT_SEMANTIC.sub(r"\1CLIK_PIN_UNUSED\2", text)


def mesh_file_geometry(path: str | Path):
    """Return the meshcat geometry of the mesh file at ``path`` (``.stl``, ``.obj`` or ``.dae``).

    The geometry has no material of its own (the visualizer's colour paints it).

    Raises:
        ValueError: The suffix is not one of :data:`MESH_SUFFIXES`.
        OSError: The file cannot be read.
    """
    meshcat = require_meshcat()
    mg = meshcat.geometry
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".stl":
        return mg.StlMeshGeometry.from_file(str(path))
    if suffix == ".obj":
        return mg.MeshGeometry(uniform_obj(path.read_text(encoding="utf-8", errors="replace")), "obj")
    if suffix == ".dae":
        return mg.MeshGeometry(plain_dae(path.read_text(encoding="utf-8", errors="replace")), "dae")
    raise ValueError(f"meshcat draws {', '.join(MESH_SUFFIXES)} mesh files, not {path.name!r}")
