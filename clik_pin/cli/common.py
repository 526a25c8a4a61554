"""Options shared by the subcommands, with one vocabulary everywhere."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clik_pin import defaults
from clik_pin.exceptions import InvalidArgument
from clik_pin.integrators import METHOD_NAMES, SOLVERS
from clik_pin.paper.scenarios import SCENARIOS

if TYPE_CHECKING:
    from clik_pin.result import Result
    from clik_pin.robot import Robot
    from clik_pin.study.points import Problem
    from clik_pin.taskfile import TaskFile


#: The values of ``--limits``, on every subcommand that has limits.
LIMIT_CHOICES = ("saturate", "clamp", "off")


def study_limits(choice: str) -> bool | str:
    """``--limits`` of a study as :class:`~clik_pin.study.points.Problem` keeps it.

    ``off`` is ``False`` and ``saturate`` is ``True`` (the model's limits, saturated), so problem
    keys, and the CSVs that ``--resume`` reads, stay those of the former on/off flag.
    """
    return {"off": False, "saturate": True}.get(choice, choice)


class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps example layout in epilogs and shows defaults, once.

    A default is added to an option's help only if the help does not state it already and it
    is a value (not ``None`` or a flag's ``False``, whose meaning the help text gives).
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS):
            return text
        return super()._get_help_string(action)


def add_subparser(subparsers: argparse._SubParsersAction, name: str, examples: str) -> argparse.ArgumentParser:
    """The subparser ``name``: its help from :data:`clik_pin.cli.SUBCOMMANDS`, an ``examples:`` epilog."""
    from clik_pin.cli import SUBCOMMANDS

    help_text = SUBCOMMANDS[name]
    return subparsers.add_parser(
        name, help=help_text, description=help_text, epilog="examples:\n" + examples, formatter_class=Formatter
    )


def add_robot_options(parser: argparse.ArgumentParser, *, many: bool = False) -> None:
    """``--robot``, ``--frame``, ``--scenario`` (with ``many``: ``--scenarios``, a list, for studies)."""
    group = parser.add_argument_group("robot and path")
    group.add_argument(
        "--robot", default="elbow3r", help="elbow3r (bundled), a .urdf path, or an example-robot-data name"
    )
    group.add_argument("--frame", default=None, help="task frame name (default: the scenario's, 'ee' for elbow3r)")
    if many:
        group.add_argument(
            "--scenarios", nargs="+", default=None, choices=sorted(SCENARIOS), metavar="SCENARIO",
            help=f"the paper's paths (one of {', '.join(sorted(SCENARIOS))}; default without --offset/--target-pose: "
            "paper)",
        )
        return
    group.add_argument(
        "--scenario", default=None, choices=sorted(SCENARIOS),
        help="named scenario giving q0 and the path (default on elbow3r without a path: paper)",
    )


def add_method_options(parser: argparse.ArgumentParser, *, many: bool = False) -> None:
    """``--method``, ``--theta``, ``--alpha``, ``--iterations``, ``--solver``.

    With ``many``, methods, thetas and alphas take lists (for sweeps).
    """
    group = parser.add_argument_group("method")
    if many:
        group.add_argument(
            "--methods", nargs="+", default=["ee", "ie", "et", "it"], choices=METHOD_NAMES, metavar="METHOD",
            help=f"methods, from {', '.join(METHOD_NAMES)}",
        )
        group.add_argument("--thetas", nargs="+", type=float, default=[], metavar="THETA",
                           help="ϑ values for method 'theta'")
    else:
        group.add_argument("--method", default=defaults.METHOD, choices=METHOD_NAMES,
                           help="ee explicit Euler, ie implicit Euler, et explicit trapezoid, it implicit trapezoid, "
                           "theta ϑ-method")
        group.add_argument("--theta", type=float, default=None, help="ϑ in [0, 1] for --method theta (0 = ee, 1 = ie)")
        group.add_argument("--alpha", type=float, default=defaults.ALPHA, help="feedback gain α [1/s]")
    group.add_argument("--solver", default="fixed-point", choices=sorted(SOLVERS), help="implicit-step solver")
    if many:
        group.add_argument("--iterations", default="paper",
                           help="fixed-point iterations: paper (M = floor(5(1+α)), eq. 52), a count N, "
                           "or tol:1e-10[,cap:N]")
    else:
        group.add_argument("--iterations", default=None,
                           help="implicit-step iterations: tol:X[,cap:N], a count N, or paper (M = floor(5(1+α)), "
                           f"eq. 52) (default: {defaults.ITERATIONS}; paper for a scenario)")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet``."""
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors (no progress bar)")


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to show a progress bar: not with ``-q`` and only on a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


class _NoProgress:
    """Stands in for a tqdm bar when progress is not shown."""

    def update(self, n: int = 1) -> None:
        """Do nothing."""


@contextmanager
def progress(args: argparse.Namespace, total: int, desc: str) -> Iterator[Any]:
    """A progress bar on stderr, or a silent stand-in (see :func:`show_progress`).

    Use as ``with progress(args, n, "run") as bar: ... bar.update()``; the bar is removed
    when the block ends.
    """
    if not show_progress(args):
        yield _NoProgress()
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, file=sys.stderr, leave=False, dynamic_ncols=True)
    try:
        yield bar
    finally:
        bar.close()


