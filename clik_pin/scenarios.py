"""Named scenarios: the paper's benchmark problem (Section 4) in its two readings of eq. (51)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import UnknownName
from clik_pin.paths import DesiredPath, straight_line

#: Paper, Section 4: θ[0], start of the line (eq. 50), its displacement, N and T_s.
PAPER_Q0 = (0.0, 0.0, np.pi / 2)  # [rad]
PAPER_START = (0.0, -1.0, 1.0)  # [m]
PAPER_DISPLACEMENT = (0.0, 0.5, -1.0)  # [m]
PAPER_N = 30
PAPER_DT = 0.1  # [s]


@dataclass(frozen=True)
class Scenario:
    """A robot, a frame, an initial configuration and a desired path.

    Attributes:
        name: Scenario name.
        robot: Robot spec for :func:`clik_pin.robot.load_robot`.
        frame: Task frame.
        task: Task kind.
        q0: θ[0], shape (nq,).
        path: The desired path.
        description: One line for ``--help`` and the README.
    """

    name: str
    robot: str
    frame: str
    task: str
    q0: NDArray[np.float64]
    path: DesiredPath
    description: str


def paper_scenario(velocity_per_step: bool = True) -> Scenario:
    """The elbow arm tracking the line of eq. (50) from θ[0] = (0, 0, π/2), N = 30, T_s = 0.1 s.

    Args:
        velocity_per_step: ``True`` for eq. (51) as printed, Δx_d = d/N (scenario
            ``paper``); ``False`` for Δx_d = d/(N·T_s), the path's true velocity
            (scenario ``paper-consistent``).
    """
    path = straight_line(PAPER_START, PAPER_DISPLACEMENT, PAPER_N, PAPER_DT, velocity_per_step=velocity_per_step)
    if velocity_per_step:
        name, text = "paper", "paper Sec. 4, eq. (51) as printed: Δx_d = d/N (a per-step increment)"
    else:
        name, text = "paper-consistent", "paper Sec. 4 with Δx_d = d/(N·T_s), the path's true velocity"
    return Scenario(name, "elbow3r", "ee", "position", np.array(PAPER_Q0), path, text)


#: Scenario factories by name.
SCENARIOS = {
    "paper": lambda: paper_scenario(velocity_per_step=True),
    "paper-consistent": lambda: paper_scenario(velocity_per_step=False),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``.

    Raises:
        UnknownName: If there is none; the message lists them.
    """
    if name not in SCENARIOS:
        raise UnknownName("scenario", name, SCENARIOS)
    return SCENARIOS[name]()
