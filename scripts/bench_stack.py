"""Benchmark: a task stack on talos per step, clik_pin against pink, side by side (issue 22, target 2).

The target: per-step cost on talos (both soles held + left hand 10 cm forward + CoM held, 4 tasks;
nv = 38) ≤ 0.5× pink's ``solve_ik`` with the same four tasks (``FrameTask`` ×3, ``ComTask``) and
``ConfigurationLimit``, same robot and start.

This harness runs in clik_pin's venv. It writes clik_pin's start posture of talos
(``clik_pin.defaults.start_posture``: SRDF ``half_sitting``) to a ``.npy`` file, then runs R
rounds, each a pink round and then an ours round, so a load change on the shared machine hits both
alike:

- **pink**: ``scripts/bench_stack_pink.py`` in the pink venv (``--pink-python``), a child process
  per round; the problem and the timed cycle are described in that script's docstring (set target
  + ``solve_ik`` with daqp + ``integrate_inplace``, DT = 0.01 s, quintic 10 cm line along +x);
- **ours**: :func:`clik_pin_stack_step_times`, the same number of steps on the same line from the
  same start, each ``ClikController.step`` call timed with ``time.perf_counter_ns``.

**Ours**: ``ClikController`` on talos with a :class:`~clik_pin.tasks.TaskStack` of the same four
tasks (both soles' pose held, the position of ``gripper_left_base_link``, the centre of mass held),
one level with weights 1 (pink solves one weighted QP), ``free_base=True``, explicit Euler by
default (``--method``; one Jacobian and one solve per step, as pink's one QP), α = 5, limits
saturated (SNS, clik_pin's default: position limits and the model's speed limits; pink's
``ConfigurationLimit``).

Figures: per round the median step time of each side [µs]; over all rounds, the median and
quartiles of every step pooled and the ratio ours/pink of the pooled medians; per side the final
hand error against the line's end [m], each sole's drift [m] and the CoM's drift [m] (ours from
Pinocchio's forward kinematics on the final configuration, pink's from its own script).

Set up the pink venv first (pink pins its own pin; PyPI only)::

    python3 -m venv /work/venv-pink
    /work/venv-pink/bin/pip install pin-pink==4.4.0 daqp qpsolvers example-robot-data numpy
    /work/venv-pink/bin/pip install example-robot-data==5.0.0 example-robot-data-loaders==5.0.0

(pink 4.4.0, daqp 0.11.0, qpsolvers 4.13.0, pin 4.1.0, example-robot-data 5.0.0, numpy 2.4.6 here;
example-robot-data 5.0.0 to load the same talos files as clik_pin's venv). Then, from the
repository root::

    python scripts/bench_stack.py --rounds 5 --steps 300 --json results/bench/stack.json
    python scripts/bench_stack.py --pink-python /other/venv/bin/python --rounds 3

Without the pink venv the harness says ``pink venv not found at ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

DEFAULT_PINK_PYTHON = Path("/work/venv-pink/bin/python")
PINK_SCRIPT = Path(__file__).resolve().parent / "bench_stack_pink.py"
ROBOT = "talos"
SOLES = ("left_sole_link", "right_sole_link")
HAND = "gripper_left_base_link"
OFFSET = np.array([0.10, 0.0, 0.0])  # the hand's move, world +x [m]
#: What :func:`clik_pin_stack_step_times` measures now (the lead changes it with the function's body).
OURS_LABEL = (f"clik_pin: ClikController on a TaskStack (both soles' pose held, {HAND} position, CoM held; "
              "one level, weights 1, as pink's one weighted QP), free base, joint limits saturated (SNS)")
#: Whether :func:`clik_pin_stack_step_times` runs the issue's four-task stack (the target applies then).
OURS_IS_STACK = True
TARGET_RATIO = 0.5


class Refused(Exception):
    """A bad argument, a missing pink venv or a failed pink round: the message says what and the fix."""


def line_targets(x0: np.ndarray, steps: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The hand's path: x0 + s(t)·OFFSET with the quintic scaling, samples 0..N and their rates (N+1, 3)."""
    from clik_pin.paths import time_scaling

    s, s_dot = time_scaling("quintic", steps, dt)
    return x0 + s[:, None] * OFFSET, s_dot[:, None] * OFFSET


