"""``clik-pin run``: one trajectory, saved to ``.npz``, with a short summary and an honest exit code.

Exit codes (:func:`exit_code`): 0 when the run followed its path (status ``ok``), 1 for every
other status (``missed``, ``diverged``, ``singular``, ``limited``, ``not-converged``), 2 for usage
errors. A run of the paper's scenarios (``--scenario``), whose failures are the point, exits 0
when it is ``missed``, ``not-converged`` or ``diverged`` having run all its steps; its status
still says which and why, on stderr unless ``-q``. The reason for a 1 is printed on stderr even
with ``-q``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from clik_pin import defaults
from clik_pin.cli.common import (
    add_method_options,
    add_quiet,
    add_robot_options,
    add_subparser,
    add_task_options,
    has_custom_path,
    progress,
    run_named_scenario,
    task_file_problem,
    writable_out,
)
from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import make_inverse
from clik_pin.paper.scenarios import get_scenario, scenario_start
from clik_pin.robot import Robot, load_robot
from clik_pin.simulate import run as run_clik
from clik_pin.spec import ClikSpec

EXAMPLES = """  clik-pin run --scenario paper --method it --alpha 5 --out run.npz
  clik-pin run --robot urdf/elbow3r.urdf --frame ee --scenario paper-consistent --method theta --theta 0.65 --alpha 10
  clik-pin run --scenario paper --method ie --alpha 12 --iterations tol:1e-12,cap:200
  clik-pin run --robot panda --offset 0.1 0 0 --rotate-deg 0 0 30
  clik-pin run --robot ur5 --task position --target-pose 0.4 0.3 0.4 --inverse singularity-robust
  clik-pin run --tasks examples/tasks/talos.toml --out talos.npz
"""

EXIT_CODES = """exit codes:
  0  the run followed its path (status ok); on a paper scenario (--scenario, the default without
     --offset/--target-pose) also missed, not-converged or diverged when it ran all its steps: the
     method's failure there is the point (the status and why are still printed, unless -q)
  1  any other status: missed, diverged, singular, limited, not-converged (why on stderr, even with -q)
  2  usage error
"""

#: Statuses of a ``--scenario`` run that exit 0 besides ``ok``: the method's failure on the paper's path is
#: the point (a ``diverged`` run only when it ran all its steps: joints ran away, the stop rule did not end it).
SCENARIO_EXEMPT = ("missed", "not-converged", "diverged")

#: Options that shape a path of --offset/--target-pose, and so mean nothing with a scenario.
PATH_OPTIONS = {"steps": "--steps", "dt": "--dt", "scaling": "--scaling", "task": "--task", "mask": "--mask",
                "q0": "--q0", "posture": "--posture"}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``run``."""
    parser = add_subparser(subparsers, "run", EXAMPLES + "\n" + EXIT_CODES)
    add_robot_options(parser)
    add_method_options(parser)
    add_task_options(parser)
    parser.add_argument("--posture", default=None, metavar="NAME",
                        help="start at this named posture instead of the default one (the names: "
                             "`clik-pin robots ROBOT`; an SRDF reference posture, home, neutral)")
    parser.add_argument("--out", default=None, help="write the result here (.npz, with a JSON header)")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    parser.add_argument("--free-base", action="store_true",
                        help="let a floating base (free-flyer or planar root joint: humanoids, quadrupeds, mobile "
                             "bases) move like a joint; by default it is held where --q0 puts it")
    parser.add_argument("--tasks", default=None, metavar="FILE.toml",
                        help="track a stack of tasks read from this TOML file (docs/task-files.md): several frames, "
                             "the centre of mass, relative poses, with weights and priority levels; its robot and "
                             "free_base are the defaults of --robot and --free-base")
    add_quiet(parser)
    parser.set_defaults(func=run, robot=None)  # None: elbow3r, or the task file's robot


def _step_progress(bar: Any) -> Callable[[int, Any], None]:
    """The per-step progress callback (the core calls it after each step)."""
    return lambda k, record: bar.update(1)


