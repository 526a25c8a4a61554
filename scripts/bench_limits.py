"""Measure joint limits as constraints of the step (SNS saturation) against clamping and pink.

Cases (each a pose or position path along which a joint starts at, or reaches, its limit):

- ``panda-q7``: Panda, ``panda_hand`` pose task, q7 starting at 2.8 rad (limit 2.8973), the hand
  turned −60° about the world z axis over 3 s (300 steps of 10 ms); the other six joints can
  keep the pose with q7 held at its limit.
- ``ur5-elbow``: UR5, ``tool0`` position task, the elbow's upper limit set 0.05 rad above its
  start (a cell's installation limit), the tool moved 0.1 m down over 3 s.
- ``ur5-infeasible``: UR5, ``tool0`` pose task, the shoulder-pan upper limit at its start, the
  tool moved 0.1 m along +y: the six-joint arm has no joint to spare, the path cannot be
  followed inside the limits, so the saturation scales the task (status ``limited``).

Each case runs clik_pin with the limits saturated (the default), clamped after the step, and
off, all with the implicit trapezoid, α = 5, the fixed point to 1e-10; and pink's differential
IK (``FrameTask`` + ``ConfigurationLimit``, QP by daqp, target x_d[k+1] each cycle) when pink
is installed. Reported per run: final error (linear [m], angular [rad]), max ‖e‖ over the run,
the largest position-limit violation over every step (against the model's limits), the status,
and the wall time per step: the whole ``clik_pin.run`` call (building, the loop, the verdict)
divided by N, median of 3 calls, on the compiled core and on the Python path side by side for
the saturation (one run of the script compares them on one machine at one load).

Usage::

    PYTHONPATH=. python scripts/bench_limits.py --out out/bench_limits      # ~20 s
    PYTHONPATH=. python scripts/bench_limits.py --quick --out /tmp/bl       # 200 steps, a few seconds

With 100 steps (1 s) the Panda's −60° turn needs more than its speed limits: the saturation then
scales it (``limited``), while pink, given only ``ConfigurationLimit``, turns faster.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

import clik_pin
from clik_pin import defaults
from clik_pin.exceptions import ClikWarning
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task

DT, ALPHA, ITERATIONS = defaults.DT, defaults.ALPHA, defaults.ITERATIONS  # clik_pin's own defaults


def panda_q7():
    model = clik_pin.load_robot("panda").model
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 2.8, 0.0, 0.0])
    return model, "panda_hand", "pose", q0, [0.0, 0.0, 0.0], [0.0, 0.0, -60.0]


def ur5_elbow():
    model = pin.Model(clik_pin.load_robot("ur5").model)
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    model.upperPositionLimit[2] = q0[2] + 0.05
    return model, "tool0", "position", q0, [0.0, 0.0, -0.1], [0.0, 0.0, 0.0]


def ur5_infeasible():
    model = pin.Model(clik_pin.load_robot("ur5").model)
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    model.upperPositionLimit[0] = q0[0]
    return model, "tool0", "pose", q0, [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]


CASES: dict[str, Callable] = {"panda-q7": panda_q7, "ur5-elbow": ur5_elbow, "ur5-infeasible": ur5_infeasible}


def violation(model: pin.Model, q: np.ndarray) -> float:
    """Largest excursion of any row of q outside the model's position limits [rad]."""
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    bounded = (np.abs(lower) < 1e10) & (np.abs(upper) < 1e10)
    excess = np.maximum(lower[bounded] - q[:, bounded], q[:, bounded] - upper[bounded])
    return float(max(np.max(excess), 0.0))


def split_error(error: np.ndarray, kind: str) -> tuple[float, float]:
    if kind == "pose":
        return float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
    return float(np.linalg.norm(error)), 0.0