def clik_pin_stack_step_times(
    q0: np.ndarray, steps: int, *, method: str = "ee", record: dict[str, Any] | None = None
) -> list[float]:
    """clik_pin's side: wall time of each of ``steps`` control cycles on talos from ``q0`` [µs].

    The issue's four tasks in one :class:`~clik_pin.tasks.TaskStack` (:data:`OURS_LABEL`): both
    soles' pose and the centre of mass held where ``q0`` puts them, the left gripper's position
    along the quintic 10 cm line along +x; ``free_base=True``, the model's joint limits saturated
    (clik_pin's default, as pink's ``ConfigurationLimit``); each cycle is one
    ``controller.step(q, x_d[k], dx_d[k], x_d[k+1], dx_d[k+1])`` call.

    Args:
        q0: Start posture, shape (nq,) = (39,).
        steps: Cycles N ≥ 1 (the hand's 10 cm take all of them).
        method: ``"ee"``, ``"it"``, ... (``ClikController``'s ``method``).
        record: When given, receives ``"q"``, the final configuration (for the accuracy figures).

    Returns:
        N per-step times [µs].
    """
    import clik_pin
    from clik_pin import defaults
    from clik_pin.robot import load_robot
    from clik_pin.tasks import CenterOfMassTask, PoseTask, PositionTask, StackedTask, TaskStack

    robot = load_robot(ROBOT)
    model = robot.model
    stack = TaskStack([StackedTask(PoseTask(model, SOLES[0]), "left_foot"),
                       StackedTask(PoseTask(model, SOLES[1]), "right_foot"),
                       StackedTask(PositionTask(model, HAND), "hand"),
                       StackedTask(CenterOfMassTask(model), "com")])
    controller = clik_pin.ClikController(robot, task=stack, free_base=True, method=method, dt=defaults.DT)
    start = stack.value(model.createData(), np.asarray(q0, dtype=float))
    hand = stack.member("hand")
    line, rate = line_targets(start[hand.values], steps, defaults.DT)
    x = np.tile(start, (steps + 1, 1))
    x[:, hand.values] = line
    dx = np.zeros((steps + 1, stack.dim))
    dx[:, hand.rows] = rate
    q = np.array(q0, dtype=float)
    times: list[float] = []
    clock = time.perf_counter_ns
    step = controller.step
    for k in range(steps):
        begin = clock()
        q = step(q, x[k], dx[k], x[k + 1], dx[k + 1])
        times.append((clock() - begin) / 1e3)
    if record is not None:
        record["q"] = q
    return times


def accuracy(q0: np.ndarray, q: np.ndarray) -> dict[str, Any]:
    """Hand error against the line's end, soles' and CoM's drift of ``q`` from ``q0``, by Pinocchio's FK."""
    from clik_pin.robot import load_robot

    model = load_robot(ROBOT).model
    data = model.createData()

    def placements(config: np.ndarray) -> tuple[dict[str, pin.SE3], np.ndarray]:
        pin.framesForwardKinematics(model, data, config)
        frames = {name: data.oMf[model.getFrameId(name)].copy() for name in (*SOLES, HAND)}
        return frames, np.array(pin.centerOfMass(model, data, config))

    start, com0 = placements(q0)
    final, com = placements(q)
    feet = {name: {"position_m": float(np.linalg.norm(final[name].translation - start[name].translation)),
                   "orientation_rad": float(np.linalg.norm(pin.log3(start[name].rotation.T @ final[name].rotation)))}
            for name in SOLES}
    return {
        "hand_error_m": float(np.linalg.norm(final[HAND].translation - (start[HAND].translation + OFFSET))),
        "feet_drift": feet,
        "feet_drift_max_m": max(entry["position_m"] for entry in feet.values()),
        "com_drift_m": float(np.linalg.norm(com - com0)),
    }


