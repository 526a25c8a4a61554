"""Lazy import of meshcat, so that ``import clik_pin`` works without it."""

from __future__ import annotations

from types import ModuleType

INSTALL_HINT = "the replay viewer needs meshcat: pip install meshcat"


def require_meshcat() -> ModuleType:
    """Import and return the ``meshcat`` package.

    Returns:
        The imported ``meshcat`` module (with ``geometry``, ``animation`` and
        ``visualizer`` imported too).

    Raises:
        ImportError: meshcat is not installed; the message says how to install it.
    """
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.visualizer
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
    return meshcat