def run_clik(model, frame, kind, q0, path, limits: str, repeats: int = 3) -> dict:
    """One clik_pin run, timed as users call it: the whole ``clik_pin.run``, median of ``repeats``."""
    times = []
    for _ in range(repeats):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ClikWarning)
            start = time.perf_counter()
            result = clik_pin.run(
                model, frame, path, q0, task=kind, method="it", alpha=ALPHA, iterations=ITERATIONS,
                limits=limits,
            )
            times.append((time.perf_counter() - start) / path.n_steps)
    linear, angular = split_error(result.error[-1], kind)
    return {
        "final_linear": linear, "final_angular": angular, "max_error": result.max_error_norm,
        "max_violation": violation(model, result.q), "status": result.status,
        "min_task_scale": float(np.min(result.task_scale)) if result.task_scale.size else 1.0,
        "step_s": statistics.median(times),
    }


def run_pink(model, frame, kind, q0, path) -> dict | None:
    try:
        import pink
        from pink.limits import ConfigurationLimit
        from pink.tasks import FrameTask
    except ImportError:
        return None
    task = make_task(kind, model, frame)
    data = model.createData()
    configuration = pink.Configuration(model, data, q0.copy())
    frame_task = FrameTask(frame, position_cost=1.0, orientation_cost=1.0 if kind == "pose" else 0.0)
    limit = ConfigurationLimit(model)
    qs, times = [q0.copy()], []
    placement = configuration.get_transform_frame_to_world(frame)
    for k in range(path.n_steps):
        if kind == "pose":
            target = pin.XYZQUATToSE3(path.x_d[k + 1])
        else:
            target = pin.SE3(placement.rotation, path.x_d[k + 1])
        frame_task.set_target(target)
        start = time.perf_counter()
        velocity = pink.solve_ik(configuration, [frame_task], DT, solver="daqp", limits=[limit], safety_break=False)
        configuration.integrate_inplace(velocity, DT)
        times.append(time.perf_counter() - start)
        qs.append(configuration.q.copy())
    q = np.array(qs)
    errors = np.array([task.error(path.x_d[k], task.value(data, q[k])) for k in range(path.n_steps + 1)])
    linear, angular = split_error(errors[-1], kind)
    return {
        "final_linear": linear, "final_angular": angular,
        "max_error": float(np.max(np.linalg.norm(errors, axis=1))),
        "max_violation": violation(model, q), "status": "-", "min_task_scale": None,
        # pink's median is per cycle of solve_ik + integrate only (its loop is ours, above)
        "step_s": statistics.median(times),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for bench_limits.json and .md")
    parser.add_argument("--quick", action="store_true", help="200 steps instead of 300")
    args = parser.parse_args(argv)
    steps = 200 if args.quick else 300
    rows = []
    for name, build in CASES.items():
        model, frame, kind, q0, offset, rotate = build()
        task = make_task(kind, model, frame)
        x0 = task.value(model.createData(), q0)
        path = geodesic(x0, offset_target(kind, x0, offset, rotate), steps, DT, ops=task)
        for label, limits in (("clik_pin saturate", "saturate"), ("clik_pin clamp", "clamp"), ("clik_pin off", "off")):
            rows.append({"case": name, "solver": label, **run_clik(model, frame, kind, q0, path, limits)})
        pink_row = run_pink(model, frame, kind, q0, path)
        if pink_row is not None:
            rows.append({"case": name, "solver": "pink ConfigurationLimit", **pink_row})
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_limits.json").write_text(json.dumps({"steps": steps, "dt": DT, "rows": rows}, indent=2))
    lines = [
        "| case | solver | final ‖e_lin‖ [m] | final ‖e_ang‖ [rad] | max ‖e‖ | max limit violation [rad] | "
        "status | min task scale | median step [ms] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        scale = "-" if row["min_task_scale"] is None else f"{row['min_task_scale']:.3g}"
        lines.append(
            f"| {row['case']} | {row['solver']} | {row['final_linear']:.2e} | {row['final_angular']:.2e} | "
            f"{row['max_error']:.2e} | {row['max_violation']:.2e} | {row['status']} | {scale} | "
            f"{1e3 * row['step_s']:.2f} |"
        )
    table = "\n".join(lines)
    (args.out / "bench_limits.md").write_text(f"{steps} steps of {DT} s, α = {ALPHA}, it, {ITERATIONS}\n\n{table}\n")
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
