"""Reproduce Fig. 1: log10 of the error maxima against α for EE, IE, ET and IT.

Runs the Fig. 1 grid (α = 0..21 in steps of 0.1; ``--quick``: steps of 1) with the paper's
M = ⌊5(1+α)⌋ iterations for one scenario and writes ``fig1.png`` and ``fig1.csv`` to ``--out``.

    python scripts/fig1_gain_sweep.py --scenario paper --out results/fig1
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from clik_pin.analysis.figures import FIG1_LABELS, gain_sweep_figure
from clik_pin.analysis.margins import margins, text_table
from clik_pin.analysis.sweep import alpha_grid, grid, sweep
from clik_pin.scenarios import SCENARIOS

FULL_STEP = 0.1  # [1/s], the paper's
QUICK_STEP = 1.0  # [1/s]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep, write the figure and the CSV, print the margins."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper", choices=sorted(SCENARIOS))
    parser.add_argument("--out", default="results/fig1", help="output folder")
    parser.add_argument("--quick", action="store_true", help="α steps of 1 instead of 0.1")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    out = Path(args.out)
    points = grid(
        ["ee", "ie", "et", "it"],
        alpha_grid(0.0, 21.0, QUICK_STEP if args.quick else FULL_STEP),
        scenarios=[args.scenario],
    )
    rows = sweep(points, csv_path=out / "fig1.csv", workers=args.workers)
    table = margins(rows)
    gain_sweep_figure(
        rows,
        FIG1_LABELS,
        out / "fig1.png",
        title=f"Fig. 1, scenario {args.scenario!r}",
        onsets={label: entry["onset"] for label, entry in table.items()},
    )
    print(text_table(table, FIG1_LABELS))
    print(f"wrote {out / 'fig1.png'} and {out / 'fig1.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
