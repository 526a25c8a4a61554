"""Desired task-space paths x_d[k] and their velocities Δx_d[k], k = 0..N."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.validation import as_matrix, as_vector, positive, positive_int


@dataclass(frozen=True)
class DesiredPath:
    """Samples of a desired path at t = k·dt, k = 0..N.

    Attributes:
        x_d: Desired task values, shape (N+1, value_size).
        dx_d: Desired task velocities Δx_d[k] as used in the task vector (eq. 8),
            shape (N+1, dim), [task unit / s].
        dt: Sample period T_s, [s].
    """

    x_d: NDArray[np.float64]
    dx_d: NDArray[np.float64]
    dt: float

    def __post_init__(self) -> None:
        x_d = as_matrix(self.x_d, "x_d")
        dx_d = as_matrix(self.dx_d, "dx_d")
        if x_d.shape[0] != dx_d.shape[0]:
            raise InvalidArgument(
                f"x_d and dx_d must have the same number of samples (N+1), got {x_d.shape[0]} and {dx_d.shape[0]}"
            )
        if x_d.shape[0] < 2:
            raise InvalidArgument(f"a path needs N >= 1, i.e. at least 2 samples, got {x_d.shape[0]}")
        x_d.setflags(write=False)
        dx_d.setflags(write=False)
        object.__setattr__(self, "x_d", x_d)
        object.__setattr__(self, "dx_d", dx_d)
        object.__setattr__(self, "dt", positive(self.dt, "dt", " [s]"))

    @property
    def n_steps(self) -> int:
        """N, the number of steps (the path has N+1 samples)."""
        return int(self.x_d.shape[0] - 1)

    @property
    def times(self) -> NDArray[np.float64]:
        """Sample times k·dt, shape (N+1,) [s]."""
        return np.arange(self.n_steps + 1) * self.dt


def straight_line(
    start: npt.ArrayLike,
    displacement: npt.ArrayLike,
    n_steps: int,
    dt: float,
    *,
    velocity_per_step: bool = False,
) -> DesiredPath:
    """Straight line x_d[k] = start + (k/N)·d, traversed at constant speed (eq. 50).

    Args:
        start: Start point x_d[0], shape (m,).
        displacement: d, the vector from start to end, shape (m,).
        n_steps: N ≥ 1.
        dt: Sample period T_s > 0, [s].
        velocity_per_step: If ``True``, Δx_d[k] = d/N, eq. (51) as printed in the paper
            (a per-step increment, which the update law then multiplies by T_s). If
            ``False`` (default), Δx_d[k] = d/(N·T_s), the true velocity of the path.

    Returns:
        The path, with N+1 samples.
    """
    n_steps = positive_int(n_steps, "n_steps (N)")
    dt = positive(dt, "dt", " [s]")
    start = as_vector(start, "start")
    displacement = as_vector(displacement, "displacement", start.shape[0])
    k = np.arange(n_steps + 1)[:, None]
    x_d = start + (k / n_steps) * displacement
    velocity = displacement / n_steps if velocity_per_step else displacement / (n_steps * dt)
    dx_d = np.tile(velocity, (n_steps + 1, 1))
    return DesiredPath(x_d=x_d, dx_d=dx_d, dt=dt)
