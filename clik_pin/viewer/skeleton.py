"""A skeleton to draw a robot that came without geometry: joints, links and operational frames.

A ``pin.Model`` built in code has no visual geometry; rather than drawing nothing, the viewer
draws a sphere at each joint, a cylinder along each link (from a joint to its child joint),
and a small cube at each operational frame (end effectors, tools).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: Sizes of the skeleton's parts [m].
JOINT_RADIUS = 0.02
LINK_RADIUS = 0.008
FRAME_SIZE = 0.025
#: A note for whoever shows a skeleton.
NOTE = "the robot has no visual geometry: drawn as a skeleton (spheres at joints, rods along links, cubes at frames)"


def skeleton_geometry(model: pin.Model) -> pin.GeometryModel:
    """Visual geometry of joints, links and operational frames of ``model``."""
    import coal  # type: ignore[import-untyped]  # installed with pin; no stubs

    geometry = pin.GeometryModel()
    for joint_id in range(1, model.njoints):
        name = model.names[joint_id]
        geometry.addGeometryObject(pin.GeometryObject(f"joint {name}", joint_id, pin.SE3.Identity(),
                                                      coal.Sphere(JOINT_RADIUS)))
        parent = model.parents[joint_id]
        offset = np.array(model.jointPlacements[joint_id].translation)
        length = float(np.linalg.norm(offset))
        if parent == 0 or length < 1e-9:
            continue
        geometry.addGeometryObject(pin.GeometryObject(f"link {name}", parent, _segment(offset),
                                                      coal.Cylinder(LINK_RADIUS, length)))
    for frame in model.frames:
        if frame.type == pin.FrameType.OP_FRAME:
            geometry.addGeometryObject(pin.GeometryObject(f"frame {frame.name}", frame.parentJoint, frame.placement,
                                                          coal.Box(FRAME_SIZE, FRAME_SIZE, FRAME_SIZE)))
    return geometry


def _segment(offset: np.ndarray) -> pin.SE3:
    """Placement of a cylinder (axis z, centred) from the origin to ``offset``."""
    axis = offset / np.linalg.norm(offset)
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).toRotationMatrix()
    return pin.SE3(rotation, offset / 2.0)
