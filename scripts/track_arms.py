"""Track a 10 cm, 30° pose path over 3 s on each tested arm with every integrator (issue 5).

Prints the final and the largest pose error per robot and method, e.g.::

    PYTHONPATH=. python scripts/track_arms.py --alpha 5
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

import clik_pin
from clik_pin.arms import ARMS, home_configuration
from clik_pin.integrators import METHOD_NAMES
from clik_pin.paths import geodesic, offset_target
from clik_pin.tasks import make_task


def main(argv: Sequence[str] | None = None) -> int:
    """Run and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["panda", "ur5", "kinova", "xarm7"])
    parser.add_argument("--alpha", type=float, default=5.0)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--iterations", default="paper")
    args = parser.parse_args(argv)
    print(f"{'robot':8s} {'method':6s} {'final |e_pos| [m]':>18s} {'final |e_rot| [rad]':>20s} {'max ‖e‖':>10s}  NaN")
    for name in args.robots:
        robot = clik_pin.load_robot(name)
        frame = ARMS[name].frame
        task = make_task("pose", robot.model, frame)
        q0 = home_configuration(robot.model, name)
        x0 = task.value(robot.model.createData(), q0)
        path = geodesic(x0, offset_target("pose", x0, [0.1, 0, 0], [0, 0, 30]), args.steps, args.dt, ops=task)
        for method in METHOD_NAMES:
            result = clik_pin.run(robot, frame, path, q0, method=method, theta=0.65 if method == "theta" else None,
                                  alpha=args.alpha, task=task, iterations=args.iterations)
            final = result.error[-1]
            print(f"{name:8s} {method:6s} {np.linalg.norm(final[:3]):18.2e} {np.linalg.norm(final[3:]):20.2e} "
                  f"{result.max_error_norm:10.2e}  {bool(np.isnan(result.q).any())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
