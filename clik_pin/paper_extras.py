"""Reports that ``clik-pin paper`` writes beside the paper's own figures.

- :func:`solver_reports`: Fig. 1 recomputed with every implicit-step solver and the log-α
  sweep (α = 0.1..10⁴) of IE, IT and ϑ = 0.65, per scenario, into
  ``<out>/<scenario>/solvers/`` (see :func:`clik_pin.analysis.solvers.write_solver_report`);
- :func:`replay_reports`: standalone meshcat replays (HTML that plays offline) of a few
  telling runs into ``<out>/replays/``.

Both follow the hook signature of :data:`clik_pin.reproduce.EXTRA_REPORTS`.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Executor
from pathlib import Path

from clik_pin.analysis.solvers import write_solver_report
from clik_pin.simulate import run

#: The replays: file stem → (scenario, [(method, α, solver), ...]) shown side by side.
REPLAYS: dict[str, tuple[str, list[tuple[str, float, str]]]] = {
    # implicit trapezoid with Algorithm 1 below its margin and well past it (onset ≈ 18.3 here;
    # at 20.5 the error is of the order of the arm itself, so the arms visibly part)
    "it_below_and_above_margin": ("paper-consistent", [("it", 15.0, "fixed-point"), ("it", 20.5, "fixed-point")]),
    # the same gain, explicit Euler against implicit trapezoid (IT's error is ~100x smaller)
    "ee_vs_it_alpha10": ("paper-consistent", [("ee", 10.0, "fixed-point"), ("it", 10.0, "fixed-point")]),
    # implicit Euler past Algorithm 1's margin, solved by fixed point and by Newton
    "ie_alpha12_fixed_point_vs_newton": ("paper-consistent", [("ie", 12.0, "fixed-point"), ("ie", 12.0, "newton")]),
}


def solver_reports(out: Path, executor: Executor | None, scenarios: Sequence[str], quick: bool) -> None:
    """Write the solver comparison of each scenario into ``<out>/<scenario>/solvers/``."""
    for scenario in scenarios:
        write_solver_report(Path(out) / scenario / "solvers", executor, scenario=scenario, quick=quick, resume=False)


def replay_reports(out: Path, executor: Executor | None, scenarios: Sequence[str], quick: bool) -> None:
    """Write :data:`REPLAYS` (those of the requested scenarios) into ``<out>/replays/``."""
    from clik_pin.viewer import write_replay_html

    for stem, (scenario, runs) in REPLAYS.items():
        if scenario not in scenarios:
            continue
        results = [run(scenario=scenario, method=method, alpha=alpha, solver=solver, on_singular="stop")
                   for method, alpha, solver in runs]
        write_replay_html(results, Path(out) / "replays" / f"{stem}.html")
