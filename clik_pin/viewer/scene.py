"""Scene pieces of a replay: the arm, polylines and markers, under ``/clik_pin``.

Scene-tree layout (below meshcat's root ``/meshcat``), which is also the legend the
browser's scene panel shows:

- ``clik_pin/desired path``: the desired end-effector path, a green polyline;
- ``clik_pin/target``: a green sphere at the desired position of the current step;
- ``clik_pin/<label>/robot/visuals/...``: one arm per result, recoloured;
- ``clik_pin/<label>/ee trace``: the actual end-effector path, in the arm's colour;
- ``clik_pin/<label>/ee``: a sphere at the actual end-effector position.

``<label>`` is the result's label (e.g. ``it α=10``). Positions are the first three
columns of a result's ``x`` and ``x_desired`` (the task position in the world frame,
[m]); the viewer relies on that layout for every task type but a stack. A task stack's
run has instead, per task, ``clik_pin/<label>/tasks/<task name>/`` with its ``desired path``,
``target``, ``trace`` and ``now`` marker, positions from forward kinematics (see
:mod:`clik_pin.viewer.tasks`).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from clik_pin.viewer._meshcat import require_meshcat
from clik_pin.viewer.colors import RGBA, to_hex

ROOT = "clik_pin"
DESIRED_PATH = f"{ROOT}/desired path"
TARGET = f"{ROOT}/target"


def safe_name(label: str) -> str:
    """Return ``label`` usable as one scene-tree path element (no ``/``)."""
    name = label.replace("/", "∕").strip()
    return name or "run"


def unique_names(labels: Iterable[str]) -> list[str]:
    """Return scene-tree names for ``labels``, suffixing ``#2``, ``#3`` on repeats."""
    out: list[str] = []
    seen: dict[str, int] = {}
    for label in labels:
        name = safe_name(label)
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name} #{seen[name]}")
    return out


def translation(p: npt.ArrayLike) -> np.ndarray:
    """Return the 4x4 homogeneous transform that translates by ``p`` (shape (3,), [m])."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(p, dtype=float)[:3]
    return T


def draw_polyline(vis, points: npt.ArrayLike, color: RGBA) -> None:
    """Draw a polyline through ``points``.

    Args:
        vis: The meshcat ``Visualizer`` node to draw at.
        points: Vertices, shape (n, 3), [m], in the world frame.
        color: RGBA in [0, 1].
    """
    meshcat = require_meshcat()
    mg = meshcat.geometry
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32)[:, :3].T)
    vis.set_object(mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=to_hex(color))))


#: At most this many cylinders make up a tube; longer polylines are thinned evenly.
MAX_TUBE_SEGMENTS = 200


def draw_tube(vis, points: npt.ArrayLike, radius: float, color: RGBA) -> None:
    """Draw a polyline as a chain of cylinders of ``radius`` [m], visible at any screen size.

    WebGL ignores line widths, so a 1-pixel :func:`draw_polyline` is hard to see in a
    screenshot; the tube is drawn beside it (as children of ``vis``).

    Args:
        vis: The meshcat ``Visualizer`` node to draw under.
        points: Vertices, shape (n, 3), [m], in the world frame.
        radius: Tube radius [m].
        color: RGBA in [0, 1].
    """
    meshcat = require_meshcat()
    mg = meshcat.geometry
    vertices = np.asarray(points, dtype=float)[:, :3]
    if len(vertices) > MAX_TUBE_SEGMENTS + 1:
        vertices = vertices[np.linspace(0, len(vertices) - 1, MAX_TUBE_SEGMENTS + 1).round().astype(int)]
    material = mg.MeshLambertMaterial(color=to_hex(color), emissive=to_hex(color))
    for i, (start, end) in enumerate(zip(vertices[:-1], vertices[1:], strict=True)):
        axis = end - start
        length = float(np.linalg.norm(axis))
        if length < 1e-12:
            continue
        transform = np.eye(4)
        transform[:3, :3] = _rotation_y_to(axis / length)  # meshcat cylinders lie along y
        transform[:3, 3] = 0.5 * (start + end)
        node = vis[f"segment {i}"]
        node.set_object(mg.Cylinder(length, radius), material)
        node.set_transform(transform)


def _rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking the y axis to the unit vector ``direction`` (Rodrigues)."""
    y = np.array([0.0, 1.0, 0.0])
    v = np.cross(y, direction)
    c = float(y @ direction)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    skew = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + skew + skew @ skew / (1.0 + c)


def draw_marker(vis, radius: float, color: RGBA) -> None:
    """Draw a sphere marker of ``radius`` [m] at ``vis``, centred on its origin."""
    meshcat = require_meshcat()
    mg = meshcat.geometry
    material = mg.MeshLambertMaterial(color=to_hex(color), emissive=to_hex(color))
    vis.set_object(mg.Sphere(radius), material)


