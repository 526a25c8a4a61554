"""Make docs/img/replay.png: the HTML replay of explicit Euler vs implicit trapezoid.

Runs the paper scenario with both methods at the same α, writes the comparison
replay to a temporary file and screenshots it in headless Chromium (from disk, network
blocked) at ``--time`` seconds; or, with ``--replay FILE.html``, screenshots an existing
replay (e.g. one that ``clik-pin replay ... --html`` or ``clik-pin paper`` wrote into
``results/paper/replays/``). Needs Debian's ``chromium``.

With ``--panda`` it shows three methods (explicit Euler, implicit trapezoid, implicit Euler
with Newton) on the Panda along a 0.15 m circle, side by side (docs/img/replay_panda_side.png).

Usage: ``python scripts/screenshot_replay.py [--out docs/img/replay.png] [--alpha 10]``
or ``python scripts/screenshot_replay.py --replay results/paper/replays/ie_alpha12_fixed_point_vs_newton.html
--out docs/img/replay_ie_newton.png --time 2``
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
         "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--host-resolver-rules=MAP * ~NOTFOUND")
ATTEMPTS = 3  # headless Chromium has been seen to hang at the end of its virtual time budget
TIMEOUT = 90  # [s] per attempt


def panda_runs(alpha: float) -> list:
    """Explicit Euler, implicit trapezoid and implicit Euler (Newton) on the Panda along a circle."""
    import numpy as np

    import clik_pin
    from clik_pin.arms import home_configuration

    robot = clik_pin.load_robot("panda")
    q0 = home_configuration(robot.model, "panda")
    task = clik_pin.PositionTask(robot.model, "panda_hand")
    x0 = np.asarray(task.value(robot.model.createData(), q0))
    path = clik_pin.circle(x0 - [0.15, 0.0, 0.0], 0.15, 400, 0.01)
    return [clik_pin.run(robot, "panda_hand", path, q0, method=m, alpha=alpha, solver=s)
            for m, s in (("ee", "fixed-point"), ("it", "fixed-point"), ("ie", "newton"))]


def main(argv: list[str] | None = None) -> int:
    """Write the replay screenshot; returns 0, or 1 when no browser is found."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/replay.png"))
    parser.add_argument("--alpha", type=float, default=10.0, help="gain α [1/s]")
    parser.add_argument("--time", type=float, default=1.5, help="replay time shown [s]")
    parser.add_argument("--size", default="1000,700", help="window W,H [px]")
    parser.add_argument("--replay", type=Path, default=None, help="screenshot this replay HTML instead")
    parser.add_argument("--panda", action="store_true", help="three methods on the Panda, side by side")
    args = parser.parse_args(argv)

    from clik_pin.paper import run_scenario
    from clik_pin.viewer import write_replay_html

    browser = next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)
    if browser is None:
        print("screenshot_replay: no chromium found (apt-get install chromium)", file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        if args.replay is not None:
            html = args.replay
        elif args.panda:
            html = write_replay_html(panda_runs(args.alpha), Path(tmp) / "replay.html", layout="side-by-side")
        else:
            results = [run_scenario("paper", method=m, alpha=args.alpha) for m in ("ee", "it")]
            html = write_replay_html(results, Path(tmp) / "replay.html")
        for attempt in range(ATTEMPTS):
            cmd = [browser, *FLAGS, f"--user-data-dir={tmp}/profile{attempt}", f"--window-size={args.size}",
                   "--virtual-time-budget=4000", f"--screenshot={args.out.resolve()}",
                   f"{html.resolve().as_uri()}#t={args.time}"]
            try:
                subprocess.run(cmd, check=True, capture_output=True, timeout=TIMEOUT)
                break
            except subprocess.TimeoutExpired:
                if attempt == ATTEMPTS - 1:
                    print(f"screenshot_replay: chromium did not finish in {ATTEMPTS} attempts", file=sys.stderr)
                    return 1
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
