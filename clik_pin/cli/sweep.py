"""``clik-pin sweep``: a grid of runs on any robot and path (methods × ϑ × α × solvers × rules × T_s) into a CSV."""

from __future__ import annotations

import argparse
import functools

from clik_pin.cli.common import (
    add_executor_options,
    add_quiet,
    add_robot_options,
    add_study_method_options,
    add_subparser,
    add_task_options,
    check_executor_options,
    check_out,
    executor_of,
    show_progress,
    study_problems,
)
from clik_pin.exceptions import ClikError, InvalidArgument

EXAMPLES = """  clik-pin sweep --methods ee ie et it --alpha 0 21 0.1 --out fig1.csv   # the paper's elbow, Fig. 1
  clik-pin sweep --robot panda --task pose --offset 0.1 0 0 --rotate-deg 0 0 30 --steps 100 --dt 0.01 0.02 \\
      --methods ie it --solver fixed-point newton --alpha 0 200 5 --out panda.csv --margins
  clik-pin sweep --methods it --alpha 0 20 0.5 --out it.csv --resume   # skip rows already in it.csv
  clik-pin sweep --methods ie it --alpha 0 50 0.5 --out big.csv --dask local:2          # a local Dask cluster
  clik-pin sweep --methods ie it --alpha 0 50 0.5 --out big.csv --dask tcp://10.0.0.1:8786
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``sweep``."""
    parser = add_subparser(subparsers, "sweep", EXAMPLES)
    add_robot_options(parser, many=True)
    add_task_options(parser, many=True)
    add_study_method_options(parser)
    add_gain_options(parser)
    parser.add_argument("--out", required=True, help="CSV file to write (atomically, at checkpoints; one sweep at a "
                        "time: a lock file OUT.lock is held while it runs)")
    parser.add_argument("--force", action="store_true", help="replace --out if it exists")
    parser.add_argument("--resume", action="store_true",
                        help="skip points already in --out (its rows are checked; a torn last row is run again)")
    parser.add_argument("--no-bound", action="store_true", help="skip Theorem 1's quantities along each run (faster)")
    parser.add_argument("--margins", action="store_true", help="print the stability margins of the sweep at the end")
    add_executor_options(parser)
    add_quiet(parser)
    parser.set_defaults(func=run)


def add_gain_options(parser: argparse.ArgumentParser) -> None:
    """``--alpha START STOP STEP`` or ``--alphas A1 A2 ...``."""
    group = parser.add_argument_group("gains")
    group.add_argument("--alpha", nargs=3, type=float, metavar=("START", "STOP", "STEP"), default=None,
                       help="α from START to STOP (inclusive) in steps of STEP [1/s]")
    group.add_argument("--alphas", nargs="+", type=float, default=None, metavar="ALPHA", help="explicit α values [1/s]")


def gains(args: argparse.Namespace) -> list[float]:
    """The α values of ``--alpha``/``--alphas``.

    Raises:
        InvalidArgument: If neither or both are given.
    """
    from clik_pin.study.sweep import alpha_grid
    from clik_pin.validation import non_negative

    if (args.alpha is None) == (args.alphas is None):
        raise InvalidArgument("give the gains either as --alpha START STOP STEP or as --alphas A1 A2 ...")
    if args.alpha is not None:
        return alpha_grid(*args.alpha)
    return [non_negative(alpha, "--alphas value", " [1/s]") for alpha in args.alphas]


def settings(rows: list[dict]) -> dict[tuple[str, str, str], list[dict]]:
    """Rows by (problem, solver, iteration rule); explicit methods' rows join every setting of their problem."""
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for row in rows:
        if row["implicit"]:
            groups.setdefault((row["problem"], row["solver"], row["iterations"]), []).append(row)
    for row in rows:
        if not row["implicit"]:
            keys = [key for key in groups if key[0] == row["problem"]] or [(row["problem"], "-", "-")]
            for key in keys:
                groups.setdefault(key, []).append(row)
    return groups


def run(args: argparse.Namespace) -> int:
    """Check everything, build the grid, run it (process pool or Dask), write the CSV.

    Every check ``run`` makes is made here for every point before any work (exit 2, the same
    message); a sweep of which no run was valid exits 1.
    """
    from clik_pin.study.margins import margins, text_table
    from clik_pin.study.points import SCHEMA, check_points, evaluate_point, grid
    from clik_pin.study.sweep import run_sweep

    check_out(args.out, force=args.force, resume=args.resume)
    check_executor_options(args)
    points = grid(
        study_problems(args), args.methods, gains(args), thetas=args.thetas, solvers=args.solver,
        iterations=args.iterations,
    )
    check_points(points)
    evaluate = functools.partial(evaluate_point, bound=not args.no_bound)
    with executor_of(args) as executor:
        rows = run_sweep(
            points, evaluate, SCHEMA, csv_path=args.out, executor=executor, workers=args.workers,
            resume=args.resume, progress=show_progress(args), chunk_size=args.chunk_size,
            overwrite=args.force, oversubscribe=args.oversubscribe,
        )
    errors = [row for row in rows if row["verdict"] == "error"]
    if rows and len(errors) == len(rows):
        raise ClikError(f"no run of the sweep was valid ({len(rows)} rows in {args.out}, all errors), e.g.: "
                        f"{errors[0]['stop_reason']}")
    if not args.quiet:
        print(f"wrote {len(rows)} rows to {args.out}")
        if errors:
            print(f"{len(errors)} runs failed by themselves (verdict error), e.g.: {errors[0]['stop_reason']}")
        if args.margins:
            for (_, solver, rule), group in settings(rows).items():
                first = group[0]
                print(f"\nmargins on {first['robot']}/{first['frame']}, {first['path']}, T_s = {first['dt']:g} s, "
                      f"solver {solver}, iterations {rule}:")
                print(text_table(margins(group)))
    return 0
