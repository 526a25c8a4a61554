"""The paper's numbers in one place: Section 4's problem, the figures' grids and labels, its margins.

Everything the reproduction needs to know about the paper itself lives here; the modules of
:mod:`clik_pin.paper` read it from here and nowhere else.
"""

from __future__ import annotations

from clik_pin.arms import ARMS

#: Section 4: θ[0] of the elbow arm (the bundled arm's home configuration) [rad].
PAPER_Q0 = ARMS["elbow3r"].q_home
#: Start of the line of eq. (50) and its displacement [m].
PAPER_START = (0.0, -1.0, 1.0)  # [m]
PAPER_DISPLACEMENT = (0.0, 0.5, -1.0)  # [m]
#: N and T_s of Section 4.
PAPER_N = 30
PAPER_DT = 0.1  # [s]
#: Both readings of eq. (51): as printed (Δx_d = d/N) and the path's true velocity.
SCENARIO_NAMES = ("paper", "paper-consistent")

#: Names of the three path directions of the error decomposition, in basis order.
DIRECTIONS = ("reg", "sin1", "sin2")

#: Fig. 1: methods (their labels are their names; legend order) and α grid (start, stop, step) [1/s].
FIG1_METHODS = ("ee", "ie", "et", "it")
FIG1_ALPHA = (0.0, 21.0, 0.1)
#: Fig. 2: ϑ values, their labels (legend order) and α grid [1/s].
FIG2_THETAS = (0.1, 0.35, 0.5, 0.65, 0.9)
FIG2_LABELS = tuple(f"theta={theta:g}" for theta in FIG2_THETAS)
FIG2_ALPHA = (0.0, 20.0, 0.1)
#: Table order of the methods: Fig. 1's, then Fig. 2's.
ORDER = (*FIG1_METHODS, *FIG2_LABELS)
#: ``--quick``: the same ranges with this α step [1/s].
QUICK_STEP = 0.5

#: The converged-iteration check near the onsets: rule and local α grids (start, stop, step).
BUDGET_RULE = "tol:1e-12,cap:1000"
BUDGET_GRIDS = {"ie": (8.6, 10.0, 0.2), "it": (17.6, 20.0, 0.2)}
#: Generalized inverse of the reproduction's runs (the library's default).
INVERSE = "minimum-norm"

#: The paper's reported margins (Section 4): label → (value or None, note).
PAPER_MARGINS: dict[str, tuple[float | None, str]] = {
    "ee": (20.0, "2/T_s: 'stable operation for α < 20'"),
    "et": (20.0, "2/T_s: 'stable operation for α < 20'"),
    "ie": (9.3, "'errors start to increase at α = 9.3'"),
    "it": (18.5, "'errors start to increase at α = 18.5'"),
    "theta=0.1": (None, "ϑ < 0.5: 'did not become unstable' up to α = 20"),
    "theta=0.35": (None, "ϑ < 0.5: 'did not become unstable' up to α = 20"),
    "theta=0.5": (18.5, "ϑ = 0.5 is the implicit trapezoid"),
    "theta=0.65": (14.5, "'starts to increase at α = 14.5'"),
    "theta=0.9": (10.2, "'starts to increase at α = 10.2'"),
}
