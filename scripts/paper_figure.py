"""Reproduce Fig. 1 or Fig. 2 alone: log10 of the error maxima against α.

``--figure fig1``: EE, IE, ET and IT, α = 0..21; ``--figure fig2``: the ϑ-method,
ϑ ∈ {0.1, 0.35, 0.5, 0.65, 0.9}, α = 0..20 (steps of 0.1; ``--quick``: 0.5), with the paper's
M = ⌊5(1+α)⌋ iterations for one scenario. Writes ``<figure>.png`` and ``<figure>.csv`` to ``--out``.

    python scripts/paper_figure.py --figure fig1 --scenario paper --out results/fig1
    python scripts/paper_figure.py --figure fig2 --scenario paper-consistent --out results/fig2
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from clik_pin.paper.constants import FIG1_METHODS, FIG2_LABELS, SCENARIO_NAMES
from clik_pin.paper.margins import text_table
from clik_pin.paper.reproduce import figure_sweep

LABELS = {"fig1": FIG1_METHODS, "fig2": FIG2_LABELS}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep, write the figure and the CSV, print the margins."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", default="fig1", choices=sorted(LABELS))
    parser.add_argument("--scenario", default="paper", choices=SCENARIO_NAMES)
    parser.add_argument("--out", default=None, help="output folder (default: results/<figure>)")
    parser.add_argument("--quick", action="store_true", help="α steps of 0.5 instead of 0.1")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    out = args.out or f"results/{args.figure}"
    table = figure_sweep(args.figure, args.scenario, out, quick=args.quick, workers=args.workers)
    print(text_table(table, LABELS[args.figure]))
    print(f"wrote {out}/{args.figure}.png and {out}/{args.figure}.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
