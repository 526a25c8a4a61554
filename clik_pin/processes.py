"""Child processes that die with their parent, and a bound on how many a study may start.

A pool worker or the viewer's server that outlives a killed parent keeps a core (or a port)
busy forever, so every child this package starts calls :func:`die_with_parent` first: on Linux
the kernel sends it SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``), whatever
killed the parent (SIGTERM, SIGKILL, a crash). Elsewhere it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

from clik_pin.exceptions import InvalidArgument

#: ``prctl`` option: the signal the kernel sends this process when its parent dies.
PR_SET_PDEATHSIG = 1
#: With ``oversubscribe``, at most this many workers per core.
MAX_WORKERS_PER_CORE = 8


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, else ``os.cpu_count()``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_workers(workers: object, *, option: str = "--workers", oversubscribe: bool = False) -> int:
    """``workers`` as a count of processes this machine can hold, checked before any is started.

    Args:
        workers: The count asked for.
        option: How the caller names it in messages.
        oversubscribe: Allow more workers than cores (up to :data:`MAX_WORKERS_PER_CORE` per core).

    Raises:
        InvalidArgument: If it is not an integer ≥ 1, above the cores without ``oversubscribe``,
            or above the hard bound.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidArgument(f"{option} must be an integer >= 1, got {workers!r}")
    cores = usable_cores()
    most = cores * MAX_WORKERS_PER_CORE
    if workers > most:
        raise InvalidArgument(
            f"{option} {workers} is more than {MAX_WORKERS_PER_CORE} per core of this machine's {cores}; "
            f"give at most {most}"
        )
    if workers > cores and not oversubscribe:
        raise InvalidArgument(
            f"{option} {workers} is more than this machine's {cores} cores (more workers only share them); "
            f"give {option} {cores} or fewer, or pass --oversubscribe to insist"
        )
    return workers


def die_with_parent(parent: int | None = None) -> None:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux; a no-op elsewhere).

    Args:
        parent: The parent's pid as the parent saw it; if this process already has another
            parent (the parent died before this call), it exits at once.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no libc to ask
        return
    if parent is not None and os.getppid() != parent:  # pragma: no cover - the parent died first
        os._exit(1)


def worker_init(parent: int | None = None) -> None:  # pragma: no cover - runs in worker processes
    """Initializer of pool workers: die with the parent, ignore SIGINT (Ctrl-C reaches only the parent)."""
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