def run(args: argparse.Namespace) -> int:
    """Run, print the summary and warnings, save; exit 1 unless the run followed its path."""
    if args.out:  # fail before computing, not after
        writable_out(args.out, args.force)
    _refuse_ignored(args)
    custom = args.inverse != "minimum-norm" or args.damping is not None
    inverse = make_inverse(args.inverse, args.damping) if custom else None
    scenario = not has_custom_path(args) and args.tasks is None
    if args.tasks is not None:
        result = _run_task_file(args, inverse)
    else:
        args.robot = args.robot or "elbow3r"
        result = _run_scenario(args, load_robot(args.robot), inverse) if scenario else _run_to_target(args, inverse)
    if not args.quiet:
        print(result.summary())
        posture = result.params.get("start_posture")
        if posture:
            print(f"start posture: {posture}")
        hint = result.params.get("start_posture_hint")
        singular_start = any(w["kind"] == "near-singular-start" for w in result.warnings)
        if hint and (singular_start or result.params.get("start_posture_origin") == "neutral"):
            print(f"  {'the start is near-singular: ' if singular_start else ''}{hint}")
        for warning in result.warnings:
            step = "" if warning["step"] is None else f" at k={warning['step']}"
            print(f"clik-pin run: warning ({warning['kind']}{step}): {warning['message']}", file=sys.stderr)
    if args.out:
        written = result.save(args.out, overwrite=args.force)
        if not args.quiet:
            print(f"wrote {written}")
    code = exit_code(result, scenario=scenario)
    if result.status != "ok" and (code or not args.quiet):
        exempt = " (exit 0: a paper scenario, whose path error is the point)" if code == 0 else ""
        print(f"clik-pin run: {result.status}: {_why(result)}{exempt}", file=sys.stderr)
    return code


def exit_code(result, *, scenario: bool) -> int:  # noqa: ANN001 - Result
    """0 if ``result`` followed its path (status ``ok``), or is a paper scenario's failure run to its end; else 1.

    A scenario run exits 0 when ``missed``, ``not-converged`` or ``diverged`` without being
    stopped (:data:`SCENARIO_EXEMPT`): it reproduced the paper's run, whose failure is the point.
    """
    if result.status == "ok":
        return 0
    whole = not result.stop_reason
    return 0 if scenario and result.status in SCENARIO_EXEMPT and whole else 1


#: The warnings that name the cause of each status, most telling first (:func:`_why` takes the first found).
CAUSES = {
    "diverged": ("gain", "joint-speed", "not-converged"),
    "singular": ("out-of-reach", "stopped", "gain", "near-singular-start", "near-singular"),
    "not-converged": ("out-of-reach", "not-converged"),
    "limited": ("out-of-reach", "limit"),
    "missed": ("out-of-reach", "gain"),
}


def _why(result) -> str:  # noqa: ANN001 - Result
    """One line saying why a run did not follow its path: the most telling cause, then the verdict."""
    parts = []
    if result.stop_reason and result.status == "diverged":
        parts.append(f"stopped in step k={result.stop_step}: {result.stop_reason}")
    for kind in CAUSES.get(result.status, ()):
        found = [w["message"] for w in result.warnings if w["kind"] == kind]
        if found:
            parts.append(found[0])
            if len(parts) == 2 or result.status != "diverged":  # a divergence: its cause and how it showed
                break
    parts += [w["message"] for w in result.warnings if w["kind"] == "missed"][-1:]  # the verdict, not the start
    return "; ".join(parts) or f"final ‖error‖ {result.final_error_norm:.3g}"


