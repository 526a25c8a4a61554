"""pink's side of the task-stack benchmark (issue 22): talos, both soles + left hand + CoM, per-step wall times.

Run by the **pink venv**, not clik_pin's (pink pins its own pin and imports nothing of clik_pin);
``scripts/bench_stack.py`` runs it in rounds interleaved with clik_pin's side and writes the start
posture it reads::

    /work/venv-pink/bin/python scripts/bench_stack_pink.py --q0 q0.npy --steps 300 --json out.json

The problem, on example-robot-data's talos (``talos_reduced.urdf``, free flyer; nq = 39, nv = 38),
from θ[0] read from ``--q0`` (clik_pin's start posture of talos, SRDF ``half_sitting``, written by
the harness):

- ``FrameTask("left_sole_link")`` and ``FrameTask("right_sole_link")``, position and orientation
  cost 1, targets held where the soles start;
- ``FrameTask("gripper_left_base_link")``, position cost 1, orientation cost 0, its target moved
  10 cm along +x of the world over the steps on a straight line with the **quintic** time scaling
  s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = k/N (clik_pin's ``"quintic"``; rest to rest); the target of step k
  (k = 0..N−1) is the line's sample k+1, the orientation target the start's;
- ``ComTask``, cost 1, held where the centre of mass starts;
- ``ConfigurationLimit(model)`` only (the 32 limited joints; the free flyer has none), passed as
  ``limits=[...]`` so pink adds no velocity limit of its own;
- each step (one *cycle*, timed with ``time.perf_counter_ns``): ``hand.set_target(...)``,
  ``v = solve_ik(configuration, tasks, DT, solver="daqp", damping=..., limits=..., primal_tol=...)``,
  ``configuration.integrate_inplace(v, DT)``; DT = 0.01 s (``clik_pin.defaults.DT``); damping
  1e-12 (pink's default, ``--damping``);
- daqp's primal feasibility tolerance ``primal_tol`` 1e-10 (``--primal-tol``; 0 leaves daqp's
  own, 1e-6). talos' gripper joints start at their upper limit 0 in ``half_sitting`` and the CoM
  task pulls them up (the fingers have mass): with daqp's 1e-6, each step's Δq may pass the
  ``ConfigurationLimit`` bound by up to 1e-6, the joints creep past the limit, and pink's own
  ``check_limits`` (its safety break, 1e-6) stops the run at step 46 of 300 with
  ``NotWithinConfigurationLimits`` on ``gripper_right_joint``;
- ``--warmup`` cycles first on a separate ``Configuration`` (not timed, not counted), so the
  first timed cycle does not pay for imports and first calls.

The JSON written (atomically) holds the per-step times [ns], their median and quartiles [µs],
the final hand position error [m] (against the last target, and, for the record, the orientation
drift it was not asked to hold), each sole's drift (position [m], orientation [rad]), the CoM's
drift [m], the worst joint-limit violation [rad or m], and the versions of everything.

Setting up the pink venv (PyPI only; example-robot-data pinned to the version in clik_pin's venv,
5.0.0, so both sides load the same talos files; 6.0.0 ships no Python loader)::

    python3 -m venv /work/venv-pink
    /work/venv-pink/bin/pip install pin-pink==4.4.0 daqp qpsolvers example-robot-data numpy
    /work/venv-pink/bin/pip install example-robot-data==5.0.0 example-robot-data-loaders==5.0.0

which gave (``pip freeze | grep -i -E "pin|daqp|qpsolvers|example"``, plus numpy): daqp==0.11.0,
example-robot-data==5.0.0, example-robot-data-loaders==5.0.0, libpinocchio==4.1.0, pin==4.1.0,
pin-pink==4.4.0, qpsolvers==4.13.0, numpy==2.4.6 (Python 3.11.7).

Exit status: 0 when the run finished and its JSON is written; 1 when pink found no solution; 2 for a
bad argument or start posture, or a missing package (the message names it and the fix).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path
from typing import Any

#: clik_pin.defaults.DT's value [s] (this script runs without clik_pin).
DT = 0.01
ROBOT = "talos"
LEFT_SOLE = "left_sole_link"
RIGHT_SOLE = "right_sole_link"
HAND = "gripper_left_base_link"
#: The hand's total move, a world translation [m].
OFFSET = (0.10, 0.0, 0.0)
PROFILE = "quintic"
#: pink's ``solve_ik`` default damping (Tikhonov weight on every velocity, base included).
DAMPING = 1e-12
SOLVER = "daqp"
#: daqp's primal feasibility tolerance (its own default is 1e-6, see the docstring).
PRIMAL_TOL = 1e-10


class Refused(Exception):
    """A bad argument, start posture or environment: the message says what and how to fix it."""


def quintic(tau: float) -> float:
    """The rest-to-rest time scaling s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] (clik_pin's ``"quintic"``)."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def quartiles_us(step_ns: list[int]) -> dict[str, float]:
    """Median, first and third quartile and mean of per-step times, in µs."""
    us = [t / 1e3 for t in step_ns]
    if len(us) == 1:
        q1 = med = q3 = us[0]
    else:
        q1, med, q3 = statistics.quantiles(us, n=4, method="inclusive")
    return {"median_us": med, "q1_us": q1, "q3_us": q3, "mean_us": statistics.fmean(us),
            "min_us": min(us), "max_us": max(us)}


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("pin-pink", "pin", "daqp", "qpsolvers", "numpy", "example-robot-data", "example-robot-data-loaders"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _imports() -> tuple[Any, ...]:
    """numpy, pinocchio, pink and example-robot-data, or :class:`Refused` naming the missing one."""
    try:
        import numpy as np
        import pink
        import pinocchio as pin
        from example_robot_data import load
        from pink.limits import ConfigurationLimit
        from pink.tasks import ComTask, FrameTask
    except ImportError as error:
        raise Refused(
            f"{error.name or error} is not importable by {sys.executable}: run this script with the pink "
            "venv's python (set it up as this script's docstring says)"
        ) from None
    try:
        import daqp  # noqa: F401 - qpsolvers' "daqp" backend
    except ImportError:
        raise Refused(f"daqp is not installed in {sys.prefix}: pip install daqp") from None
    return np, pin, pink, load, ConfigurationLimit, ComTask, FrameTask


def _start(np: Any, model: Any, path: Path) -> Any:
    """θ[0] from ``path``: a finite float vector of length nq, joints inside their limits."""
    try:
        q0 = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise Refused(f"--q0 {path}: no such file (scripts/bench_stack.py writes it)") from None
    except (OSError, ValueError) as error:
        raise Refused(f"--q0 {path}: not a .npy array file ({error})") from None
    if q0.dtype.kind not in "fiu" or q0.shape != (model.nq,):
        raise Refused(f"--q0 {path}: expected {model.nq} numbers for talos (nq), got dtype {q0.dtype} shape {q0.shape}")
    q0 = q0.astype(float)
    if not np.all(np.isfinite(q0)):
        raise Refused(f"--q0 {path}: holds NaN or infinite values")
    return q0


def _limit_violation(np: Any, model: Any, q: Any) -> float:
    """The largest amount by which a limited joint of ``q`` is past its limits (0 inside) [rad or m]."""
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    limited = np.isfinite(lower) & np.isfinite(upper) & (upper > lower + 1e-10) & (upper < 1e20)
    limited[:7] = False  # the free flyer (translation bounds ±1 m are placeholders, unused by pink)
    past = np.maximum(lower - q, q - upper)[limited]
    return float(max(0.0, past.max())) if past.size else 0.0


def run(q0_path: Path, steps: int, damping: float, warmup: int, primal_tol: float = PRIMAL_TOL) -> dict[str, Any]:
    """Run the benchmark; everything the JSON file holds.

    Raises:
        Refused: For a bad argument, start posture or environment.
        RuntimeError: When pink stops at some cycle (no solution, or a joint past its limits; the cycle
            and the joint are named).
    """
    if steps < 1:
        raise Refused(f"--steps must be at least 1, got {steps}")
    if warmup < 0:
        raise Refused(f"--warmup must be 0 or more, got {warmup}")
    if not damping >= 0.0:
        raise Refused(f"--damping must be 0 or more, got {damping}")
    if not primal_tol >= 0.0:
        raise Refused(f"--primal-tol must be 0 (daqp's default) or more, got {primal_tol}")
    solver_options = {"primal_tol": primal_tol} if primal_tol > 0.0 else {}
    np, pin, pink, load, ConfigurationLimit, ComTask, FrameTask = _imports()
    from pink.exceptions import PinkError

    robot = load(ROBOT)
    model = robot.model
    names = {frame.name for frame in model.frames}
    missing = [name for name in (LEFT_SOLE, RIGHT_SOLE, HAND) if name not in names]
    if missing:
        raise Refused(f"talos has no frame {missing}; its sole/gripper frames: "
                      f"{sorted(n for n in names if 'sole' in n or ('gripper' in n and 'base' in n))}")
    q0 = _start(np, model, q0_path)
    limits = [ConfigurationLimit(model)]
    if _limit_violation(np, model, q0) > 1e-6:
        raise Refused(f"--q0 {q0_path}: a joint is outside its limits by {_limit_violation(np, model, q0):.3g}")
    offset = np.array(OFFSET)

    def problem(q: Any) -> tuple[Any, list[Any], Any, Any]:
        configuration = pink.Configuration(model, robot.data, q)
        feet = [FrameTask(name, position_cost=1.0, orientation_cost=1.0) for name in (LEFT_SOLE, RIGHT_SOLE)]
        hand = FrameTask(HAND, position_cost=1.0, orientation_cost=0.0)
        com = ComTask(cost=1.0)
        for task in (*feet, hand):
            task.set_target_from_configuration(configuration)
        com.set_target_from_configuration(configuration)
        return configuration, [*feet, hand, com], hand, configuration.get_transform_frame_to_world(HAND).copy()

    def cycle(configuration: Any, tasks: list[Any], hand: Any, target: Any) -> None:
        hand.set_target(target)
        v = pink.solve_ik(configuration, tasks, DT, solver=SOLVER, damping=damping, limits=limits,
                           **solver_options)
        configuration.integrate_inplace(v, DT)

    def stopped(error: Exception, k: int, of: int, what: str) -> RuntimeError:
        """pink's error at cycle ``k`` in words: the joint's name, and the way out for a limit."""
        index = getattr(error, "joint", None)
        named = next((f" (q index {index} is {model.names[j.id]})" for j in model.joints[1:]
                      if isinstance(index, int) and j.idx_q <= index < j.idx_q + j.nq), "")
        hint = "; a tighter --primal-tol keeps daqp inside ConfigurationLimit" if named else ""
        return RuntimeError(f"pink stopped at {what} {k} of {of}: {type(error).__name__}: {error}{named}{hint}")

    configuration, tasks, hand, start = problem(q0)
    for k in range(warmup):
        try:
            cycle(configuration, tasks, hand, start)
        except PinkError as error:
            raise stopped(error, k, warmup, "warm-up cycle") from None

    configuration, tasks, hand, start = problem(q0)
    soles0 = {name: configuration.get_transform_frame_to_world(name).copy() for name in (LEFT_SOLE, RIGHT_SOLE)}
    com0 = np.array(pin.centerOfMass(model, configuration.data, configuration.q))
    targets = [pin.SE3(start.rotation, start.translation + quintic((k + 1) / steps) * offset) for k in range(steps)]
    step_ns: list[int] = []
    clock = time.perf_counter_ns
    for k in range(steps):
        begin = clock()
        try:
            cycle(configuration, tasks, hand, targets[k])
        except PinkError as error:  # NoSolutionFound, NotWithinConfigurationLimits
            raise stopped(error, k, steps, "step") from None
        step_ns.append(clock() - begin)

    q = configuration.q
    if not np.all(np.isfinite(q)):
        raise RuntimeError("pink's configuration holds NaN after the run")
    final = configuration.get_transform_frame_to_world(HAND)
    drift = {}
    for name, placement in soles0.items():
        now = configuration.get_transform_frame_to_world(name)
        drift[name] = {
            "position_m": float(np.linalg.norm(now.translation - placement.translation)),
            "orientation_rad": float(np.linalg.norm(pin.log3(placement.rotation.T @ now.rotation))),
        }
    com = np.array(pin.centerOfMass(model, configuration.data, q))
    return {
        "side": "pink",
        "robot": {"name": ROBOT, "urdf": str(robot.urdf) if hasattr(robot, "urdf") else None,
                  "nq": model.nq, "nv": model.nv},
        "frames": {"soles": [LEFT_SOLE, RIGHT_SOLE], "hand": HAND},
        "tasks": ["FrameTask(left_sole_link, 1, 1)", "FrameTask(right_sole_link, 1, 1)",
                  f"FrameTask({HAND}, 1, 0)", "ComTask(1)"],
        "limits": [f"ConfigurationLimit ({len(limits[0].indices)} of {model.nv} velocities)"],
        "solver": SOLVER,
        "damping": damping,
        "solver_options": solver_options,
        "dt_s": DT,
        "steps": steps,
        "warmup": warmup,
        "profile": PROFILE,
        "offset_m": list(OFFSET),
        "q0": [float(value) for value in q0],
        "step_ns": step_ns,
        **quartiles_us(step_ns),
        "hand_error_m": float(np.linalg.norm(final.translation - targets[-1].translation)),
        "hand_moved_m": float(np.linalg.norm(final.translation - start.translation)),
        "hand_orientation_drift_rad": float(np.linalg.norm(pin.log3(start.rotation.T @ final.rotation))),
        "feet_drift": drift,
        "feet_drift_max_m": max(entry["position_m"] for entry in drift.values()),
        "com_drift_m": float(np.linalg.norm(com - com0)),
        "limit_violation": _limit_violation(np, model, q),
        "versions": _versions(),
    }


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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--q0", type=Path, required=True, help="start posture, a .npy of talos' nq = 39 values")
    parser.add_argument("--steps", type=int, default=300, help="timed steps N (the hand's 10 cm take all of them)")
    parser.add_argument("--json", type=Path, required=True, help="where to write the figures")
    parser.add_argument("--damping", type=float, default=DAMPING, help=f"solve_ik's damping (default {DAMPING:g})")
    parser.add_argument("--primal-tol", type=float, default=PRIMAL_TOL,
                        help=f"daqp's primal_tol (default {PRIMAL_TOL:g}; 0: daqp's own 1e-6, see above)")
    parser.add_argument("--warmup", type=int, default=50, help="untimed cycles first, on a separate configuration")
    args = parser.parse_args(argv)
    try:
        report = run(args.q0, args.steps, args.damping, args.warmup, args.primal_tol)
    except Refused as error:
        print(f"bench_stack_pink: {error}", file=sys.stderr)
        return 2
    except RuntimeError as error:
        print(f"bench_stack_pink: {error}", file=sys.stderr)
        return 1
    write_json(args.json, report)
    print(f"pink {report['versions']['pin-pink']}: median {report['median_us']:.1f} µs per step "
          f"(quartiles {report['q1_us']:.1f}, {report['q3_us']:.1f}) over {args.steps} steps; "
          f"hand error {report['hand_error_m']:.2e} m, feet drift {report['feet_drift_max_m']:.2e} m, "
          f"CoM drift {report['com_drift_m']:.2e} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
