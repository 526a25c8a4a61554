"""Argument checks shared by the whole package; each raises :class:`InvalidArgument`."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument


def as_vector(value: npt.ArrayLike, name: str, size: int | None = None) -> NDArray[np.float64]:
    """``value`` as a finite float vector, optionally of length ``size``.

    Raises:
        InvalidArgument: If it is not numeric, not 1-D, of the wrong length, or not finite.
    """
    array = _float_array(value, name, "a vector")
    if array.ndim != 1 or (size is not None and array.shape[0] != size):
        want = f"({size},)" if size is not None else "(n,)"
        raise InvalidArgument(f"{name} must have shape {want}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(f"{name} must be finite, got {array.tolist()}")
    return array


def as_matrix(value: npt.ArrayLike, name: str, columns: int | None = None) -> NDArray[np.float64]:
    """``value`` as a finite 2-D float array, optionally with ``columns`` columns.

    Raises:
        InvalidArgument: If it is not numeric, not 2-D, of the wrong width, or not finite.
    """
    array = _float_array(value, name, "an array")
    if array.ndim != 2 or (columns is not None and array.shape[1] != columns):
        want = f"(N+1, {columns})" if columns is not None else "(N+1, m)"
        raise InvalidArgument(f"{name} must have shape {want}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        row = int(np.argwhere(~np.isfinite(array))[0, 0])
        raise InvalidArgument(f"{name} must be finite; row {row} is {array[row].tolist()}")
    return array


def _float_array(value: npt.ArrayLike, name: str, kind: str) -> NDArray[np.float64]:
    """``value`` as a new float array; :class:`InvalidArgument` naming ``name`` if it is not numeric."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{name} must be {kind} of numbers, got {value!r}") from None


def finite(value: object, name: str) -> float:
    """``value`` as a finite float (a bool is not a number here).

    Raises:
        InvalidArgument: If it is not a real number, or not finite.
    """
    if isinstance(value, bool):
        raise InvalidArgument(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidArgument(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InvalidArgument(f"{name} must be finite, got {value!r}")
    return number


def positive(value: float, name: str, unit: str = "") -> float:
    """``value`` as a float that is finite and > 0."""
    number = finite(value, name)
    if not number > 0:
        raise InvalidArgument(f"{name} must be > 0{unit}, got {value!r}")
    return number


def non_negative(value: float, name: str, unit: str = "") -> float:
    """``value`` as a float that is finite and ≥ 0."""
    number = finite(value, name)
    if not number >= 0:
        raise InvalidArgument(f"{name} must be >= 0{unit}, got {value!r}")
    return number


def in_unit_interval(value: float, name: str) -> float:
    """``value`` as a float in [0, 1]."""
    number = finite(value, name)
    if not 0.0 <= number <= 1.0:
        raise InvalidArgument(f"{name} must lie in [0, 1], got {value!r}")
    return number


def positive_int(value: int, name: str) -> int:
    """``value`` as an int ≥ 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidArgument(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


#: Share of the available memory one allocation planned from user input may take.
MEMORY_SHARE = 0.5


def available_memory() -> int:
    """Bytes this process can still allocate, roughly [B].

    The smaller of the kernel's ``MemAvailable`` (``/proc/meminfo``) and what the address-space
    and data limits (``ulimit -v``, ``ulimit -d``) leave above the current size; the limits
    alone where ``/proc`` is missing, and 2**62 when nothing is known.
    """
    import resource

    candidates: list[int] = []
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    candidates.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    used = _current_size()
    for limit in (resource.RLIMIT_AS, getattr(resource, "RLIMIT_DATA", resource.RLIMIT_AS)):
        try:
            soft, _ = resource.getrlimit(limit)
        except (OSError, ValueError):
            continue
        if soft != resource.RLIM_INFINITY and soft > 0:
            candidates.append(max(0, soft - used))
    return min(candidates) if candidates else 2**62


def _current_size() -> int:
    """This process's virtual size [B] (0 where ``/proc/self/statm`` is missing)."""
    import os

    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            return int(handle.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        return 0


def check_memory(need: float, what: str, fix: str) -> None:
    """Refuse, before any work, what would need more than :data:`MEMORY_SHARE` of the free memory.

    Args:
        need: Estimated bytes [B].
        what: What needs them, e.g. ``"--steps 1000000000 (N+1 rows of θ, x, e)"``.
        fix: How to ask for less, e.g. ``"give fewer --steps"``.

    Raises:
        InvalidArgument: With the estimate and what is available.
    """
    budget = MEMORY_SHARE * available_memory()
    if not need <= budget:  # also refuses a NaN estimate
        raise InvalidArgument(
            f"{what} needs about {_bytes_text(need)} of memory, more than the {_bytes_text(budget)} this run may "
            f"take ({MEMORY_SHARE:.0%} of the {_bytes_text(budget / MEMORY_SHARE)} available); {fix}"
        )


def _bytes_text(count: float) -> str:
    """``count`` bytes as e.g. ``'6.1 GB'``."""
    if not math.isfinite(count):
        return "unbounded"
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(count) < 1000 or unit == "PB":
            return f"{count:.3g} {unit}" if unit != "B" else f"{count:.0f} B"
        count /= 1000
    return f"{count:.3g} PB"  # pragma: no cover


def bounded_int(value: object, name: str, low: int, high: int) -> int:
    """``value`` as an int in ``[low, high]`` (e.g. what a C++ ``int`` can hold).

    Raises:
        InvalidArgument: If it is not an integer, or out of range.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgument(f"{name} must be an integer, got {value!r}")
    if int(value) < low:
        raise InvalidArgument(f"{name} must be an integer >= {low}, got {value!r}")
    if int(value) > high:
        raise InvalidArgument(f"{name} must be an integer <= {high}, got {value!r}")
    return int(value)


#: Bytes a run keeps per step, per stored number (θ, x, e, the path, per-step records, copies).
BYTES_PER_STEP_VALUE = 8 * 3  # [B]: float64, about three copies (path, result, core or save buffers)


def check_run_size(steps: object, nq: int, width: int, *, option: str = "--steps") -> int:
    """``steps`` (N) as an int ≥ 1 whose run fits in memory, checked before anything is allocated.

    Args:
        steps: N, the number of steps.
        nq: Configuration size.
        width: Task value size plus task dimension (the path and error columns).
        option: How the caller names N in messages.

    Raises:
        InvalidArgument: If N is not an integer ≥ 1, or its arrays would not fit (with the estimate).
    """
    count = positive_int(steps, f"{option} (N)")  # type: ignore[arg-type]
    per_step = BYTES_PER_STEP_VALUE * (nq + 2 * width + 10)
    check_memory(float(count + 1) * per_step, f"{option} {count} ({per_step} B per step)",
                 f"give fewer {option}, or cut the path into shorter runs")
    return count
