"""``clik-pin run``: one trajectory, saved to ``.npz``, with a short summary."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from clik_pin.backend import BACKENDS, requested_backend
from clik_pin.backend import available as core_available
from clik_pin.cli.common import (
    add_method_options,
    add_quiet,
    add_robot_options,
    add_subparser,
    add_task_options,
    has_custom_path,
    progress,
    run_named_scenario,
    study_problems,
)
from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import GeneralizedInverse, make_inverse
from clik_pin.paper.scenarios import get_scenario
from clik_pin.result import Result, check_writable, result_path
from clik_pin.robot import load_robot
from clik_pin.simulate import run as run_clik
from clik_pin.study.points import build_problem

EXAMPLES = """  clik-pin run --scenario paper --method it --alpha 5 --out run.npz
  clik-pin run --robot urdf/elbow3r.urdf --frame ee --scenario paper-consistent --method theta --theta 0.65 --alpha 10
  clik-pin run --scenario paper --method ie --alpha 12 --iterations tol:1e-12,cap:200
  clik-pin run --robot panda --frame panda_hand --task pose --offset 0.1 0 0 --rotate-deg 0 0 30 \\
      --steps 300 --dt 0.01 --method it
  clik-pin run --robot ur5 --task position --target-pose 0.5 0.2 0.4 0 0 0 --inverse singularity-robust
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    parser = add_subparser(subparsers, "run", EXAMPLES)
    add_robot_options(parser)
    add_method_options(parser)
    add_task_options(parser)
    parser.add_argument("--out", default=None, help="write the result here (.npz, with a JSON header)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    parser.add_argument("--backend", default="auto", choices=BACKENDS,
                        help="auto: the compiled core when it covers the run (docs/core.md), else python")
    add_quiet(parser)
    parser.set_defaults(func=run)


def _step_progress(args: argparse.Namespace, bar: Any) -> Callable[[int, Any], None] | None:
    """The per-step progress callback, on the Python path only.

    A callback keeps a run off the core, whose whole loop takes milliseconds; on the core the bar
    is filled once the run is done.
    """
    if requested_backend(args.backend) == "python" or not core_available():
        return lambda k, record: bar.update(1)
    return None


def run(args: argparse.Namespace) -> int:
    """Run, print the summary, save; exit 1 if the run diverged."""
    if args.out:  # fail before computing, not after
        check_writable(result_path(args.out), overwrite=args.force)
    custom = args.inverse != "minimum-norm" or args.damping is not None
    inverse = make_inverse(args.inverse, args.damping) if custom else None
    if has_custom_path(args):
        result = _run_to_target(args, inverse)
    else:
        scenario = get_scenario(args.scenario)
        with progress(args, scenario.path.n_steps, "run") as bar:
            callback = _step_progress(args, bar)
            result = run_named_scenario(
                args,
                load_robot(args.robot),
                inverse=inverse,
                limits=args.limits,
                callback=callback,
                backend=args.backend,
            )
            if callback is None:
                bar.update(scenario.path.n_steps)
    if not args.quiet:
        print(result.summary())
    if args.out:
        written = result.save(args.out, overwrite=args.force)
        if not args.quiet:
            print(f"wrote {written}")
    return 1 if result.diverged else 0


def _run_to_target(args: argparse.Namespace, inverse: GeneralizedInverse | None) -> Result:
    """A run from q0 to the target of ``--offset``/``--rotate-deg`` or ``--target-pose``."""
    if args.offset is not None and args.target_pose is not None:
        raise InvalidArgument("give either --offset (with --rotate-deg) or --target-pose, not both")
    built = build_problem(study_problems(args)[0])
    with progress(args, built.path.n_steps, "run") as bar:
        callback = _step_progress(args, bar)
        result = run_clik(
            built.robot, built.task.frame, built.path, built.q0, method=args.method, alpha=args.alpha,
            theta=args.theta, task=built.task, solver=args.solver, iterations=args.iterations, inverse=inverse,
            on_singular="stop", limits=args.limits, callback=callback, backend=args.backend,
            extra_params={
                "target": built.path.x_d[-1].tolist(), "scaling": args.scaling, "offset": args.offset,
                "rotate_deg": args.rotate_deg, "target_pose": args.target_pose, "mask": args.mask,
            },
        )
        if callback is None:
            bar.update(built.path.n_steps)
    return result
