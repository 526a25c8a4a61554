"""``clik-pin margins``: per method, the gains at which CLIK stops being stable on a robot and path (bisection)."""

from __future__ import annotations

import argparse
import functools
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from clik_pin.cli.common import (
    add_executor_options,
    add_quiet,
    add_robot_options,
    add_subparser,
    add_task_options,
    check_executor_options,
    executor_of,
    study_problems,
)
from clik_pin.exceptions import InvalidArgument

if TYPE_CHECKING:
    from clik_pin.study.points import Problem, StudyPoint

#: The files ``--out`` receives.
OUTPUTS = ("margins.json", "margins.csv", "margins.png")
#: Default search, in units of 1/T_s: every method of the paper loses stability by α·T_s = 2
#: (explicit Euler and trapezoid at 2, Algorithm 1's implicit steps near 1 and 2), so the search
#: ends a little past 2/T_s; the coarse grid has 42 gains and the brackets end 1/1000 of 1/T_s
#: wide, whatever T_s (the paper's 21, 0.5 and 0.01 at T_s = 0.1 s).
ALPHA_MAX_TIMES_DT = 2.1
COARSE_STEP_TIMES_DT = 0.05
RESOLUTION_TIMES_DT = 0.001

EXAMPLES = """  clik-pin margins                                   # the paper's elbow arm and path (scenario paper)
  clik-pin margins --scenarios paper-consistent --methods ie it --resolution 0.01
  clik-pin margins --robot panda --task pose --offset 0.1 0 0 --rotate-deg 0 0 30 --steps 100 \\
      --methods ie it --solver newton --alpha-max 200 --out panda_margins
  clik-pin margins --robot ur5 --task position --target-pose 0.4 0.2 0.4 0 0 0 --dask local:2
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``margins``."""
    from clik_pin.integrators import METHOD_NAMES, SOLVERS

    parser = add_subparser(subparsers, "margins", EXAMPLES)
    add_robot_options(parser, many=True)
    add_task_options(parser, many=True)  # the study options (steps, dt, limits as a study takes them)
    group = parser.add_argument_group("methods and search")
    group.add_argument("--methods", nargs="+", default=["ee", "ie", "et", "it"], choices=METHOD_NAMES,
                       metavar="METHOD", help=f"methods, from {', '.join(METHOD_NAMES)}")
    group.add_argument("--thetas", nargs="+", type=float, default=[], metavar="THETA", help="ϑ values for 'theta'")
    group.add_argument("--solver", default="fixed-point", choices=sorted(SOLVERS), help="implicit-step solver")
    group.add_argument("--iterations", default="paper", help="iteration rule (paper: M = floor(5(1+α)), eq. 52)")
    group.add_argument("--alpha-max", type=float, default=None,
                       help=f"end of the search [1/s] (default: {ALPHA_MAX_TIMES_DT:g}/T_s, past every method's bound "
                       "2/T_s: 21 at the paper's T_s = 0.1 s)")
    group.add_argument("--coarse-step", type=float, default=None,
                       help=f"step of the bracketing grid [1/s] (default: {COARSE_STEP_TIMES_DT:g}/T_s, "
                       f"{ALPHA_MAX_TIMES_DT / COARSE_STEP_TIMES_DT:.0f} coarse gains)")
    group.add_argument("--resolution", type=float, default=None,
                       help=f"width of the final brackets [1/s] (default: {RESOLUTION_TIMES_DT:g}/T_s)")
    parser.add_argument("--out", default=None, help="folder for margins.json, margins.csv (every run) and margins.png")
    parser.add_argument("--force", action="store_true", help="replace those files in --out if they exist")
    add_executor_options(parser)
    add_quiet(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Search the margins, print the table, write JSON, CSV and the plot."""
    from clik_pin.integrators import IterationRule, get_method
    from clik_pin.study.points import NOT_USED, StudyPoint, check_points
    from clik_pin.study.sweep import alpha_grid
    from clik_pin.validation import positive

    folder = Path(args.out) if args.out else None
    if folder is not None:
        _check_folder(folder, args.force)
    check_executor_options(args)
    problems = study_problems(args)
    if len(problems) != 1:
        raise InvalidArgument("margins searches one problem at a time: give one scenario or one --dt")
    problem = problems[0]
    _search_defaults(args, positive(problem.dt, "dt", " [s]"))
    positive(args.resolution, "--resolution", " [1/s]")
    grid = alpha_grid(0.0, positive(args.alpha_max, "--alpha-max", " [1/s]"),
                      positive(args.coarse_step, "--coarse-step", " [1/s]"))
    if "theta" in args.methods and not args.thetas:
        raise InvalidArgument("method 'theta' needs ϑ values: pass --thetas 0.35 0.65")
    rule = IterationRule.parse(args.iterations).label
    points = []
    for method in args.methods:
        for theta in args.thetas if method == "theta" else [None]:
            implicit = get_method(method, theta).implicit
            points.append(StudyPoint(problem, method, 0.0, theta, args.solver if implicit else NOT_USED,
                                     rule if implicit else NOT_USED))
    check_points(points + [replace(point, alpha=grid[-1]) for point in points])  # run's checks, at both ends
    if folder is None:
        return _search(args, problem, points)
    from clik_pin.files import exclusive

    with exclusive(folder / "margins"):
        _check_folder(folder, args.force)  # again, now that no other run can write it
        return _search(args, problem, points, folder)


def _search_defaults(args: argparse.Namespace, dt: float) -> None:
    """Fill in ``--alpha-max``, ``--coarse-step`` and ``--resolution`` from T_s where they are not given."""
    if args.alpha_max is None:
        args.alpha_max = round(ALPHA_MAX_TIMES_DT / dt, 10)
    if args.coarse_step is None:
        args.coarse_step = round(COARSE_STEP_TIMES_DT / dt, 10)
    if args.resolution is None:
        args.resolution = round(RESOLUTION_TIMES_DT / dt, 10)


def _check_folder(folder: Path, force: bool) -> None:
    """Refuse an --out that is a file, or holds margins files, without ``--force``."""
    from clik_pin.exceptions import OutputError

    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{str(folder)!r} is a file; --out takes a folder (for margins.json, .csv, .png)")
    present = [name for name in OUTPUTS if (folder / name).exists()]
    if present and not force:
        raise OutputError(f"{str(folder)!r} already holds {', '.join(present)}; pass --force to replace them, "
                          "or choose another --out")


def _search(args: argparse.Namespace, problem: Problem, points: list[StudyPoint], folder: Path | None = None) -> int:
    """Run the search, print the table, write the files into ``folder``."""
    from clik_pin.study.margins import text_table
    from clik_pin.study.points import SCHEMA, evaluate_point
    from clik_pin.study.search import find_margins
    from clik_pin.study.sweep import write_csv

    with executor_of(args) as executor:
        pool = None
        if executor == "process" and args.workers > 1:
            from clik_pin.study.sweep import process_pool

            pool = process_pool(args.workers, oversubscribe=args.oversubscribe)
        try:
            table, rows = find_margins(
                points, alpha_max=args.alpha_max, coarse_step=args.coarse_step, resolution=args.resolution,
                executor=pool if executor == "process" else executor,
                evaluate=functools.partial(evaluate_point, bound=True),
            )
        finally:
            if pool is not None:
                pool.shutdown()
    errors = [row for row in rows if row["verdict"] == "error"]
    if not args.quiet:
        print(f"stability margins on {problem.robot}, {problem.path_text()}, N = {problem.steps}, "
              f"T_s = {problem.dt:g} s (α [1/s], to ±{args.resolution:g} by bisection; '> x': none up to x):")
        print(text_table(table))
        if errors:
            print(f"{len(errors)} runs failed by themselves, e.g.: {errors[0]['stop_reason']}")
    if folder is not None:
        from clik_pin.files import write_json
        from clik_pin.study.plot import margins_figure

        write_json(folder / "margins.json", {"problem": problem.path_text(), "robot": problem.robot,
                                             "resolution": args.resolution, "margins": table})
        rows.sort(key=lambda row: (row["label"], row["alpha"]))
        write_csv(rows, folder / "margins.csv", SCHEMA)
        margins_figure(rows, table, folder / "margins.png", title=f"{problem.robot}: {problem.path_text()}")
        if not args.quiet:
            print(f"wrote {folder}/margins.json, margins.csv and margins.png")
    return 0