def _refuse_ignored(args: argparse.Namespace) -> None:
    """Usage errors for options that would be silently dropped."""
    if args.rotate_deg is not None and args.offset is None:
        raise InvalidArgument(
            "--rotate-deg turns the start pose of an --offset path; add --offset 0 0 0 to only rotate"
        )
    if args.offset is not None and args.target_pose is not None:
        raise InvalidArgument("give either --offset (with --rotate-deg) or --target-pose, not both")
    if not has_custom_path(args) and getattr(args, "tasks", None) is None:
        given = [flag for name, flag in PATH_OPTIONS.items() if getattr(args, name) is not None]
        if given:
            raise InvalidArgument(
                f"{', '.join(given)} shape a path of --offset or --target-pose; the scenario has its own path "
                "(give --offset/--target-pose, or drop them)"
            )
    elif args.scenario is not None:
        raise InvalidArgument("give either --scenario or a path (--offset/--target-pose), not both")


def _limits(args: argparse.Namespace, scenario: bool) -> str | None:
    if args.no_limits:
        if args.limits not in (None, "off"):
            raise InvalidArgument(f"--no-limits and --limits {args.limits} contradict; give one of them")
        return "off"
    if args.limits is None:
        return "off" if scenario else None  # the paper's arm is unconstrained
    return str(args.limits)


def _run_scenario(args: argparse.Namespace, robot: Robot, inverse):  # noqa: ANN001, ANN202 - -> Result
    """A run along a named scenario's path (the paper's, by default on elbow3r)."""
    name = args.scenario
    if name is None:
        if scenario_start(get_scenario("paper"), robot) is None:
            raise InvalidArgument(
                f"no path for robot {robot.name!r}: give --offset DX DY DZ [--rotate-deg RX RY RZ] or "
                "--target-pose X Y Z [RX RY RZ] (the paper's scenarios run on elbow3r: --scenario paper)"
            )
        name = "paper"
    scenario = get_scenario(name)
    args.scenario = name
    with progress(args, scenario.path.n_steps, "run") as bar:
        result = run_named_scenario(
            args, robot, inverse=inverse, limits=_limits(args, scenario=True), velocity_limits=args.velocity_limits,
            tolerance=args.tolerance, callback=_step_progress(bar),
        )
    return result


def _run_to_target(args: argparse.Namespace, inverse):  # noqa: ANN001, ANN202 - -> Result
    """A run from q0 to the target of ``--offset``/``--rotate-deg`` or ``--target-pose``.

    The path is built as a study builds it (:func:`clik_pin.study.points.build_problem`), with
    the defaults of :mod:`clik_pin.defaults` filled in here.
    """
    from clik_pin.study.points import Problem, build_problem

    if args.posture is not None and args.q0 is not None:
        raise InvalidArgument("give either --q0 or --posture, not both")
    posture = None if args.posture is None else defaults.start_posture(load_robot(args.robot), args.posture)
    kind = args.task or defaults.TASK
    pose = None if args.target_pose is None else tuple(_target_pose(args.target_pose, kind))
    problem = Problem(
        robot=str(args.robot), frame=args.frame, task=kind, mask=tuple(args.mask) if args.mask else None,
        offset=tuple(args.offset) if args.offset is not None else None,
        rotate_deg=tuple(args.rotate_deg) if args.rotate_deg is not None else None, target_pose=pose,
        steps=defaults.TARGET_STEPS if args.steps is None else args.steps,
        dt=defaults.DT if args.dt is None else args.dt,
        scaling=args.scaling or "quintic",
        q0=tuple(args.q0) if args.q0 is not None else tuple(posture.q) if posture is not None else None,
        inverse=args.inverse, damping=args.damping,
    )
    built = build_problem(problem)
    if args.q0 is None and posture is None:  # the default start, which build_problem took
        posture = defaults.start_posture(built.robot)
    with progress(args, built.path.n_steps, "run") as bar:
        spec = ClikSpec(
            task=built.task, method=args.method, alpha=args.alpha, theta=args.theta, solver=args.solver,
            iterations=args.iterations, inverse=inverse, limits=_limits(args, scenario=False),
            velocity_limits=args.velocity_limits, tolerance=args.tolerance, free_base=args.free_base,
        )
        result = run_clik(
            built.robot, built.task.frame, built.path, built.q0, spec, on_singular="stop", warn=False,
            callback=_step_progress(bar),
            extra_params={
                "scenario": None, "target": built.path.x_d[-1].tolist(), "scaling": problem.scaling,
                "offset": args.offset, "rotate_deg": args.rotate_deg, "target_pose": args.target_pose,
                "mask": args.mask,
                "start_posture": "--q0" if posture is None else posture.describe(),
                "start_posture_origin": "q0" if posture is None else posture.origin,
                "start_posture_hint": None if posture is None else posture.hint(built.robot.model.nq),
            },
        )
    return result


