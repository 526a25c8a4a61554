"""The reproduction of the paper's Section 4 on the clik_pin library (``clik-pin paper``).

Modules:
    constants: the paper's numbers: the problem, the figures' grids and labels, its margins.
    scenarios: the two readings of eq. (51) and :func:`run_scenario`.
    decomposition: the tracking error in the path basis (regular, two singular directions).
    sweep: the reproduction's sweep points and rows (on :mod:`clik_pin.study.sweep`).
    margins: :mod:`clik_pin.study.margins` beside the paper's reported margins.
    figures: Figs. 1 and 2 as PNGs (matplotlib, Agg, imported when drawing).
    claims: the paper's qualitative claims, each checked by computation.
    solvers: Fig. 1 per implicit solver and the log-α sweep.
    replays: standalone HTML replays of a few runs.
    reproduce: :func:`reproduce`, everything into one folder.
"""

from clik_pin.paper.decomposition import (
    DEFAULT_FIRST_SINGULAR,
    Decomposition,
    decompose,
    decompose_errors,
    path_basis,
)
from clik_pin.paper.reproduce import reproduce
from clik_pin.paper.scenarios import SCENARIOS, Scenario, get_scenario, run_scenario, scenario_start
from clik_pin.paper.sweep import COLUMNS, SweepPoint, evaluate_point, grid, read_csv, write_csv

__all__ = [
    "COLUMNS",
    "DEFAULT_FIRST_SINGULAR",
    "SCENARIOS",
    "Decomposition",
    "Scenario",
    "SweepPoint",
    "decompose",
    "decompose_errors",
    "evaluate_point",
    "get_scenario",
    "grid",
    "path_basis",
    "read_csv",
    "reproduce",
    "run_scenario",
    "scenario_start",
    "write_csv",
]
