"""Reproduce Fig. 1: log10 of the error maxima against α for EE, IE, ET and IT.

Runs the Fig. 1 grid (α = 0..21 in steps of 0.1; ``--quick``: steps of 0.5) with the paper's
M = ⌊5(1+α)⌋ iterations for one scenario and writes ``fig1.png`` and ``fig1.csv`` to ``--out``.

    python scripts/fig1_gain_sweep.py --scenario paper --out results/fig1
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from clik_pin.analysis.figures import FIG1_LABELS
from clik_pin.analysis.margins import text_table
from clik_pin.reproduce import figure_sweep
from clik_pin.scenarios import SCENARIOS


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep, write the figure and the CSV, print the margins."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper", choices=sorted(SCENARIOS))
    parser.add_argument("--out", default="results/fig1", help="output folder")
    parser.add_argument("--quick", action="store_true", help="α steps of 0.5 instead of 0.1")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    table = figure_sweep("fig1", args.scenario, args.out, quick=args.quick, workers=args.workers)
    print(text_table(table, FIG1_LABELS))
    print(f"wrote {args.out}/fig1.png and {args.out}/fig1.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