def add_task_options(parser: argparse.ArgumentParser, *, many: bool = False) -> None:
    """The task and path options of runs on any robot (with ``many``, ``--dt`` takes a list).

    ``--task``, ``--mask``, the path (``--offset``/``--rotate-deg`` or ``--target-pose``),
    ``--steps``, ``--dt``, ``--scaling``, ``--q0``, ``--inverse``, ``--damping``, ``--limits``.
    """
    from clik_pin.inverse import INVERSE_NAMES
    from clik_pin.paths import SCALINGS
    from clik_pin.tasks import TASKS

    group = parser.add_argument_group("task and path (instead of --scenario)")
    group.add_argument("--task", default=None, choices=sorted(TASKS), help="task kind (default with a path: pose)")
    group.add_argument("--mask", nargs="+", type=int, default=None, metavar="0|1",
                       help="track only these task axes, one 0/1 per axis (pose: vx vy vz wx wy wz)")
    group.add_argument("--offset", nargs=3, type=float, default=None, metavar=("DX", "DY", "DZ"),
                       help="path to the start pose moved by this world offset [m]")
    group.add_argument("--rotate-deg", nargs=3, type=float, default=None, metavar=("RX", "RY", "RZ"),
                       help="with --offset: also rotate by these roll-pitch-yaw angles about world axes [deg]")
    if many:
        group.add_argument("--target-pose", nargs=6, type=float, default=None,
                           metavar=("X", "Y", "Z", "RX", "RY", "RZ"), help="path to this world pose [m, deg]")
        group.add_argument("--tasks", default=None, metavar="FILE.toml",
                           help="study a stack of tasks read from this TOML file (docs/task-files.md) instead of "
                                "one task; its robot (unless --robot names another) and free_base come with it")
        group.add_argument("--steps", type=int, default=300, help="N, number of steps of the path")
        group.add_argument("--dt", nargs="+", type=float, default=[0.01], help="sample periods T_s [s]")
        group.add_argument("--scaling", default="quintic", choices=SCALINGS, help="time scaling of the path")
    else:  # defaults filled in by `run`, so that options a scenario would ignore can be refused
        group.add_argument("--target-pose", nargs="+", type=float, default=None, metavar="X Y Z [RX RY RZ]",
                           help="path to this world position [m] and roll-pitch-yaw [deg] (angles for tasks with "
                           "orientation)")
        group.add_argument("--steps", type=int, default=None, help="N, number of steps of the path (default: 300)")
        group.add_argument("--dt", type=float, default=None, help="sample period T_s [s] (default: 0.01)")
        group.add_argument("--scaling", default=None, choices=SCALINGS,
                           help="time scaling of the path (default: quintic)")
    group.add_argument("--q0", nargs="+", type=float, default=None, metavar="Q",
                       help="start configuration, nq values (default: the arm's home, else neutral)")
    group.add_argument("--inverse", default="minimum-norm", choices=INVERSE_NAMES, help="generalized inverse")
    group.add_argument("--damping", type=float, default=None, help="λ of --inverse damped, λ_max of singularity-robust")
    if many:
        group.add_argument("--limits", default="off", choices=LIMIT_CHOICES,
                           help="joint limits: saturate (constraints of the step, SNS, where the model has limits), "
                           "clamp (clip after each step) or off (the default of a study)")
        return
    group.add_argument("--limits", default=None, choices=LIMIT_CHOICES,
                       help="joint limits: saturate (constraints of the step, SNS; the default where the model has "
                       "limits, not for a scenario), clamp (clip after each step) or off")
    group.add_argument("--no-limits", action="store_true", help=argparse.SUPPRESS)  # old spelling of --limits off
    group.add_argument("--velocity-limits", default=None, choices=("model", "off"),
                       help="joint speed limits kept by the step (default: the model's when saturating)")
    group.add_argument("--tolerance", nargs="+", type=float, default=None, metavar="M [RAD]",
                       help="largest final error for status ok: linear [m] and angular [rad] (default: 1e-3 1e-2); "
                       "one number for both")


