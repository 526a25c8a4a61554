"""Files written whole or not at all (temporary file + rename), and JSON for NumPy values."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from clik_pin.exceptions import OutputError


def atomic_write(target: Path, write: Any, *, overwrite: bool = False) -> Path:
    """Call ``write(handle)`` on a temporary file next to ``target``, then rename it.

    Nothing is left at ``target`` unless the write completed.

    Raises:
        OutputError: If ``target`` exists and ``overwrite`` is false, or the folder cannot
            be written.
    """
    target = Path(target)
    if target.exists() and not overwrite:
        raise OutputError(f"{str(target)!r} exists; pass overwrite=True to replace it")
    folder = target.parent if str(target.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        descriptor, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as error:
        raise OutputError(
            f"cannot write to folder {str(folder)!r}: {error.strerror}; choose a writable folder"
        ) from None
    try:
        with os.fdopen(descriptor, "wb") as handle:
            write(handle)
        os.chmod(temporary, _default_file_mode())  # mkstemp creates 0600; give a normal file's mode
        os.replace(temporary, target)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise OutputError(
            f"cannot write {str(target)!r}: {error.strerror or error}; choose another file or folder"
        ) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target


def _default_file_mode() -> int:
    """0o666 minus the process umask: the mode ``open()`` would give a new file."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def json_default(value: Any) -> Any:
    """JSON for NumPy scalars and arrays that end up in ``params`` or ``meta``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):  # a result's read-only params and meta
        return dict(value)
    raise TypeError(f"{type(value).__name__} is not JSON serializable")



def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) atomically to ``path``, replacing it.

    Raises:
        OutputError: If the folder cannot be written.
    """
    data = text.encode()
    return atomic_write(Path(path), lambda handle: handle.write(data), overwrite=True)


def finite_json(value: Any) -> Any:
    """``value`` for strict JSON: non-finite floats become ``None`` (in dicts, lists, tuples too)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {key: finite_json(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(item) for item in value]
    return value


def write_json(path: str | os.PathLike[str], value: Any) -> Path:
    """Write ``value`` as indented strict JSON (non-finite floats as ``null``) atomically.

    Raises:
        OutputError: If the folder cannot be written.
    """
    text = json.dumps(finite_json(value), indent=2, allow_nan=False, default=json_default)
    return write_text(path, text + "\n")
