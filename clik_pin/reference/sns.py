r"""Saturation in the null space (SNS), plainly: a velocity inside the step's box that follows the task.

Each step keeps every bounded joint inside its limits and below its speed limit by handing the
update law (11) only velocities inside a box fixed for the step, from θ[k]
(:meth:`clik_pin.saturation.VelocityBounds.box`, whose module says why that box suffices for
every method and iterate).

:func:`saturate` finds such a velocity for the law's task vector t (eq. 8) by the SNS scheme of
Flacco, De Luca and Khatib (*Control of redundant robots under hard joint constraints:
saturation in the null space*, IEEE T-RO 31(3), 2015, Algorithm 1): solve Δθ = J#·t; while a
joint leaves its box, hold the most critical joint at its bound, remove its column from J and
re-solve the task with the remaining joints, J_F#·(t − J_S·Δθ_S); when no joint set can follow
the task (fewer free joints than task dimensions, or a singular reduced Jacobian), scale the
task, t → s·t with the largest s ∈ [0, 1] any tried joint set allows, and record s.

The core's is ``saturate`` in ``src/clik_core/saturation.hpp``, bound as ``clik_pin._core.saturate``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import SingularJacobian

#: A velocity counts as outside its box beyond this relative slack (round-off of the solve).
BOX_SLACK = 1e-12  # [-], relative to max(1, |bound|)

Solve = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


class Saturation(NamedTuple):
    """One saturated velocity.

    Attributes:
        velocity: Δθ inside the box, shape (nv,) [rad/s or m/s].
        saturated: Which tangent coordinates are held at a bound (removed from J), shape (nv,).
        scale: The task scale s ∈ [0, 1] (1 when the whole task is followed).
        critical: With s < 1, the coordinate whose bound set s (−1 otherwise).
        level: With a stack's priorities, the level (0-based) scaled by s, those above it followed
            whole and those below dropped (:func:`_lowest_level_first`); −1 otherwise.
    """

    velocity: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    scale: float
    critical: int = -1
    level: int = -1

    def level_scales(self, levels: int) -> NDArray[np.float64]:
        """The scale of each of ``levels`` priority levels, shape (levels,).

        1 above the scaled level, s on it and 0 below (those dropped); s on every level when no
        level was singled out (``level`` = −1).
        """
        if self.level < 0:
            return np.full(levels, self.scale)
        scales = np.zeros(levels)
        scales[: self.level] = 1.0
        scales[self.level] = self.scale
        return scales

    @property
    def limiting(self) -> NDArray[np.bool_]:
        """The coordinates the limits acted on: the held ones and the critical one, shape (nv,)."""
        if self.critical < 0:
            return self.saturated
        limiting = self.saturated.copy()
        limiting[self.critical] = True
        return limiting


Vector = NDArray[np.float64]


def _outside(velocity: Vector, lower: Vector, upper: Vector) -> NDArray[np.bool_]:
    """Coordinates of ``velocity`` outside [lower, upper] beyond round-off."""
    slack_low = BOX_SLACK * np.maximum(1.0, np.abs(lower))
    slack_high = BOX_SLACK * np.maximum(1.0, np.abs(upper))
    with np.errstate(invalid="ignore"):
        return (velocity < lower - slack_low) | (velocity > upper + slack_high)


def task_scale(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    free: NDArray[np.bool_],
) -> tuple[float, int]:
    """The largest s ∈ [0, 1] with lower ≤ s·a + b ≤ upper on the free coordinates, and the most critical one.

    Flacco et al. 2015, Algorithm 2 (getTaskScalingFactor): each free coordinate i bounds s
    from above by the side of its box that s·aᵢ + bᵢ moves towards; the most critical
    coordinate is the one whose bound is smallest. The scale is 0 when no s ∈ [0, 1] fits.

    Args:
        a: The part of Δθ proportional to the task, J_F#·t, shape (nv,).
        b: The rest, Δθ − a (held joints and their compensation), shape (nv,).
        lower: Lower side of the box, shape (nv,).
        upper: Upper side of the box, shape (nv,).
        free: Coordinates not yet held at a bound, shape (nv,).

    Returns:
        ``(s, i)``: the scale and the index of the most critical coordinate (−1 if none bounds s).
    """
    s_max, s_min, critical = np.inf, -np.inf, -1
    for i in np.flatnonzero(free):
        low, high = lower[i] - b[i], upper[i] - b[i]
        if a[i] > 0.0:
            up, down = high / a[i], low / a[i]
        elif a[i] < 0.0:
            up, down = low / a[i], high / a[i]
        else:
            up, down = (np.inf, -np.inf) if low <= 0.0 <= high else (-np.inf, np.inf)
        if up < s_max:
            s_max, critical = up, int(i)
        s_min = max(s_min, down)
    if s_min > s_max or s_max < 0.0 or s_min > 1.0:
        return 0.0, critical
    return float(min(s_max, 1.0)), critical


def saturate(
    jacobian: NDArray[np.float64],
    task_vector: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    solve: Solve,
    *,
    velocity: NDArray[np.float64] | None = None,
    level_sizes: tuple[int, ...] = (),
) -> Saturation:
    r"""A velocity Δθ in [lower, upper] that follows J·Δθ = s·t with the largest s it can (SNS).

    Implements Flacco et al. 2015, Algorithm 1, for one task (see the module docstring):

    .. math::
        Δθ = Δθ_S + J_F^\#\,(s\,t - J\,Δθ_S),

    with Δθ_S the velocities of the joints held at a bound (zero elsewhere) and J_F the
    columns of J of the free joints (J with the held columns zeroed, J·W in the paper).

    Args:
        jacobian: J, shape (m, nv).
        task_vector: t of eq. (8), shape (m,).
        lower: Lower side of the velocity box, shape (nv,) (must be ≤ 0 ≤ upper).
        upper: Upper side of the velocity box, shape (nv,).
        solve: ``solve(J_F, t) -> Δθ_F``, a generalized inverse (e.g.
            :meth:`clik_pin.inverse.GeneralizedInverse.apply`); it may raise
            :class:`SingularJacobian`.
        velocity: The unconstrained Δθ, if already known (e.g. J#·t plus a null-space
            objective's velocity); ``solve(J, t)`` by default.
        level_sizes: A task stack's rows per priority level (:class:`~clik_pin.inverse.StackInverse`);
            with two or more, when no joint set follows the whole task, the lowest level is
            scaled first (:func:`_lowest_level_first`) instead of the whole task.

    Returns:
        The velocity (clipped into the box against round-off), the held coordinates, s and,
        with s < 1, the coordinate whose bound set it.

    Raises:
        SingularJacobian: If J itself (all joints free) is singular for ``solve``.
    """
    rows, nv = jacobian.shape
    free = np.ones(nv, dtype=bool)
    held = np.zeros(nv)
    velocity = solve(jacobian, task_vector) if velocity is None else velocity  # Δθ = J#·t, all joints free
    best_scale, best_free, best_held, best_critical = 0.0, free.copy(), held.copy(), -1
    while True:  # each pass holds one more joint, so at most nv passes
        outside = _outside(velocity, lower, upper)
        if not np.any(outside[free]):
            return Saturation(np.clip(velocity, lower, upper), ~free, 1.0)
        columns = np.flatnonzero(free)
        a = np.zeros(nv)
        a[columns] = solve(jacobian[:, columns], task_vector)
        scale, critical = task_scale(a, velocity - a, lower, upper, free)
        if scale > best_scale or best_critical < 0:
            best_scale, best_free, best_held, best_critical = scale, free.copy(), held.copy(), critical
        if critical < 0 or not free[critical] or not outside[critical]:
            excess = np.where(outside[columns], box_excess(velocity, lower, upper)[columns], -1.0)
            critical = int(columns[np.argmax(excess)])
        free[critical] = False
        held[critical] = upper[critical] if velocity[critical] > upper[critical] else lower[critical]
        columns = np.flatnonzero(free)
        if columns.size < rows:
            break
        try:
            velocity = held.copy()
            velocity[columns] += solve(jacobian[:, columns], task_vector - jacobian @ held)
        except SingularJacobian:
            break
    # no joint set follows the whole task: the best scaled one (s = 0, Δθ = 0 if none); with a
    # stack's priorities, its lowest level scaled first
    if len(level_sizes) > 1:
        return _lowest_level_first(jacobian, task_vector, lower, upper, solve, best_free, best_held, level_sizes,
                                   best_critical)
    columns = np.flatnonzero(best_free)
    velocity = best_held.copy()
    if best_scale > 0.0 and columns.size:
        velocity[columns] += solve(jacobian[:, columns], best_scale * task_vector - jacobian @ best_held)
    return Saturation(np.clip(velocity, lower, upper), ~best_free, best_scale, best_critical)


def _lowest_level_first(
    jacobian: Vector, task_vector: Vector, lower: Vector, upper: Vector, solve: Solve, free: NDArray[np.bool_],
    held: Vector, level_sizes: tuple[int, ...], fallback_critical: int,
) -> Saturation:
    """The fallback of :func:`saturate` with priorities: the lowest level scaled first.

    For p = L, L−1, …, 1: the levels above p kept whole, those below p dropped, level p scaled by
    the largest s ∈ [0, 1] for which Δθ = Δθ_S + J_F#(t_{<p} + s·t_p − J·Δθ_S) stays in the box;
    the first p whose s = 0 point is inside the box wins (its s is the reported scale). With none,
    Δθ_S alone (scale 0).
    """
    nv = jacobian.shape[1]
    starts = np.concatenate([[0], np.cumsum(level_sizes)]).astype(int)
    columns = np.flatnonzero(free)
    rest = -(jacobian @ held)
    for p in reversed(range(len(level_sizes))):
        kept, level = task_vector.copy(), np.zeros_like(task_vector)
        kept[starts[p]:] = 0.0
        level[starts[p]:starts[p + 1]] = task_vector[starts[p]:starts[p + 1]]
        base, a = held.copy(), np.zeros(nv)
        if columns.size:
            base[columns] += solve(jacobian[:, columns], kept + rest)
            a[columns] = solve(jacobian[:, columns], level)
        if np.any(_outside(base, lower, upper)):
            continue  # the levels above p alone leave the box
        scale, critical = task_scale(a, base, lower, upper, free)
        return Saturation(np.clip(base + scale * a, lower, upper), ~free, scale, critical, p)
    return Saturation(np.clip(held, lower, upper), ~free, 0.0, fallback_critical)


def box_excess(velocity: Vector, lower: Vector, upper: Vector) -> Vector:
    """How far each coordinate of ``velocity`` is outside [lower, upper] (0 inside)."""
    return np.maximum(np.maximum(lower - velocity, velocity - upper), 0.0)
