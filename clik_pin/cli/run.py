"""``clik-pin run``: one trajectory, saved to ``.npz``, with a short summary."""

from __future__ import annotations

import argparse

from clik_pin.cli.common import add_method_options, add_quiet, add_robot_options, add_subparser, progress
from clik_pin.result import check_writable, result_path
from clik_pin.scenarios import get_scenario
from clik_pin.simulate import run as run_clik

EXAMPLES = """  clik-pin run --scenario paper --method it --alpha 5 --out run.npz
  clik-pin run --robot urdf/elbow3r.urdf --frame ee --scenario paper-consistent --method theta --theta 0.65 --alpha 10
  clik-pin run --scenario paper --method ie --alpha 12 --iterations tol:1e-12,cap:200
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    parser = add_subparser(subparsers, "run", "run CLIK along a path with one method and save the trajectory", EXAMPLES)
    add_robot_options(parser)
    add_method_options(parser)
    parser.add_argument("--out", default=None, help="write the result here (.npz, with a JSON header)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    add_quiet(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run, print the summary, save; exit 1 if the run diverged."""
    if args.out:  # fail before computing, not after
        check_writable(result_path(args.out), overwrite=args.force)
    scenario = get_scenario(args.scenario)
    robot = args.robot
    frame = args.frame or scenario.frame
    same_robot = robot in (scenario.robot,) or robot.endswith("elbow3r.urdf")
    with progress(args, scenario.path.n_steps, "run") as bar:
        result = run_clik(
            robot,
            frame,
            scenario.path,
            scenario.q0 if same_robot else None,
            method=args.method,
            alpha=args.alpha,
            theta=args.theta,
            task=scenario.task,
            solver=args.solver,
            iterations=args.iterations,
            on_singular="stop",
            callback=lambda k, record: bar.update(1),
        )
    result.params["scenario"] = args.scenario
    if not args.quiet:
        print(result.summary())
    if args.out:
        written = result.save(args.out, overwrite=args.force)
        if not args.quiet:
            print(f"wrote {written}")
    return 1 if result.diverged else 0
