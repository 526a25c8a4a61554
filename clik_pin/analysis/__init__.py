"""Reproduction of the paper's Section 4: error decomposition, sweeps, margins, figures, claims.

Modules:
    decomposition: the tracking error in the path basis (regular, two singular directions).
    sweep: the sweep engine (grids of runs on any ``concurrent.futures.Executor``, CSV rows).
    theorem1: Theorem 1's bound (eqs. 17, 38, 42, 46) and the exact contraction along a run.
    margins: per-method stability margins (onset, contraction, theorem1, paper).
    figures: Figs. 1 and 2 as PNGs (matplotlib, Agg).
    claims: the paper's qualitative claims, each checked by computation.
"""

from clik_pin.analysis.decomposition import DEFAULT_FIRST_SINGULAR, Decomposition, decompose, decompose_errors, path_basis
from clik_pin.analysis.sweep import COLUMNS, SweepPoint, alpha_grid, evaluate_point, grid, read_csv, sweep, write_csv
from clik_pin.analysis.theorem1 import RunBound, run_bound

__all__ = [
    "COLUMNS",
    "DEFAULT_FIRST_SINGULAR",
    "Decomposition",
    "RunBound",
    "SweepPoint",
    "alpha_grid",
    "decompose",
    "decompose_errors",
    "evaluate_point",
    "grid",
    "path_basis",
    "read_csv",
    "run_bound",
    "sweep",
    "write_csv",
]
