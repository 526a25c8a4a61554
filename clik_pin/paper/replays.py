"""Standalone meshcat replays (HTML that plays offline) of a few telling runs of the reproduction."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from clik_pin.paper.scenarios import run_scenario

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


def replay_stems(scenarios: Sequence[str]) -> list[str]:
    """The stems of :data:`REPLAYS` of the requested scenarios, in order."""
    return [stem for stem, (scenario, _) in REPLAYS.items() if scenario in scenarios]


def write_replay(out: Path, stem: str) -> Path:
    """Write the replay ``stem`` of :data:`REPLAYS` into ``<out>/replays/<stem>.html``; returns the file."""
    from clik_pin.viewer import write_replay_html

    scenario, runs = REPLAYS[stem]
    # these runs are chosen to go unstable; their warnings are in the results and on the page
    results = [
        run_scenario(scenario, method=method, alpha=alpha, solver=solver, on_singular="stop", warn=False)
        for method, alpha, solver in runs
    ]
    return write_replay_html(results, Path(out) / "replays" / f"{stem}.html")


def write_replays(out: Path, scenarios: Sequence[str]) -> list[Path]:
    """Write :data:`REPLAYS` (those of the requested scenarios) into ``<out>/replays/``; returns the files."""
    return [write_replay(out, stem) for stem in replay_stems(scenarios)]
