"""Pinocchio's own types wherever a pose, rotation or twist goes in, and out again.

Task values are stored as arrays (a pose as (x, y, z, qx, qy, qz, qw), an orientation as the
quaternion (qx, qy, qz, qw), see :mod:`clik_pin.tasks.pose`); these functions accept what a
Pinocchio user has at hand and give that array form:

- a pose: ``pin.SE3``, a 4×4 homogeneous matrix, or a (position, rotation) pair whose
  rotation is any of the forms below;
- a rotation: ``pin.Quaternion``, a 3×3 rotation matrix, or a (4,) quaternion (x, y, z, w);
- a task velocity of a pose task: ``pin.Motion`` (linear [m/s], angular [rad/s]).

Conversions go through ``pin.SE3ToXYZQUAT`` and ``pin.Quaternion``, so an input and its
array form give the same trajectory to round-off.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument

#: A rotation matrix may be off orthonormal by this much (Frobenius norm of RᵀR − I).
ROTATION_TOLERANCE = 1e-6  # [-]

#: What each stored value size holds, for messages.
_VALUE_NAMES = {
    7: "a pose (pin.SE3, a 4×4 matrix or x, y, z, qx, qy, qz, qw)",
    4: "a rotation (pin.Quaternion, a 3×3 matrix or qx, qy, qz, qw)",
}


def rotation_to_quaternion_array(rotation: Any, name: str = "rotation") -> NDArray[np.float64]:
    """(qx, qy, qz, qw), shape (4,), unit, qw ≥ 0, of a ``pin.Quaternion``, 3×3 rotation matrix or (4,) quaternion.

    Raises:
        InvalidArgument: If ``rotation`` is none of these, or a matrix that is not a rotation.
    """
    if isinstance(rotation, pin.Quaternion):
        coeffs = np.array(rotation.coeffs(), dtype=float)
    else:
        array = np.asarray(rotation, dtype=float)
        if array.shape == (3, 3):
            orthonormal = np.linalg.norm(array.T @ array - np.eye(3)) <= ROTATION_TOLERANCE
            if not (np.all(np.isfinite(array)) and orthonormal and np.linalg.det(array) > 0):
                raise InvalidArgument(f"{name} is a 3×3 matrix but not a rotation (RᵀR = I, det R = 1 needed)")
            coeffs = np.array(pin.Quaternion(array).coeffs(), dtype=float)
        elif array.shape == (4,):
            coeffs = array.copy()
        else:
            raise InvalidArgument(
                f"{name} must be a pin.Quaternion, a 3×3 rotation matrix or a quaternion (qx, qy, qz, qw), "
                f"got shape {array.shape}"
            )
    norm = float(np.linalg.norm(coeffs))
    if not (np.isfinite(norm) and norm > 0):
        raise InvalidArgument(f"{name} is not a valid quaternion (norm {norm:g})")
    coeffs = coeffs / norm
    return -coeffs if coeffs[3] < 0 else coeffs


def check_unit_quaternions(quaternions: NDArray[np.float64], name: str = "x_d") -> None:
    """Refuse quaternions (qx, qy, qz, qw), shape (n, 4), that are not a rotation's: |‖q‖ − 1| > ROTATION_TOLERANCE.

    Raises:
        InvalidArgument: Naming the first such row and its norm (a zero or non-finite quaternion included).
    """
    norms = np.linalg.norm(quaternions, axis=1)
    bad = np.flatnonzero(~(np.abs(norms - 1.0) <= ROTATION_TOLERANCE))
    if bad.size:
        row = int(bad[0])
        where = f" (row {row})" if quaternions.shape[0] > 1 else ""
        if not np.all(np.isfinite(quaternions[row])):
            raise InvalidArgument(f"{name} must be finite; its quaternion{where} is {quaternions[row].tolist()}")
        raise InvalidArgument(
            f"{name}'s quaternion (qx, qy, qz, qw){where} is {quaternions[row].tolist()}, of norm {norms[row]:.6g}: "
            f"a rotation's has norm 1 (within {ROTATION_TOLERANCE:g}); normalize it, or give a pin.SE3 or "
            "pin.Quaternion"
        )


def pose_array(pose: Any, name: str = "pose") -> NDArray[np.float64]:
    """(x, y, z, qx, qy, qz, qw), shape (7,), of a pose in any form of the module docstring.

    Accepts ``pin.SE3``, a 4×4 homogeneous matrix, a (position, rotation) pair or a (7,) array.

    Raises:
        InvalidArgument: If ``pose`` is none of these.
    """
    if isinstance(pose, pin.SE3):
        position = np.array(pose.translation, dtype=float)
        return np.concatenate([position, rotation_to_quaternion_array(pose.rotation, name)])
    if isinstance(pose, tuple) and len(pose) == 2:
        position = np.asarray(pose[0], dtype=float)
        if position.shape != (3,):
            raise InvalidArgument(f"the position of {name} must have shape (3,), got {position.shape}")
        return np.concatenate([position, rotation_to_quaternion_array(pose[1], f"the rotation of {name}")])
    array = np.asarray(pose, dtype=float)
    if array.shape == (4, 4):
        if not np.allclose(array[3], [0.0, 0.0, 0.0, 1.0]):
            raise InvalidArgument(f"{name} is a 4×4 matrix but not homogeneous (last row must be 0 0 0 1)")
        return np.concatenate([array[:3, 3], rotation_to_quaternion_array(array[:3, :3], name)])
    return array


def task_value(value: Any, value_size: int, name: str = "x_d") -> NDArray[np.float64]:
    """The stored array form of a task value of ``value_size`` (7: pose, 4: orientation).

    Pinocchio types are converted (module docstring); arrays pass through unchanged, and a
    value of the wrong kind is refused with a message naming what the task takes.

    Raises:
        InvalidArgument: For a value the task cannot take.
    """
    if value_size == 7:
        converted = pose_array(value, name)
    elif value_size == 4 and (isinstance(value, pin.Quaternion) or np.shape(value) == (3, 3)):
        converted = rotation_to_quaternion_array(value, name)
    elif isinstance(value, (pin.SE3, pin.Quaternion)):
        position_task = isinstance(value, pin.SE3) and value_size == 3
        hint = "; pass placement.translation for a position task" if position_task else ""
        raise InvalidArgument(
            f"{name} is a {type(value).__name__}, but this task takes values of shape ({value_size},){hint}"
        )
    else:
        converted = np.asarray(value, dtype=float)
    if converted.shape != (value_size,):
        kind = _VALUE_NAMES.get(value_size, f"an array of shape ({value_size},)")
        raise InvalidArgument(f"{name} must be {kind}, got shape {np.shape(value)}")
    return converted


def task_velocity(value: Any, dim: int, name: str = "dx_d") -> NDArray[np.float64]:
    """The array form of a task velocity: ``pin.Motion`` becomes (linear, angular), shape (6,).

    Raises:
        InvalidArgument: For a ``pin.Motion`` given to a task that is not 6-dimensional.
    """
    if isinstance(value, pin.Motion):
        if dim != 6:
            raise InvalidArgument(f"{name} is a pin.Motion (6 values), but this task's velocity has {dim}")
        return np.array(value.vector, dtype=float)
    return np.asarray(value, dtype=float)


def task_values(values: Any, value_size: int, name: str = "x_d") -> NDArray[np.float64]:
    """Rows of task values, shape (N+1, value_size): a sequence of Pinocchio types or an array.

    Raises:
        InvalidArgument: For items the task cannot take.
    """
    if isinstance(values, np.ndarray) and values.ndim == 2 and values.shape[1] == value_size:
        return values
    if isinstance(values, Sequence) and not isinstance(values, str) and len(values) and _is_pinocchio(values[0]):
        return np.array([task_value(item, value_size, f"{name}[{k}]") for k, item in enumerate(values)])
    array = np.asarray(values, dtype=float)
    if array.ndim == 3 and array.shape[1:] in ((4, 4), (3, 3)):
        return np.array([task_value(item, value_size, f"{name}[{k}]") for k, item in enumerate(array)])
    return array


def _is_pinocchio(value: Any) -> bool:
    return isinstance(value, (pin.SE3, pin.Quaternion)) or (isinstance(value, tuple) and len(value) == 2)


def placements_of(x: NDArray[np.float64], kind: str | None = None) -> list[pin.SE3]:
    """``pin.SE3`` of each row of stored pose values, shape (K+1, 7).

    Raises:
        InvalidArgument: If the rows are not poses (7 values) or ``kind`` names another task.
    """
    if x.ndim != 2 or x.shape[1] != 7 or (kind is not None and kind != "pose"):
        raise InvalidArgument(
            f"frame placements need a pose task's values (7 per step), this result has a {kind or 'non-pose'} task "
            f"with {x.shape[-1]} values per step; run with task='pose'"
        )
    placements = []
    for row in x:
        value = np.array(row, dtype=float)
        value[3:] /= np.linalg.norm(value[3:])
        placements.append(pin.XYZQUATToSE3(value))
    return placements
