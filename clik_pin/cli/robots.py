"""``clik-pin robots``: list the robots, or one robot's start postures and frames.

The list says what a name loads where that is not what it says (``ur3``, see
:func:`clik_pin.robot.check_example_name`).
"""

from __future__ import annotations

import argparse

import pinocchio as pin

from clik_pin.arms import ARMS
from clik_pin.cli.common import add_subparser
from clik_pin.defaults import default_frame_of, start_posture
from clik_pin.robot import ELBOW3R, check_example_name, example_robot_names, load_robot

EXAMPLES = """  clik-pin robots
  clik-pin robots panda
  clik-pin robots urdf/elbow3r.urdf
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``robots``."""
    parser = add_subparser(subparsers, "robots", EXAMPLES)
    parser.add_argument("robot", nargs="?", default=None, help="a robot name or .urdf path: list its frames")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot list or the frame table."""
    if args.robot is None:
        names = example_robot_names()
        print(f"bundled: {ELBOW3R}")
        print("tested arms (frame, home configuration built in): " + ", ".join(sorted(ARMS)))
        print("example-robot-data: " + ", ".join(names))
        for name in names:
            check = check_example_name(name)
            if check.note:
                print(f"  {name}: {check.note}")
        return 0
    robot = load_robot(args.robot)
    model = robot.model
    frame = default_frame_of(robot)
    print(f"{robot.name}: nq={model.nq} nv={model.nv} joints={model.njoints - 1} frames={model.nframes}"
          + (f"  end effector: {frame}" if frame else ""))
    if robot.note:
        print(f"note: {robot.note}")
    posture = start_posture(robot)
    print(f"start postures (run --posture NAME): {', '.join(posture.available)}; "
          f"the default is {posture.describe()}")
    data = model.createData()
    pin.framesForwardKinematics(model, data, posture.q)
    print(f"{'id':>4}  {'frame':40s} {'type':11s} {'parent joint':24s} position at {posture.name!r} [m]")
    for index, frame_ in enumerate(model.frames):
        position = " ".join(f"{value:+.3f}" for value in data.oMf[index].translation)
        kind = str(frame_.type).split(".")[-1].lower()
        print(f"{index:>4}  {frame_.name:40s} {kind:11s} {model.names[frame_.parentJoint]:24s} {position}")
    return 0
