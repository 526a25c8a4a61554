"""``clik-pin bound``: Theorem 1's gain bound (eq. 17/38/42/46) along a run, for a robot, frame and path."""

from __future__ import annotations

import argparse

from clik_pin.cli.common import add_method_options, add_quiet, add_robot_options, add_subparser, run_named_scenario
from clik_pin.law_spec import LawSpec
from clik_pin.paper.scenarios import get_scenario
from clik_pin.robot import load_robot
from clik_pin.study.theorem1 import run_bound
from clik_pin.tasks import make_task

EXAMPLES = """  clik-pin bound --scenario paper --method it --alpha 10
  clik-pin bound --scenario paper-consistent --method ie --alpha 1
  clik-pin bound --robot urdf/elbow3r.urdf --frame ee --method theta --theta 0.65 --alpha 5
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``bound``."""
    parser = add_subparser(subparsers, "bound", EXAMPLES)
    add_robot_options(parser)
    add_method_options(parser)
    add_quiet(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run once, evaluate Theorem 1 along the run, print the bound; exit 1 if α violates it."""
    args.scenario = args.scenario or "paper"
    scenario = get_scenario(args.scenario)
    robot = load_robot(args.robot)
    task = make_task(scenario.task, robot.model, args.frame or scenario.frame)
    result = run_named_scenario(args, robot, task=task)
    quantities = run_bound(result, LawSpec.make(task, scenario.path, args.alpha))
    weight = float(result.params["weight"])
    bound = quantities.bound(weight)
    holds = quantities.holds(weight)
    if not args.quiet:
        print(
            f"{result.label} on {robot.name}/{task.frame}, scenario {args.scenario!r}, "
            f"T_s = {quantities.dt:g} s, n = {quantities.n}"
        )
        print(
            f"  η = max‖J#‖∞ = {quantities.eta:.4g}   ν = max_i‖∂_iJ‖∞ = {quantities.nu:.4g}   "
            f"max‖Δθ[k+1]‖∞ = {quantities.dtheta_next:.4g}"
        )
        if weight > 0:
            print(
                f"  Theorem 1 (eq. 17): α < 1/(T_s·{weight:g}) − nνη‖Δθ‖∞ = {bound:.4g}   "
                f"α = {args.alpha:g}: {'holds' if holds else 'VIOLATED'}"
            )
            print(
                f"  exact contraction along the run: max ρ(∂φ/∂θ) = {quantities.spectral_radius(weight):.4g}, "
                f"max ‖∂φ/∂θ‖∞ = {quantities.lipschitz(weight):.4g}"
            )
        else:
            print("  explicit Euler does not iterate: Theorem 1 does not restrict α (the bound is +inf)")
        if result.diverged:
            print(f"  the run stopped early: {result.stop_reason}")
    return 0 if holds else 1