class ArmView:
    """One arm in the scene: the robot's visual geometry, recoloured, at ``root``.

    Wraps :class:`pinocchio.visualize.MeshcatVisualizer` for loading the geometry
    (primitives and mesh files, with the package paths already resolved by the
    robot's loader) and computes the geometry placements itself, so that they can
    be sent now (:meth:`display`) or written as animation key frames (:meth:`key`).

    Args:
        vis: The meshcat ``Visualizer`` (root ``/meshcat``).
        model: The kinematic model.
        visual_model: The visual geometry; ``None`` (or none in it) draws a skeleton of joints, links and
            frames (:func:`clik_pin.viewer.skeleton.skeleton_geometry`).
        root: Scene-tree path of the arm, e.g. ``"clik_pin/it α=10/robot"``.
        color: RGBA the whole arm is painted in; ``None`` keeps the URDF colours.
    """

    def __init__(
        self,
        vis,
        model: pin.Model,
        visual_model: pin.GeometryModel | None,
        root: str,
        color: RGBA | None = None,
    ) -> None:
        self.vis = vis
        self.root = root
        self.model = model
        self.data = model.createData()
        if visual_model is None or visual_model.ngeoms == 0:
            from clik_pin.viewer.skeleton import skeleton_geometry

            visual_model = skeleton_geometry(model)
        else:
            visual_model = copy.deepcopy(visual_model)
        self.visual_model = visual_model
        self.visual_data = visual_model.createData()
        viz_class = _visualizer_class(recolour=color is not None)
        self._viz = viz_class(model, None, visual_model, data=self.data, visual_data=self.visual_data)
        self._viz.initViewer(viewer=vis)
        self._viz.loadViewerModel(
            rootNodeName=root, visual_color=None if color is None else list(color)
        )
        self._names = [
            self._viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
            for g in visual_model.geometryObjects
        ]

    @property
    def node_names(self) -> list[str]:
        """Scene-tree paths (relative to ``/meshcat``) of the arm's geometries."""
        return list(self._names)

    def placements(self, q: npt.ArrayLike) -> list[tuple[str, np.ndarray]]:
        """Return ``(node name, 4x4 transform)`` of every geometry at ``q``.

        Args:
            q: Configuration, shape (nq,), [rad] or [m] per joint.
        """
        from pinocchio.visualize.meshcat_visualizer import (
            applyScalingOnHomegeneousTransform,
        )

        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model,
                                     self.visual_data)
        out = []
        for name, geom, oMg in zip(self._names, self.visual_model.geometryObjects,
                                   self.visual_data.oMg, strict=True):
            T = applyScalingOnHomegeneousTransform(oMg.homogeneous, geom.meshScale)
            out.append((name, T))
        return out

    def display(self, q: npt.ArrayLike) -> None:
        """Place the arm at configuration ``q`` (shape (nq,)) now."""
        for name, T in self.placements(q):
            self.vis[name].set_transform(T)

    def key(self, frame_vis, q: npt.ArrayLike) -> None:
        """Write the arm's placements at ``q`` as key frames of ``frame_vis``.

        Args:
            frame_vis: ``animation.at_frame(vis, time)`` for the key's time.
            q: Configuration, shape (nq,).
        """
        for name, T in self.placements(q):
            frame_vis[name].set_transform(T)


def _visualizer_class(recolour: bool):
    """Pinocchio's ``MeshcatVisualizer``, loading mesh files through :func:`~clik_pin.viewer.meshes.mesh_file_geometry`.

    Args:
        recolour: Load Collada files as bare geometry too, so that the arm colour paints them.
    """
    from pinocchio.visualize import MeshcatVisualizer

    from clik_pin.viewer.meshes import mesh_file_geometry

    own = (".stl", ".obj", ".dae") if recolour else (".stl", ".obj")

    class ArmVisualizer(MeshcatVisualizer):
        """Sends mesh files so that meshcat's browser loaders draw every part of them.

        OBJ files get uniform faces (:func:`~clik_pin.viewer.meshes.uniform_obj`). Pinocchio sends
        Collada files as meshcat "mesh file objects" that keep the file's own materials; when the
        arm is recoloured they go as bare geometry, which gets the visualizer's material.
        """

        def loadMeshFromFile(self, geometry_object):  # noqa: N802 - pinocchio's name
            if Path(geometry_object.meshPath).suffix.lower() in own:
                return mesh_file_geometry(geometry_object.meshPath)
            return super().loadMeshFromFile(geometry_object)

    return ArmVisualizer


def set_camera(vis, center: npt.ArrayLike, size: float) -> None:
    """Frame the scene: ``center`` [m] in the middle, seen from about ``size`` [m] away.

    meshcat 0.3's orbit controls always look at the world origin, so instead of
    moving the camera the ``/clik_pin`` subtree is shifted by ``-center`` (and
    the grid hidden); the camera sits in a y-up child frame of ``/Cameras/default``, so a
    world offset (dx, dy, dz) is written as (dx, dz, -dy) there.
    """
    shift = translation(-np.asarray(center, dtype=float))
    vis[ROOT].set_transform(shift)
    # meshcat's grid lies at the world origin; shifted scenes would float above it.
    vis["/Grid"].set_property("visible", False)
    offset = np.array([1.0, 0.9, 0.55])
    offset *= 1.3 * size / np.linalg.norm(offset)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def set_background(vis) -> None:
    """Hide meshcat's gradient background (the page shows white) and its axes.

    The axes are hidden because their green y axis would read as the desired path.
    """
    vis["/Background"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
