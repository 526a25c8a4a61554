"""Colours of the replay scene, chosen to be told apart on screen and in screenshots.

Colours are RGBA floats in [0, 1]. The arm colours are saturated and far from the
grey grid, the blue background and the green desired path, so a test can find the
arm by its hue.
"""

from __future__ import annotations

from collections.abc import Sequence

RGBA = tuple[float, float, float, float]

#: Arm (and its end-effector trace) colours, one per compared result, in order.
ARM_COLORS: tuple[RGBA, ...] = (
    (1.0, 0.45, 0.0, 1.0),  # orange
    (0.75, 0.0, 0.9, 1.0),  # purple
    (0.0, 0.75, 0.85, 1.0),  # cyan
    (0.9, 0.1, 0.3, 1.0),  # crimson
    (0.95, 0.85, 0.0, 1.0),  # yellow
)
#: Desired path polyline and target marker colour.
PATH_COLOR: RGBA = (0.0, 0.85, 0.0, 1.0)  # green
#: The colours of a task stack's tasks (each task's trace, desired path and error curve), in
#: the stack's order: apart from each other, from the green of a single task's path and from
#: the first arm colours, so that a task's trace reads as that task.
TASK_COLORS: tuple[RGBA, ...] = (
    (0.1, 0.3, 1.0, 1.0),  # blue
    (1.0, 0.1, 0.55, 1.0),  # pink
    (0.45, 0.2, 0.0, 1.0),  # brown
    (0.0, 0.5, 0.5, 1.0),  # teal
    (0.45, 0.45, 0.0, 1.0),  # olive
    (0.35, 0.0, 0.55, 1.0),  # indigo
    (0.85, 0.0, 0.0, 1.0),  # red
    (0.0, 0.25, 0.45, 1.0),  # navy
)


def to_hex(color: RGBA) -> int:
    """Pack an RGBA float colour into the ``0xRRGGBB`` integer three.js uses.

    Args:
        color: Red, green, blue, alpha in [0, 1]; alpha is ignored.

    Returns:
        The colour as an integer ``0xRRGGBB``.
    """
    r, g, b = (min(255, max(0, round(255 * c))) for c in color[:3])
    return (r << 16) | (g << 8) | b


def as_rgba(color: Sequence[float]) -> RGBA:
    """Four floats (red, green, blue, alpha in [0, 1]) from any sequence of four numbers."""
    red, green, blue, alpha = (float(channel) for channel in color)
    return (red, green, blue, alpha)


def arm_color(index: int) -> RGBA:
    """Return the arm colour of the ``index``-th compared result (cycling)."""
    return ARM_COLORS[index % len(ARM_COLORS)]


def task_color(index: int) -> RGBA:
    """Return the colour of a stack's ``index``-th task (cycling)."""
    return TASK_COLORS[index % len(TASK_COLORS)]


def lighter(color: RGBA, share: float = 0.5) -> RGBA:
    """``color`` mixed with white: ``share`` of white (0 keeps it, 1 is white)."""
    r, g, b, a = color
    return (r + share * (1 - r), g + share * (1 - g), b + share * (1 - b), a)