def run_named_scenario(args: argparse.Namespace, robot: Robot, **options: Any) -> Result:
    """The run of ``--scenario`` on ``robot`` with the method options of ``args`` (``run``, ``bound``).

    The scenario's θ[0] is used when ``robot`` is the scenario's own
    (:func:`clik_pin.paper.scenarios.scenario_start`); a singular Jacobian stops the run.
    """
    from clik_pin.paper.scenarios import run_scenario

    return run_scenario(
        args.scenario or "paper",
        robot=robot,
        frame=args.frame,
        method=args.method,
        theta=args.theta,
        alpha=args.alpha,
        solver=args.solver,
        iterations="paper" if args.iterations is None else args.iterations,
        on_singular="stop",
        warn=False,
        **options,
    )


def add_study_method_options(parser: argparse.ArgumentParser) -> None:
    """The method options of a study: lists of methods, ϑ, solvers and iteration rules."""
    group = parser.add_argument_group("method")
    group.add_argument(
        "--methods", nargs="+", default=["ee", "ie", "et", "it"], choices=METHOD_NAMES, metavar="METHOD",
        help=f"methods, from {', '.join(METHOD_NAMES)}",
    )
    group.add_argument(
        "--thetas", nargs="+", type=float, default=[], metavar="THETA", help="ϑ values for method 'theta'"
    )
    group.add_argument("--solver", nargs="+", default=["fixed-point"], choices=sorted(SOLVERS), metavar="SOLVER",
                       help=f"implicit-step solvers, from {', '.join(sorted(SOLVERS))}")
    group.add_argument("--iterations", nargs="+", default=["paper"], metavar="RULE",
                       help="iteration rules: paper (M = floor(5(1+α)), eq. 52), a count N, or tol:1e-10[,cap:N]")


