"""``clik-pin robots``: list the robots, or one robot's frames."""

from __future__ import annotations

import argparse

import pinocchio as pin

from clik_pin.arms import ARMS, home_configuration
from clik_pin.cli.common import add_subparser
from clik_pin.robot import ELBOW3R, example_robot_names, load_robot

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
        print(f"bundled: {ELBOW3R}")
        print("tested arms (frame, home configuration built in): " + ", ".join(sorted(ARMS)))
        print("example-robot-data: " + ", ".join(example_robot_names()))
        return 0
    robot = load_robot(args.robot)
    model = robot.model
    arm = ARMS.get(robot.name)
    print(f"{robot.name}: nq={model.nq} nv={model.nv} joints={model.njoints - 1} frames={model.nframes}"
          + (f"  end effector: {arm.frame}" if arm else ""))
    data = model.createData()
    pin.framesForwardKinematics(model, data, home_configuration(model, robot.name))
    print(f"{'id':>4}  {'frame':40s} {'type':11s} {'parent joint':24s} position at home [m]")
    for index, frame in enumerate(model.frames):
        position = " ".join(f"{value:+.3f}" for value in data.oMf[index].translation)
        kind = str(frame.type).split(".")[-1].lower()
        print(f"{index:>4}  {frame.name:40s} {kind:11s} {model.names[frame.parentJoint]:24s} {position}")
    return 0
