"""Where the replay camera looks from: framed on the arm's reach and the desired path.

The page's camera is aimed at the bounding sphere of everything a run shows: the joint
origins of the arm along the run (its reach), the actual end-effector path and the
desired path. It looks along a direction that sees the motion face on (the normal of
the plane the points spread in least), tilted towards a default oblique view so that a
planar motion is not seen edge on and a vertical arm keeps its height.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from clik_pin.viewer.animation import key_indices

#: The view direction (from the target towards the camera) when the points give none.
DEFAULT_DIRECTION = np.array([1.0, -0.8, 0.6]) / np.linalg.norm([1.0, -0.8, 0.6])
#: Weight of the face-on direction against :data:`DEFAULT_DIRECTION` (1 = face on).
FACE_ON_WEIGHT = 0.75
#: Extra radius for the meshes around the joint origins, as a fraction of the radius.
MESH_MARGIN = 0.15
#: Smallest framed radius [m], so that a run that barely moves is not magnified absurdly.
MIN_RADIUS = 0.05
#: Margin around each fitted point for the meshes, as a fraction of one run's own radius.
FIT_PAD = 0.3
#: Most points the page fits its view to (an even subsample of the framed points).
FIT_POINTS = 400
#: Gap between arms laid out side by side, as a fraction of the framed radius.
SIDE_BY_SIDE_GAP = 0.3


@dataclass(frozen=True)
class Framing:
    """The camera's aim.

    Attributes:
        center: Centre of the framed sphere, shape (3,), [m], world frame.
        radius: Radius of the framed sphere [m].
        direction: Unit vector from the centre towards the camera, shape (3,).
        ground_z: Height of the ground grid [m] (at or below the lowest point).
        lower: Lower corner of the framed box (points padded for the meshes), shape (3,), [m].
        upper: Upper corner of the framed box, shape (3,), [m].
        points: The points the view is fitted to (at most :data:`FIT_POINTS`), shape (n, 3), [m].
        pad: Margin around each point for the meshes [m].
    """

    center: np.ndarray
    radius: float
    direction: np.ndarray
    ground_z: float
    lower: np.ndarray
    upper: np.ndarray
    points: np.ndarray
    pad: float

    def to_json(self) -> dict:
        """The framing as JSON-ready lists and floats."""
        return {
            "center": [float(v) for v in self.center],
            "radius": float(self.radius),
            "direction": [float(v) for v in self.direction],
            "groundZ": float(self.ground_z),
            "lower": [float(v) for v in self.lower],
            "upper": [float(v) for v in self.upper],
            "points": [round(float(v), 4) for v in self.points.ravel()],
            "pad": float(self.pad),
        }


def reach_points(model: pin.Model, q: npt.ArrayLike, samples: int = 50) -> np.ndarray:
    """Return the joint origins of the arm at ``samples`` configurations spread over a run.

    Args:
        model: The kinematic model.
        q: Configurations of the run, shape (K+1, nq).
        samples: How many configurations to take (evenly, with the first and the last).

    Returns:
        World positions of every joint origin, shape (n, 3), [m].
    """
    data = model.createData()
    q = np.asarray(q, dtype=float)
    points = []
    for k in key_indices(np.arange(len(q)), samples):
        pin.forwardKinematics(model, data, q[k])
        points.append(np.array([M.translation for M in data.oMi]))
    return np.vstack(points)


def view_direction(points: npt.ArrayLike) -> np.ndarray:
    """Return a unit view direction that sees ``points`` (shape (n, 3)) face on.

    The face-on direction is the axis along which the points spread least (smallest
    principal axis), signed towards :data:`DEFAULT_DIRECTION`; it is blended with that
    default (weight :data:`FACE_ON_WEIGHT`).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        return DEFAULT_DIRECTION.copy()
    spread = np.cov((pts - pts.mean(axis=0)).T)
    values, vectors = np.linalg.eigh(spread)
    if values[-1] <= 1e-12:
        return DEFAULT_DIRECTION.copy()
    normal = vectors[:, 0]
    if normal @ DEFAULT_DIRECTION < 0:
        normal = -normal
    direction = FACE_ON_WEIGHT * normal + (1.0 - FACE_ON_WEIGHT) * DEFAULT_DIRECTION
    if direction[2] < 0.25 * np.linalg.norm(direction):  # keep looking slightly down
        direction[2] = 0.25 * np.linalg.norm(direction)
    return direction / np.linalg.norm(direction)


def side_by_side_offsets(clouds: Sequence[np.ndarray], direction: npt.ArrayLike) -> list[np.ndarray]:
    """Return one world offset per run that lays the runs out side by side.

    The runs are shifted along the horizontal axis across the view (perpendicular to
    ``direction`` and to z), each by the width of the widest run plus a gap, and centred.

    Args:
        clouds: The points each run shows, shape (n_i, 3), [m].
        direction: The view direction, shape (3,).

    Returns:
        Offsets, one per run, shape (3,), [m].
    """
    d = np.asarray(direction, dtype=float)
    across = np.cross([0.0, 0.0, 1.0], d)
    if np.linalg.norm(across) < 1e-9:
        across = np.array([0.0, 1.0, 0.0])
    across /= np.linalg.norm(across)
    widths = [float(np.ptp(np.asarray(c).reshape(-1, 3) @ across)) for c in clouds]
    radius = max(0.5 * max(widths), MIN_RADIUS)
    step = max(widths) + SIDE_BY_SIDE_GAP * radius
    n = len(clouds)
    return [(i - (n - 1) / 2.0) * step * across for i in range(n)]


def frame_clouds(clouds: Sequence[np.ndarray], direction: npt.ArrayLike) -> Framing:
    """Return the :class:`Framing` of the union of ``clouds`` (each shape (n_i, 3), [m])."""
    pts = np.vstack([np.asarray(c, dtype=float).reshape(-1, 3) for c in clouds])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center = (lo + hi) / 2.0
    radius = float(np.max(np.linalg.norm(pts - center, axis=1)))
    radius = max(radius * (1.0 + MESH_MARGIN), MIN_RADIUS)
    ground_z = min(0.0, float(lo[2]) - 0.05 * radius)
    # The meshes stand out of the joint origins by a share of one run's own size.
    own = [np.asarray(c, dtype=float).reshape(-1, 3) for c in clouds]
    own_radius = max(float(np.max(np.linalg.norm(c - c.mean(axis=0), axis=1))) for c in own if len(c))
    pad = FIT_PAD * max(own_radius, MIN_RADIUS)
    fit = pts[np.unique(np.linspace(0, len(pts) - 1, min(len(pts), FIT_POINTS)).round().astype(int))]
    d = np.asarray(direction, dtype=float)
    return Framing(center=center, radius=radius, direction=d / np.linalg.norm(d), ground_z=ground_z,
                   lower=lo - pad, upper=hi + pad, points=fit, pad=pad)
