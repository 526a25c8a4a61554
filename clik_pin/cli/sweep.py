"""``clik-pin sweep``: a grid of runs (methods × ϑ × α × scenarios × solvers × rules) into a CSV."""

from __future__ import annotations

import argparse

from clik_pin.cli.common import add_method_options, add_quiet, add_subparser, show_progress
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import SOLVERS
from clik_pin.inverse import INVERSE_NAMES
from clik_pin.paper.constants import INVERSE
from clik_pin.paper.margins import margins, text_table
from clik_pin.paper.scenarios import SCENARIOS
from clik_pin.paper.sweep import grid, sweep
from clik_pin.study.sweep import alpha_grid

EXAMPLES = """  clik-pin sweep --methods ee ie et it --alpha 0 21 0.1 --out fig1.csv
  clik-pin sweep --methods theta --thetas 0.1 0.35 0.5 0.65 0.9 --alpha 0 20 0.1 --out fig2.csv
  clik-pin sweep --methods ie it --alphas 9 9.3 18.5 --iterations paper tol:1e-12,cap:1000 \\
      --scenarios paper paper-consistent --out near.csv
  clik-pin sweep --methods it --alpha 0 20 0.5 --out it.csv --resume   # skip rows already in it.csv
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``sweep``."""
    parser = add_subparser(subparsers, "sweep", EXAMPLES)
    add_method_options(parser, many=True)
    # add_method_options(many=True) defines single --solver/--iterations; allow lists here
    for action in parser._actions:
        if action.dest in ("solver", "iterations"):
            action.nargs = "+"
            action.default = [action.default]
    for action in parser._actions:
        if action.dest == "solver":
            action.choices = sorted(SOLVERS)
    group = parser.add_argument_group("grid")
    group.add_argument(
        "--alpha",
        nargs=3,
        type=float,
        metavar=("START", "STOP", "STEP"),
        default=None,
        help="α from START to STOP (inclusive) in steps of STEP [1/s]",
    )
    group.add_argument("--alphas", nargs="+", type=float, default=None, metavar="ALPHA", help="explicit α values [1/s]")
    group.add_argument("--scenarios", nargs="+", default=["paper"], choices=sorted(SCENARIOS), help="scenarios")
    parser.add_argument("--out", required=True, help="CSV file to write (atomically, at checkpoints)")
    parser.add_argument("--resume", action="store_true", help="skip points already in --out")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (1: serial)")
    parser.add_argument("--inverse", default=INVERSE, choices=INVERSE_NAMES, help="inverse implementation")
    parser.add_argument("--margins", action="store_true", help="print the stability margins of the sweep at the end")
    add_quiet(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the grid, run it, write the CSV."""
    if (args.alpha is None) == (args.alphas is None):
        raise InvalidArgument("give the gains either as --alpha START STOP STEP or as --alphas A1 A2 ...")
    alphas = alpha_grid(*args.alpha) if args.alpha is not None else args.alphas
    points = grid(
        args.methods,
        alphas,
        thetas=args.thetas,
        scenarios=args.scenarios,
        solvers=args.solver,
        iterations=args.iterations,
    )
    rows = sweep(
        points,
        csv_path=args.out,
        workers=args.workers,
        resume=args.resume,
        progress=show_progress(args),
        inverse=args.inverse,
    )
    if not args.quiet:
        print(f"wrote {len(rows)} rows to {args.out}")
        if args.margins:
            for scenario in args.scenarios:
                print(f"\nmargins, scenario {scenario!r}:")
                print(text_table(margins([row for row in rows if row["scenario"] == scenario])))
    return 0
