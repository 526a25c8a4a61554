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
