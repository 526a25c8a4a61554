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
    reproduce: ``reproduce(out, solver_report=True, replays=True)``, everything into one folder.

Only the scenarios are imported here (the CLI's ``--scenario`` needs them); the rest loads
when its module is imported.
"""

from clik_pin.paper.scenarios import SCENARIOS, Scenario, get_scenario, run_scenario, scenario_start

__all__ = ["SCENARIOS", "Scenario", "get_scenario", "run_scenario", "scenario_start"]
