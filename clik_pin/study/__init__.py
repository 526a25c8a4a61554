"""Gain studies on any arm, on the clik_pin core alone.

Modules:
    stability: the one stability rule (the onset of instability along α) and its scan.
    theorem1: Theorem 1's bound (eqs. 17, 38, 42, 46) and the exact contraction along a run.
    margins: per-method margins from sweep rows (onset, contraction, Theorem 1).
    sweep: the sweep engine (points → rows on any ``concurrent.futures.Executor``, CSV
        checkpoints, resume).
"""

from clik_pin.study.stability import ONSET_FACTOR, first_failure, is_stable, onset
from clik_pin.study.sweep import Schema, alpha_grid, read_csv, run_sweep, write_csv
from clik_pin.study.theorem1 import RunBound, run_bound

__all__ = [
    "ONSET_FACTOR",
    "RunBound",
    "Schema",
    "alpha_grid",
    "first_failure",
    "is_stable",
    "onset",
    "read_csv",
    "run_bound",
    "run_sweep",
    "write_csv",
]
