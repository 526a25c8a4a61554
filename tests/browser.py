"""Headless Chromium for the viewer tests: find it, take screenshots, read pixels.

Nothing opens a window. Without a browser the tests skip locally, but under
``CI=true`` a missing browser is a failure: CI must install Debian's ``chromium``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
    # WebGL without a GPU: SwiftShader through ANGLE.
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # No network at all: every host name fails to resolve.
    "--host-resolver-rules=MAP * ~NOTFOUND",
)
SCREENSHOT_TIMEOUT = 90  # [s] per attempt, SwiftShader is slow on 2 cores
#: Headless Chromium has been seen to never return from a screenshot once the virtual time
#: budget was spent (heavy scenes, a page clock on requestAnimationFrame); such an attempt is retried.
ATTEMPTS = 3


def find_chromium() -> str | None:
    """Return the path of a Chromium-like browser, or ``None``."""
    env = os.environ.get("CHROMIUM")
    if env and Path(env).exists():
        return env
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def require_chromium() -> str:
    """Return the browser, or skip (locally) / fail (under ``CI=true``) without one."""
    path = find_chromium()
    if path is None:
        message = "no headless Chromium found (apt-get install chromium, or set CHROMIUM=path)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message + "; CI must install it")
        pytest.skip(message)
    return path


def _run_chromium(html: Path, fragment: str, size: tuple[int, int], budget_ms: int, *args: str,
                  capture: bool = False) -> subprocess.CompletedProcess:
    """Open ``html`` from disk in headless Chromium with ``args``; retry an attempt that hangs."""
    browser = require_chromium()
    url = Path(html).resolve().as_uri() + (f"#{fragment}" if fragment else "")
    for attempt in range(ATTEMPTS):
        with tempfile.TemporaryDirectory(prefix="clik-pin-chromium-") as profile:
            cmd = [browser, *FLAGS, f"--user-data-dir={profile}",
                   f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={budget_ms}", *args, url]
            try:
                return subprocess.run(cmd, capture_output=True, text=True, timeout=SCREENSHOT_TIMEOUT)
            except subprocess.TimeoutExpired:
                if attempt == ATTEMPTS - 1:
                    raise
    raise AssertionError("unreachable")


def screenshot(html: Path, png: Path, fragment: str = "", size: tuple[int, int] = (800, 600),
               budget_ms: int = 4000) -> np.ndarray:
    """Open ``html`` from disk in headless Chromium and screenshot it.

    Args:
        html: The page file.
        png: Where to write the screenshot.
        fragment: URL fragment, e.g. ``"t=1.5"`` (the replay opens paused there).
        size: Window width and height [px].
        budget_ms: Virtual time the page gets to load and render [ms].

    Returns:
        The screenshot's RGB pixels, shape (height, width, 3), ``uint8``.
    """
    from PIL import Image

    Path(png).unlink(missing_ok=True)
    proc = _run_chromium(html, fragment, size, budget_ms, f"--screenshot={png}")
    if proc.returncode != 0 or not Path(png).is_file():
        raise AssertionError(f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return np.asarray(Image.open(png).convert("RGB"))


def dump_dom(html: Path, fragment: str = "", size: tuple[int, int] = (800, 600), budget_ms: int = 4000) -> str:
    """Open ``html`` from disk in headless Chromium and return its DOM after ``budget_ms`` of virtual time."""
    proc = _run_chromium(html, fragment, size, budget_ms, "--dump-dom")
    if proc.returncode != 0 or "<html" not in proc.stdout:
        raise AssertionError(f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return proc.stdout


def bounding_box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    """Return ``(top, left, height, width)`` [px] of the true pixels of ``mask``, or ``None``."""
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return None
    return int(rows.min()), int(cols.min()), int(rows.max() - rows.min() + 1), int(cols.max() - cols.min() + 1)


def color_mask(pixels: np.ndarray, rgb: tuple[float, float, float], tol: float = 0.5) -> np.ndarray:
    """Pixels whose colour is a shade of ``rgb`` (same chromaticity, any brightness).

    Lighting darkens or brightens a surface but keeps its hue, so pixels are compared
    after dividing by their brightest channel.

    Args:
        pixels: RGB image, shape (h, w, 3), ``uint8``.
        rgb: Target colour, floats in [0, 1].
        tol: Largest allowed distance of the normalised colours.

    Returns:
        Boolean mask, shape (h, w).
    """
    px = pixels.astype(float)
    peak = px.max(axis=2, keepdims=True)
    norm = px / np.maximum(peak, 1.0)
    target = np.asarray(rgb, dtype=float)
    target = target / target.max()
    close = np.linalg.norm(norm - target, axis=2) < tol
    return close & (peak[..., 0] > 60)  # ignore near-black pixels
