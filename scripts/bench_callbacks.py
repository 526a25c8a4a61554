"""What the core's calls into Python cost: a user task, a Task subclass, a user inverse and objective.

Times ``clik_pin.run`` (the public API) on panda, explicit Euler, 400 steps, no limits, with the
built-in position task and with the same task or inverse written in Python, which the core
calls back (clik_pin/bound.py). Reports µs per step, medians of ``--repeats``, and each case's
extra cost over the built-in run.

``--against NAME=PYTHON`` runs the same cases under other interpreters (e.g. another checkout's
venv), interleaved round by round with this one, so that the figures are side by side.

    python scripts/bench_callbacks.py --repeats 15 --against before=/tmp/old/.venv/bin/python
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

STEPS = 400


def cases() -> dict[str, dict[str, object]]:
    """The runs' keyword arguments, built on panda."""
    import numpy as np
    import pinocchio as pin

    import clik_pin
    from clik_pin.inverse import GeneralizedInverse, NullSpaceObjective, TaskPriority
    from clik_pin.paths import straight_line
    from clik_pin.tasks import PositionTask, Task, UserTask

    panda = clik_pin.load_robot("panda")
    model = panda.model
    frame = model.getFrameId("panda_hand")
    data = model.createData()

    def position(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[frame].translation.copy()

    def jacobian(q):
        return pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]

    class SubclassPosition(Task):
        kind, dim, value_size = "my-position", 3, 3

        def kinematics(self, data, q):
            pin.computeJointJacobians(self.model, data, q)
            placement = pin.updateFramePlacement(self.model, data, self.frame_id)
            return placement.translation.copy(), pin.getFrameJacobian(
                self.model, data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]

    class PlainInverse(GeneralizedInverse):
        name = "plain"

        def apply(self, jacobian, task_vector):
            return jacobian.T @ np.linalg.solve(jacobian @ jacobian.T, task_vector)

    class Still(NullSpaceObjective):
        name = "still"

        def velocity(self, q):
            return np.zeros(model.nv)

    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0])
    builtin = PositionTask(model, "panda_hand")
    start = builtin.value(model.createData(), q0)
    path = straight_line(start, [0.05, 0.0, -0.05], STEPS, 0.01)
    common = {"robot": panda, "frame": None, "path": path, "q0": q0, "method": "ee", "alpha": 10.0,
              "limits": False, "warn": False}
    return {
        "built-in task": {**common, "task": builtin},
        "UserTask (two callables)": {**common, "task": UserTask(model, position, jacobian, dim=3)},
        "Task subclass": {**common, "task": SubclassPosition(model, "panda_hand")},
        "user inverse": {**common, "task": builtin, "inverse": PlainInverse()},
        "user objective": {**common, "task": builtin, "inverse": TaskPriority(Still())},
    }


def one_round(repeats: int) -> dict[str, list[float]]:
    """µs per step of each case, ``repeats`` runs each, the cases interleaved."""
    import clik_pin

    runs = cases()
    times: dict[str, list[float]] = {name: [] for name in runs}
    for name, kwargs in runs.items():  # warm-up: first calls build caches
        clik_pin.run(**kwargs)
    for _ in range(repeats):
        for name, kwargs in runs.items():
            start = time.perf_counter()
            clik_pin.run(**kwargs)
            times[name].append((time.perf_counter() - start) / STEPS * 1e6)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=15, help="runs per case per round")
    parser.add_argument("--rounds", type=int, default=3, help="rounds, each interpreter once per round")
    parser.add_argument("--against", action="append", default=[], metavar="NAME=PYTHON",
                        help="another interpreter to time side by side")
    parser.add_argument("--one-round", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", help="write the medians as JSON here")
    args = parser.parse_args()
    if args.one_round:
        print(json.dumps(one_round(args.repeats)))
        return
    pythons = {"this": sys.executable, **dict(item.split("=", 1) for item in args.against)}
    samples: dict[str, dict[str, list[float]]] = {name: {} for name in pythons}
    for round_index in range(args.rounds):
        order = list(pythons)[round_index % len(pythons):] + list(pythons)[:round_index % len(pythons)]
        for name in order:
            out = subprocess.run([pythons[name], __file__, "--one-round", "--repeats", str(args.repeats)],
                                 check=True, capture_output=True, text=True).stdout
            for case, values in json.loads(out).items():
                samples[name].setdefault(case, []).extend(values)
    medians = {name: {case: statistics.median(values) for case, values in by_case.items()}
               for name, by_case in samples.items()}
    print(f"µs per step, panda, EE, {STEPS} steps, medians of {args.rounds} × {args.repeats} runs")
    header = "".join(f"{name:>22}" for name in pythons)
    print(f"{'case':28}{header}")
    for case in medians["this"]:
        row = "".join(
            f"{medians[name][case]:10.2f} (+{medians[name][case] - medians[name]['built-in task']:6.2f})"
            for name in pythons
        )
        print(f"{case:28}{row}")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump({"steps": STEPS, "unit": "us per step", "medians": medians}, handle, indent=2)
            handle.write("\n")


if __name__ == "__main__":
    main()
