"""Arms tested with clik_pin: their end-effector frame and a well-conditioned home configuration.

The home configurations are the example-robot-data reference poses where those are away from
singularities (panda, kinova), and hand-picked elbow-up poses otherwise (ur5's and xarm7's
zero configurations are singular: arm stretched / wrist aligned).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray


@dataclass(frozen=True)
class Arm:
    """A known arm.

    Attributes:
        name: Robot name for :func:`clik_pin.robot.load_robot`.
        frame: End-effector frame.
        q_home: Home configuration, shape (nq,).
    """

    name: str
    frame: str
    q_home: tuple[float, ...]


#: Known arms by robot name.
ARMS: dict[str, Arm] = {
    arm.name: arm
    for arm in (
        Arm("elbow3r", "ee", (0.0, 0.0, math.pi / 2)),  # θ[0] of the paper's Section 4
        Arm("panda", "panda_hand", (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.0, 0.0)),
        Arm("ur5", "tool0", (0.0, -1.2, 1.5, -1.9, -1.57, 0.0)),
        # Continuous joints 1, 4, 6 are (cos, sin) pairs (nq = 9, nv = 6): example-robot-data's pose, with
        # joint 3's -1.5707 taken as the same angle +2π, which is inside its URDF limits [0.33, 5.95].
        Arm("kinova", "j2s6s200_end_effector", (9.6327e-05, 1.0, 2.618, 4.7124853, -1.0, 9.2654e-05, 2.618, 1.0, 0.0)),
        Arm("xarm7", "link_eef", (0.0, -0.5, 0.0, 0.8, 0.0, 1.3, 0.0)),
    )
}


def home_configuration(model: pin.Model, name: str) -> NDArray[np.float64]:
    """The home configuration of a known arm, else ``pin.neutral(model)``, normalised on the group."""
    arm = ARMS.get(name)
    if arm is None or len(arm.q_home) != model.nq:
        return pin.neutral(model)
    return pin.normalize(model, np.array(arm.q_home, dtype=float))


def default_frame(name: str) -> str | None:
    """The end-effector frame of a known arm, or ``None``."""
    arm = ARMS.get(name)
    return arm.frame if arm else None