def add_executor_options(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--oversubscribe``, ``--dask``, ``--chunk-size``."""
    group = parser.add_argument_group("execution")
    group.add_argument("--workers", type=int, default=None,
                       help="worker processes of the local pool, at most the machine's cores (1: serial; default: 2, "
                       "or the cores if fewer)")
    group.add_argument("--oversubscribe", action="store_true",
                       help="allow more --workers (or --dask local:N workers) than cores, up to 8 per core")
    group.add_argument("--dask", default=None, metavar="ADDRESS",
                       help="run on a Dask scheduler (tcp://HOST:8786) or a local Dask cluster (local[:N]) instead")
    group.add_argument("--chunk-size", type=int, default=None,
                       help="runs per task sent to a worker (default: about 32 tasks, at most 256 runs each)")


def check_executor_options(args: argparse.Namespace) -> None:
    """Check ``--workers``, ``--dask local:N`` and ``--chunk-size`` before any work (fills in ``--workers``).

    Raises:
        InvalidArgument: For a count below 1, or more workers than cores without ``--oversubscribe``.
    """
    from clik_pin.processes import check_workers
    from clik_pin.study.cluster import LOCAL
    from clik_pin.study.sweep import default_workers

    if args.workers is None:
        args.workers = default_workers()
    check_workers(args.workers, oversubscribe=args.oversubscribe)
    local = LOCAL.match(args.dask or "")
    if local and local.group(1):
        check_workers(int(local.group(1)), option="--dask local:N", oversubscribe=args.oversubscribe)
    if args.chunk_size is not None and args.chunk_size < 1:
        raise InvalidArgument(f"--chunk-size must be >= 1, got {args.chunk_size}")


@contextmanager
def executor_of(args: argparse.Namespace) -> Iterator[Any]:
    """The executor of ``--dask`` (a Dask cluster), else ``"process"`` (the engine's pool of ``--workers``)."""
    if args.dask is None:
        yield "process"
        return
    from clik_pin.study.cluster import dask_executor

    with dask_executor(args.dask, oversubscribe=getattr(args, "oversubscribe", False)) as executor:
        yield executor


def check_out(path: str, *, force: bool, resume: bool = False) -> None:
    """Refuse an existing study output before any work, unless ``--force`` (or ``--resume``) lets it be replaced.

    Raises:
        OutputError: If ``path`` exists without ``--force``/``--resume``, or is a folder.
    """
    from clik_pin.exceptions import OutputError

    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{str(target)!r} is a folder; give a file name for --out")
    if target.exists() and not (force or resume):
        raise OutputError(f"{str(target)!r} exists; pass --force to replace it, or --resume to add to it")


def study_problems(args: argparse.Namespace) -> list[Problem]:
    """The problems of a study's options: the ``--scenarios`` on ``--robot``, or its own path per ``--dt``."""
    from clik_pin.study.points import Problem

    if getattr(args, "tasks", None) is not None:
        return _task_file_problems(args)
    if has_custom_path(args):
        if getattr(args, "scenarios", None):
            raise InvalidArgument("give either --scenarios or a path (--offset/--target-pose), not both")
        return [
            Problem(
                robot=args.robot, frame=args.frame, task=args.task or "pose",
                mask=tuple(args.mask) if args.mask else None,
                offset=tuple(args.offset) if args.offset is not None else None,
                rotate_deg=tuple(args.rotate_deg) if args.rotate_deg is not None else None,
                target_pose=tuple(args.target_pose) if args.target_pose is not None else None,
                steps=args.steps, dt=dt, scaling=args.scaling,
                q0=tuple(args.q0) if args.q0 is not None else None,
                inverse=args.inverse, damping=args.damping, limits=study_limits(args.limits),
            )
            for dt in (args.dt if isinstance(args.dt, list) else [args.dt])
        ]
    from clik_pin.paper.scenarios import scenario_problem

    return [
        scenario_problem(name, args.robot, frame=args.frame, inverse=args.inverse, damping=args.damping,
                         limits=study_limits(args.limits))
        for name in args.scenarios or ["paper"]
    ]


#: Options that describe one task or one path, which a task file's tables replace.
SINGLE_TASK_OPTIONS = (("scenario", "--scenario"), ("scenarios", "--scenarios"), ("frame", "--frame"),
                       ("task", "--task"), ("mask", "--mask"), ("offset", "--offset"), ("rotate_deg", "--rotate-deg"),
                       ("target_pose", "--target-pose"))


def task_file_problem(args: argparse.Namespace, task_file: TaskFile, robot: str, **fields: Any) -> Problem:
    """The problem of ``--tasks FILE``: its text (a remote worker needs no file), robot and free base travel with it.

    Args:
        args: The command's options (``tasks``, ``free_base``).
        task_file: The file, read (:func:`clik_pin.taskfile.load_task_file`).
        robot: The robot spec (the file's unless the command names another).
        **fields: The other :class:`~clik_pin.study.points.Problem` fields (steps, dt, q0, ...).

    Raises:
        InvalidArgument: For an option that describes one task or path (named) beside ``--tasks``.
    """
    from clik_pin.study.points import Problem

    given = [flag for name, flag in SINGLE_TASK_OPTIONS if getattr(args, name, None) is not None]
    if given:
        raise InvalidArgument(f"{', '.join(given)} describe one task or path; with --tasks each task is a table of "
                              "the file (drop them, or leave out --tasks)")
    return Problem(robot=robot, task="stack", tasks=task_file.text, tasks_source=str(args.tasks),
                   free_base=bool(getattr(args, "free_base", False) or task_file.free_base), **fields)


def _task_file_problems(args: argparse.Namespace) -> list[Problem]:
    """The problems of ``--tasks FILE``, one per ``--dt``."""
    from clik_pin.taskfile import load_task_file

    task_file = load_task_file(args.tasks)
    robot = task_file.robot if task_file.robot and args.robot == "elbow3r" else args.robot
    return [
        task_file_problem(args, task_file, robot, steps=args.steps, dt=dt, scaling=args.scaling,
                          q0=tuple(args.q0) if args.q0 is not None else None, inverse=args.inverse,
                          damping=args.damping, limits=study_limits(args.limits))
        for dt in (args.dt if isinstance(args.dt, list) else [args.dt])
    ]


def has_custom_path(args: argparse.Namespace) -> bool:
    """Whether the path comes from ``--offset``/``--target-pose`` rather than a scenario."""
    return args.offset is not None or args.target_pose is not None


def writable_out(path: str, force: bool) -> None:
    """Check before computing that ``--out`` can be written, with a message in CLI words.

    Raises:
        OutputError: If the file exists without ``--force``, or its folder is not writable.
    """
    from clik_pin.exceptions import OutputError
    from clik_pin.result import check_writable, result_path

    target = result_path(path)
    if target.exists() and not target.is_dir() and not force:
        raise OutputError(f"{str(target)!r} exists; pass --force to replace it")
    check_writable(target, overwrite=force)
