"""``clik-pin paper``: reproduce Section 4 (Figs. 1-2, margins, claims) for both readings of eq. (51)."""

from __future__ import annotations

import argparse

from clik_pin.cli.common import add_quiet, add_subparser, show_progress
from clik_pin.inverse import INVERSE_NAMES
from clik_pin.paper.constants import INVERSE, SCENARIO_NAMES
from clik_pin.paper.reproduce import DEFAULT_OUT, reproduce
from clik_pin.study.sweep import default_workers

EXAMPLES = """  clik-pin paper                      # everything into results/paper/ (about 10 s on 2 cores)
  clik-pin paper --out /tmp/paper --quick --no-solvers --no-replays
  clik-pin paper --scenarios paper-consistent --workers 1
  clik-pin paper --resume             # after Ctrl-C: keep the finished runs
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``paper``."""
    parser = add_subparser(subparsers, "paper", EXAMPLES)
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (one subfolder per scenario)")
    parser.add_argument(
        "--scenarios", nargs="+", default=list(SCENARIO_NAMES), choices=SCENARIO_NAMES, help="readings of eq. (51)"
    )
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (1: serial; default: 2, or the machine's cores if fewer)")
    parser.add_argument("--quick", action="store_true", help="α step 0.5 instead of 0.1 (a quick look)")
    parser.add_argument("--resume", action="store_true", help="reuse the runs already in <out>/<scenario>/sweep.csv")
    parser.add_argument("--no-budget", action="store_true", help="skip the converged-iteration check near the onsets")
    parser.add_argument(
        "--inverse", default=INVERSE, choices=INVERSE_NAMES, help="inverse implementation of the runs"
    )
    parser.add_argument("--no-solvers", action="store_true",
                        help="skip the solver comparison (Fig. 1 per solver, log-α sweep) in <out>/<scenario>/solvers/")
    parser.add_argument("--no-replays", action="store_true", help="skip the HTML replays in <out>/replays/")
    add_quiet(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the reproduction and print the margins tables."""
    reproduce(
        args.out,
        scenarios=args.scenarios,
        workers=default_workers() if args.workers is None else args.workers,
        quick=args.quick,
        resume=args.resume,
        budget=not args.no_budget,
        inverse=args.inverse,
        solver_report=not args.no_solvers,
        replays=not args.no_replays,
        progress=show_progress(args),
        echo=None if args.quiet else print,
    )
    return 0