def _run_task_file(args: argparse.Namespace, inverse):  # noqa: ANN001, ANN202 - -> Result
    """A run of the stack of ``--tasks`` from q0 along the geodesic to each task's target.

    The stack and its path are built as a study builds them (:func:`clik_pin.study.points.build_problem`
    of :func:`clik_pin.cli.common.task_file_problem`); the start is ``--q0``, ``--posture``, the
    file's ``q0`` or the robot's default posture, in that order.
    """
    from clik_pin.study.points import build_problem
    from clik_pin.taskfile import load_task_file

    task_file = load_task_file(args.tasks)
    robot_spec = args.robot or task_file.robot or "elbow3r"
    if args.posture is not None and args.q0 is not None:
        raise InvalidArgument("give either --q0 or --posture, not both")
    posture = None if args.posture is None else defaults.start_posture(load_robot(robot_spec), args.posture)
    start = args.q0 if args.q0 is not None else None if posture is None else posture.q
    problem = task_file_problem(
        args, task_file, robot_spec, steps=defaults.TARGET_STEPS if args.steps is None else args.steps,
        dt=defaults.DT if args.dt is None else args.dt, scaling=args.scaling or "quintic",
        q0=None if start is None else tuple(start),
    )
    built = build_problem(problem)
    if start is None and task_file.q0 is None:  # the default start, which build_problem took
        posture = defaults.start_posture(built.robot)
    with progress(args, built.path.n_steps, "run") as bar:
        spec = ClikSpec(
            task=built.task, method=args.method, alpha=args.alpha, theta=args.theta, solver=args.solver,
            iterations=args.iterations, inverse=inverse, limits=_limits(args, scenario=False),
            velocity_limits=args.velocity_limits, tolerance=args.tolerance, free_base=problem.free_base,
        )
        return run_clik(
            built.robot, None, built.path, built.q0, spec, on_singular="stop", warn=False,
            callback=_step_progress(bar),
            extra_params={
                "scenario": None, "tasks_file": str(args.tasks), "target": built.path.x_d[-1].tolist(),
                "scaling": problem.scaling,
                "start_posture": ("--q0" if args.q0 is not None else "the task file's q0") if posture is None
                else posture.describe(),
                "start_posture_origin": "q0" if posture is None else posture.origin,
            },
        )


def _target_pose(values: list[float], kind: str) -> list[float]:
    """``--target-pose`` as 6 numbers; the parts the task does not hold are refused (its ``pose_parts``)."""
    from clik_pin.tasks import task_class

    if len(values) not in (3, 6):
        raise InvalidArgument(f"--target-pose takes X Y Z [m] and optionally RX RY RZ [deg], got {len(values)} values")
    parts = task_class(kind).pose_parts
    if "rotation" not in parts and len(values) == 6 and any(values[3:]):
        raise InvalidArgument(
            f"--target-pose angles {values[3:]} would be ignored by the {kind} task; give X Y Z only, "
            "or --task pose to reach the orientation too"
        )
    if "rotation" in parts and len(values) == 3:
        raise InvalidArgument(f"the {kind} task needs the target's angles too: --target-pose X Y Z RX RY RZ")
    if "position" not in parts and any(values[:3]):
        raise InvalidArgument(
            f"--target-pose position {values[:3]} would be ignored by the {kind} task; give 0 0 0 RX RY RZ, "
            "or --task pose to reach the position too"
        )
    return list(values) + [0.0] * (6 - len(values))