def summary(times_us: list[float]) -> dict[str, float]:
    """Median and quartiles of per-step times [µs]."""
    if len(times_us) == 1:
        return {"median_us": times_us[0], "q1_us": times_us[0], "q3_us": times_us[0]}
    q1, median, q3 = statistics.quantiles(times_us, n=4, method="inclusive")
    return {"median_us": median, "q1_us": q1, "q3_us": q3}


def pink_round(python: Path, q0_file: Path, steps: int, out: Path, args: argparse.Namespace) -> dict[str, Any]:
    """One pink round in a child process; its JSON report.

    Raises:
        Refused: When the child fails (its own message is passed on).
    """
    command = [str(python), str(PINK_SCRIPT), "--q0", str(q0_file), "--steps", str(steps), "--json", str(out),
               "--damping", repr(args.damping), "--primal-tol", repr(args.primal_tol), "--warmup", str(args.warmup)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as error:  # a folder, a file that is not a program
        raise Refused(f"cannot run --pink-python {python} ({error.strerror}): give the venv's bin/python") from None
    if done.returncode != 0 or not out.is_file():
        said = (done.stderr.strip() or done.stdout.strip() or "no output").splitlines()[-1]
        raise Refused(f"the pink round failed (exit {done.returncode}): {said}")
    report: dict[str, Any] = json.loads(out.read_text())
    out.unlink()
    return report


def format_table(result: dict[str, Any]) -> str:
    """The Markdown table of a result of :func:`measure` (per round, then all steps pooled)."""
    ours_label = result["ours"]["label"]
    lines = [
        f"talos (nv = 38), {result['steps']} steps per round, {len(result['rounds'])} rounds (pink, then ours), "
        f"DT = {result['dt_s']} s",
        "",
        "| round | pink median [µs] | ours median [µs] | ours/pink |",
        "|---|---|---|---|",
    ]
    for i, entry in enumerate(result["rounds"], 1):
        lines.append(f"| {i} | {entry['pink_median_us']:.1f} | {entry['ours_median_us']:.1f} | "
                     f"{entry['ours_median_us'] / entry['pink_median_us']:.3f} |")
    pink, ours = result["pink"], result["ours"]
    lines.append(f"| all steps (quartiles) | {pink['median_us']:.1f} ({pink['q1_us']:.1f}–{pink['q3_us']:.1f}) | "
                 f"{ours['median_us']:.1f} ({ours['q1_us']:.1f}–{ours['q3_us']:.1f}) | {result['ratio']:.3f} |")
    lines += [
        "",
        f"pink: {pink['description']}",
        f"ours: {ours_label}",
        "",
        "| side | hand error [m] | feet drift, max [m] | CoM drift [m] |",
        "|---|---|---|---|",
    ]
    for name, side in (("pink", pink), ("ours", ours)):
        lines.append(f"| {name} | {side['hand_error_m']:.2e} | {side['feet_drift_max_m']:.2e} | "
                     f"{side['com_drift_m']:.2e} |")
    if result["ours"]["is_stack"]:
        verdict = "met" if result["ratio"] <= TARGET_RATIO else "not met"
        lines += ["", f"target ours/pink ≤ {TARGET_RATIO}: {verdict} ({result['ratio']:.3f})"]
    else:
        lines += ["", f"target ours/pink ≤ {TARGET_RATIO}: not judged (ours is not the four-task stack)"]
    return "\n".join(lines)


def measure(args: argparse.Namespace) -> dict[str, Any]:
    """Run the rounds; everything the JSON file holds.

    Raises:
        Refused: Without the pink venv, or when a pink round fails.
    """
    python = Path(args.pink_python)
    if not python.exists():
        raise Refused(f"pink venv not found at {python}, see docstring (python scripts/bench_stack.py --help)")
    from clik_pin import defaults
    from clik_pin.robot import load_robot

    posture = defaults.start_posture(load_robot(ROBOT))
    q0 = np.array(posture.q)
    rounds: list[dict[str, Any]] = []
    pink_steps: list[float] = []
    ours_steps: list[float] = []
    pink_last: dict[str, Any] = {}
    record: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="bench_stack.") as folder:
        q0_file = Path(folder) / "q0.npy"
        np.save(q0_file, q0)
        clik_pin_stack_step_times(q0, min(args.steps, 20), method=args.method)  # warm-up (imports, first calls)
        for i in range(args.rounds):
            pink_last = pink_round(python, q0_file, args.steps, Path(folder) / f"pink{i}.json", args)
            if pink_last["q0"] != q0.tolist() or pink_last["robot"]["nv"] != 38:
                raise Refused(f"the pink round started from another posture or robot (nv = {pink_last['robot']['nv']})")
            pink_us = [t / 1e3 for t in pink_last["step_ns"]]
            ours_us = clik_pin_stack_step_times(q0, args.steps, method=args.method, record=record)
            rounds.append({"pink_median_us": statistics.median(pink_us), "ours_median_us": statistics.median(ours_us),
                           "pink_step_us": pink_us, "ours_step_us": ours_us})
            pink_steps += pink_us
            ours_steps += ours_us
            print(f"round {i + 1}/{args.rounds}: pink {rounds[-1]['pink_median_us']:.1f} µs, "
                  f"ours {rounds[-1]['ours_median_us']:.1f} µs", file=sys.stderr)
    pink_side = {
        **summary(pink_steps),
        "description": (f"pink {pink_last['versions']['pin-pink']} solve_ik, {', '.join(pink_last['tasks'])}, "
                        f"{pink_last['limits'][0]}, daqp {pink_last['versions']['daqp']} "
                        f"{pink_last['solver_options']}, damping {pink_last['damping']:g}"),
        **{key: pink_last[key] for key in ("hand_error_m", "feet_drift", "feet_drift_max_m", "com_drift_m",
                                           "limit_violation", "versions", "damping", "solver_options", "warmup")},
    }
    ours_side = {**summary(ours_steps), "label": f"{OURS_LABEL}, method {args.method}", "is_stack": OURS_IS_STACK,
                 "method": args.method, **accuracy(q0, record["q"])}
    return {
        "robot": ROBOT, "start": posture.describe(), "q0": q0.tolist(), "steps": args.steps, "dt_s": defaults.DT,
        "profile": "quintic", "offset_m": OFFSET.tolist(), "rounds": rounds, "pink": pink_side, "ours": ours_side,
        "ratio": ours_side["median_us"] / pink_side["median_us"], "target_ratio": TARGET_RATIO,
        "load_average": list(os.getloadavg()),
    }


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pink-python", type=Path, default=DEFAULT_PINK_PYTHON,
                        help=f"python of the pink venv (default {DEFAULT_PINK_PYTHON})")
    parser.add_argument("--rounds", type=int, default=5, help="rounds R (each: a pink round, then ours)")
    parser.add_argument("--steps", type=int, default=300, help="steps N per round")
    parser.add_argument("--method", default="ee", help="clik_pin's method for ours (default ee: one solve per step)")
    parser.add_argument("--damping", type=float, default=1e-12, help="pink's solve_ik damping (its default)")
    parser.add_argument("--primal-tol", type=float, default=1e-10,
                        help="daqp's primal_tol (bench_stack_pink.py: its 1e-6 lets talos' grippers past their limit)")
    parser.add_argument("--warmup", type=int, default=50, help="pink's untimed cycles per round")
    parser.add_argument("--json", type=Path, help="write every figure and step time here")
    args = parser.parse_args(argv)
    for name in ("rounds", "steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be at least 1, got {getattr(args, name)}")
    return args


def write_json(path: Path, report: dict[str, Any]) -> None:
    """Write ``report`` to ``path`` whole or not at all (a temporary file beside it, then renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # as open() would make it, not mkstemp's 0600
        with os.fdopen(handle, "w") as stream:
            json.dump(report, stream, indent=1)
            stream.write("\n")
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        result = measure(args)
    except Refused as error:
        print(f"bench_stack: {error}", file=sys.stderr)
        return 2
    print(format_table(result))
    if args.json is not None:
        write_json(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
