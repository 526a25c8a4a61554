"""Make docs/img/replay.png: the HTML replay of explicit Euler vs implicit trapezoid.

Runs the paper scenario with both methods at the same α, writes the comparison
replay to a temporary file and screenshots it in headless Chromium at ``--time``
seconds; or, with ``--replay FILE.html``, screenshots an existing replay (e.g. one that
``clik-pin paper`` wrote into ``results/paper/replays/``). Needs Debian's ``chromium``.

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


def main(argv: list[str] | None = None) -> int:
    """Write the replay screenshot; returns 0, or 1 when no browser is found."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/replay.png"))
    parser.add_argument("--alpha", type=float, default=10.0, help="gain α [1/s]")
    parser.add_argument("--time", type=float, default=1.5, help="replay time shown [s]")
    parser.add_argument("--size", default="800,600", help="window W,H [px]")
    parser.add_argument("--replay", type=Path, default=None, help="screenshot this replay HTML instead")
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
        else:
            results = [run_scenario("paper", method=m, alpha=args.alpha) for m in ("ee", "it")]
            html = write_replay_html(results, Path(tmp) / "replay.html")
        cmd = [browser, *FLAGS, f"--user-data-dir={tmp}/profile", f"--window-size={args.size}",
               "--virtual-time-budget=4000", f"--screenshot={args.out.resolve()}",
               f"{html.resolve().as_uri()}#t={args.time}"]
        subprocess.run(cmd, check=True, capture_output=True, timeout=180)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
