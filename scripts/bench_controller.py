"""Benchmark: ``ClikController.step`` per control cycle with Pinocchio's types and with arrays, and placo.

One cycle of a pose task on panda's hand, limits on (position and the URDF's speed limits), the
target 3 cm and 10° from the start, as a user's control loop calls it: ``q = controller.step(q,
x_d, dx_d, x_d_next, dx_d_next)`` with the target as a float64 7-vector, a ``pin.SE3`` or a 4×4
matrix and the velocity as an array or a ``pin.Motion``, for explicit Euler and the implicit
trapezoid.

placo (a C++ QP IK on Pinocchio, ``KinematicsSolver`` with one frame task, joint and velocity
limits on, one ``solve`` + ``update_kinematics`` per cycle) pins another pin, so it runs in its
own venv (``--placo-python``), as a child process that times blocks of cycles when told to:
the blocks of both are interleaved, so a load change on the shared machine hits both alike. Both
processes run on one CPU (``--cpu``, the child inherits the affinity): the two CPUs of these
machines differ in speed from minute to minute, and unpinned the ratio to placo read anywhere
from 0.48 to 0.83 depending on which CPU each process landed on (0.82-0.83 pinned, either CPU).
Figures are medians over the blocks [µs per cycle].

    python scripts/bench_controller.py --out results/bench/controller.json \
        --placo-python /path/to/placo-venv/bin/python
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

import clik_pin
from clik_pin.robot import load_robot

FRAME = "panda_hand"
Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # panda's "ready" arm posture [rad]
OFFSET = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.deg2rad(10.0)), np.array([0.03, 0.0, -0.02]))
DT = 0.01  # [s]

PLACO_CHILD = r'''
import sys, time, numpy as np, placo
robot = placo.RobotWrapper(%(urdf)r, placo.Flags.ignore_collisions)
q0 = np.array(%(q0)s)
for i, name in enumerate(["panda_joint%%d" %% j for j in range(1, 8)]):
    robot.set_joint(name, q0[i])
robot.update_kinematics()
solver = placo.KinematicsSolver(robot)
solver.mask_fbase(True)
solver.enable_joint_limits(True)
solver.enable_velocity_limits(True)
solver.dt = %(dt)r
start = robot.get_T_world_frame("%(frame)s")
offset = np.array(%(offset)s)
target = start @ offset
task = solver.add_frame_task("%(frame)s", target)
task.configure("hand", "soft", 1.0, 1.0)
def cycle():
    task.T_world_frame = target
    solver.solve(True)
    robot.update_kinematics()
for _ in range(200):
    cycle()
print("ready", flush=True)
for line in sys.stdin:
    n = int(line)
    for j, name in enumerate(["panda_joint%%d" %% k for k in range(1, 8)]):
        robot.set_joint(name, q0[j])
    robot.update_kinematics()
    begin = time.perf_counter()
    for _ in range(n):
        cycle()
    print((time.perf_counter() - begin) / n * 1e6, flush=True)
'''


def placo_child(python: str) -> subprocess.Popen[str]:
    """A placo process that times ``n`` cycles for each ``n`` written to it (the same panda URDF as ours)."""
    urdf = load_robot("panda").urdf_path
    script = PLACO_CHILD % {"q0": Q0.tolist(), "dt": DT, "frame": FRAME, "offset": OFFSET.homogeneous.tolist(),
                            "urdf": str(urdf)}
    # the URDF's package:// meshes resolve under example-robot-data's share folder
    share = Path(str(urdf)).resolve().parents[4]
    env = {**os.environ, "ROS_PACKAGE_PATH": str(share)}
    child = subprocess.Popen([python, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    assert child.stdout is not None
    if child.stdout.readline().strip() != "ready":
        raise RuntimeError("the placo child did not start (is placo installed in --placo-python?)")
    return child


def our_cycles(method: str) -> dict[str, Callable[[int], float]]:
    """For each input form, a function timing n control cycles [µs per cycle]."""
    robot = load_robot("panda")
    controller = clik_pin.ClikController(robot, FRAME, task="pose", method=method, alpha=5.0, dt=DT,
                                         velocity_limits="model", velocity_frame=pin.LOCAL)
    q0 = np.r_[Q0, np.zeros(robot.model.nq - Q0.size)]
    target = pin.XYZQUATToSE3(controller.value(q0)) * OFFSET
    x_d = pin.SE3ToXYZQUAT(target)
    dx_d = np.zeros(6)
    motion = pin.Motion.Zero()
    homogeneous = target.homogeneous
    forms: dict[str, tuple[object, object]] = {
        "arrays": (x_d, dx_d),
        "se3_motion": (target, motion),
        "matrix_array": (homogeneous, dx_d),
    }

    def timer(x: object, v: object) -> Callable[[int], float]:
        def run(n: int) -> float:
            q = q0
            begin = time.perf_counter()
            for _ in range(n):
                q = controller.step(q, x, v, x, v)
            return (time.perf_counter() - begin) / n * 1e6
        return run

    return {name: timer(x, v) for name, (x, v) in forms.items()}


def pin_to_cpu(cpu: int | None) -> int | None:
    """Run on one CPU (and the placo child with us): ``cpu``, or the first allowed; ``None`` if not pinned."""
    if cpu == -1 or not hasattr(os, "sched_setaffinity"):
        return None
    chosen = min(os.sched_getaffinity(0)) if cpu is None else cpu
    os.sched_setaffinity(0, {chosen})
    return chosen


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="JSON file of the figures")
    parser.add_argument("--placo-python", help="python of a venv with placo (pip install placo)")
    parser.add_argument("--cycles", type=int, default=500, help="cycles per block")
    parser.add_argument("--blocks", type=int, default=15, help="interleaved blocks (the median is over them)")
    parser.add_argument("--cpu", type=int, default=None,
                        help="the CPU both processes run on (default: the first this process may use; -1: not pinned)")
    args = parser.parse_args(argv)
    cpu = pin_to_cpu(args.cpu)

    child = placo_child(args.placo_python) if args.placo_python else None
    timers = {f"{method}_{form}": fn for method in ("ee", "it") for form, fn in our_cycles(method).items()}
    for fn in timers.values():
        fn(200)  # warm-up
    samples: dict[str, list[float]] = {name: [] for name in timers}
    if child is not None:
        samples["placo"] = []
    for _ in range(args.blocks):
        for name, fn in timers.items():
            samples[name].append(fn(args.cycles))
        if child is not None:
            assert child.stdin is not None and child.stdout is not None
            child.stdin.write(f"{args.cycles}\n")
            child.stdin.flush()
            samples["placo"].append(float(child.stdout.readline()))
    if child is not None:
        assert child.stdin is not None
        child.stdin.close()
        child.wait(timeout=30)
    us = {name: statistics.median(values) for name, values in samples.items()}
    ratios = {
        "ee_se3_motion/ee_arrays": us["ee_se3_motion"] / us["ee_arrays"],
        "it_se3_motion/it_arrays": us["it_se3_motion"] / us["it_arrays"],
        "ee_matrix_array/ee_arrays": us["ee_matrix_array"] / us["ee_arrays"],
    }
    if "placo" in us:
        ratios["ee_se3_motion/placo"] = us["ee_se3_motion"] / us["placo"]
        ratios["ee_arrays/placo"] = us["ee_arrays"] / us["placo"]
    report = {"us_per_cycle": us, "ratios": ratios, "cycles": args.cycles, "blocks": args.blocks, "cpu": cpu}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    for name, value in us.items():
        print(f"{name:>20}: {value:8.2f} µs")
    for name, value in ratios.items():
        print(f"{name:>28}: {value:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
