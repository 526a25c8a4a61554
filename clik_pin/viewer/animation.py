"""Key frames of a replay, at the run's own time stamps."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from clik_pin.exceptions import InvalidArgument

#: Default cap on the key frames per result; longer runs are evenly subsampled.
MAX_FRAMES = 2000


def key_indices(t: npt.ArrayLike, max_frames: int | None = MAX_FRAMES) -> np.ndarray:
    """Return the step indices that become key frames.

    Every step is a key frame unless there are more than ``max_frames``; then an
    evenly spread subset is kept, always with the first and the last step, so the
    replay still lasts exactly ``t[-1] - t[0]`` seconds.

    Args:
        t: Time stamps, shape (N+1,), [s], strictly increasing.
        max_frames: Most key frames to keep (at least 2), or ``None`` for all.

    Returns:
        Sorted step indices, shape (n,), ``int``.

    Raises:
        InvalidArgument: ``max_frames`` is below 2.
    """
    n = len(np.asarray(t))
    if max_frames is None or n <= max_frames:
        return np.arange(n)
    if max_frames < 2:
        raise InvalidArgument(f"`max_frames` must be at least 2, got {max_frames}")
    return np.unique(np.linspace(0, n - 1, max_frames).round().astype(int))


def new_animation():
    """Return an empty ``meshcat.animation.Animation`` whose key times are seconds.

    meshcat (three.js) divides a key's time by the clip's frame rate; with a rate
    of 1 a key written at frame ``t_k`` plays at ``t_k`` seconds, so the browser's
    play/pause/time controls run at the real speed of the run.
    """
    from clik_pin.viewer._meshcat import require_meshcat

    meshcat = require_meshcat()
    return meshcat.animation.Animation(default_framerate=1)
