"""The figure of docs/stacks.md: each example task file's per-task error along its run (issue 22).

Runs ``clik-pin run --tasks examples/tasks/NAME.toml`` for talos, baxter and tiago_pro (the
defaults: implicit trapezoid, α = 5, limits saturated), reloads the saved results and plots, per
example, the norm of each task's error over time on a log scale, linear parts [m] solid and
angular parts [rad] dashed, one colour per task::

    python scripts/stack_figures.py --out docs/img/stacks_examples.png
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "tasks"
NAMES = ("talos", "baxter", "tiago_pro")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the examples and write the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import clik_pin
    from clik_pin.cli import main as cli

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/stacks_examples.png"))
    args = parser.parse_args(argv)
    figure, axes = plt.subplots(1, len(NAMES), figsize=(5 * len(NAMES), 3.6), constrained_layout=True)
    with tempfile.TemporaryDirectory() as folder:
        for axis, name in zip(axes, NAMES):
            saved = Path(folder) / f"{name}.npz"
            code = cli(["run", "--tasks", str(EXAMPLES / f"{name}.toml"), "--out", str(saved), "-q"])
            result = clik_pin.load_result(saved)
            print(f"{name}: exit {code}, status {result.status}")
            for index, entry in enumerate(result.params["stack"]):
                start, stop = entry["rows"]
                units = np.array(entry["axis_units"])
                block = np.asarray(result.error)[:, start:stop]
                for unit, style in (("m", "-"), ("rad", "--")):
                    if np.any(units == unit):
                        norm = np.linalg.norm(block[:, units == unit], axis=1)
                        axis.semilogy(result.t, np.maximum(norm, 1e-16), style, color=f"C{index}",
                                      label=f"{entry['name']} [{unit}] (level {entry['level']})")
            axis.set_title(f"{name}: {result.status}, {result.params['method']} α = {result.params['alpha']:g}")
            axis.set_xlabel("t [s]")
            axis.set_ylabel("‖e‖ per task")
            axis.grid(True, which="both", alpha=0.3)
            axis.legend(fontsize=7)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
