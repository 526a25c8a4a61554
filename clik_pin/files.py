"""Files written whole or not at all (temporary file + rename), one writer per file, JSON for NumPy values."""

from __future__ import annotations

import json
import math
import os
import socket
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from clik_pin.exceptions import OutputError

#: A lock file younger than this without a pid in it belongs to a run that is starting [s].
FRESH_LOCK_SECONDS = 5.0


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
        if overwrite:
            os.replace(temporary, target)
        else:  # link fails if another process made `target` meanwhile: never replace what it wrote
            try:
                os.link(temporary, target)
            except FileExistsError:
                Path(temporary).unlink(missing_ok=True)
                raise OutputError(
                    f"{str(target)!r} was written by another process while this one ran; kept it. Choose another "
                    "file, or pass overwrite=True to replace it"
                ) from None
            except OSError:  # a file system without hard links: the check above is all we can do
                os.replace(temporary, target)
            else:
                Path(temporary).unlink(missing_ok=True)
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


@contextmanager
def exclusive(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold ``<target>.lock`` for the block: one writer per output file.

    The lock file is created with ``O_EXCL`` and holds ``pid@host`` of its writer. A lock whose
    writer no longer runs on this host (a crashed or killed run) is stale: it is taken over, so
    a crash never leaves an output stuck. The lock is removed when the block ends.

    Raises:
        OutputError: If another running process holds the lock, or it cannot be created.
    """
    path = Path(target)
    lock = path.with_name(path.name + ".lock")
    me = f"{os.getpid()}@{socket.gethostname()}"
    for _ in range(3):  # a stale lock is removed and taken again; a third loss means a live writer
        try:
            lock.parent.mkdir(parents=True, exist_ok=True)
            descriptor = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = _lock_owner(lock)
            if owner is None and _age(lock) < FRESH_LOCK_SECONDS:  # just made, its pid not written yet
                owner = (-1, "a starting run")
            if owner is not None and (owner[0] == -1 or _alive(owner)):
                raise OutputError(
                    f"{str(path)!r} is being written by another run (pid {owner[0]} on {owner[1]}, lock "
                    f"{str(lock)!r}); wait for it to finish, or choose another output"
                ) from None
            lock.unlink(missing_ok=True)  # stale: its writer is gone
            continue
        except OSError as error:
            raise OutputError(
                f"cannot create the lock file {str(lock)!r}: {error.strerror}; choose a writable folder"
            ) from None
        with os.fdopen(descriptor, "w") as handle:
            handle.write(me + "\n")
        break
    else:
        raise OutputError(f"cannot take the lock {str(lock)!r} (another run keeps taking it); try again")
    try:
        yield path
    finally:
        if _lock_owner(lock) == (os.getpid(), socket.gethostname()):
            lock.unlink(missing_ok=True)


def _age(path: Path) -> float:
    """Seconds since ``path`` was last modified (infinite if it is gone)."""
    try:
        return time.time() - path.stat().st_mtime
    except OSError:
        return math.inf


def _lock_owner(lock: Path) -> tuple[int, str] | None:
    """``(pid, host)`` written in a lock file, or ``None`` if it is unreadable (taken as stale)."""
    try:
        pid, _, host = lock.read_text(encoding="utf-8").strip().partition("@")
        return int(pid), host
    except (OSError, ValueError, UnicodeDecodeError):
        return None


def _alive(owner: tuple[int, str]) -> bool:
    """Whether the lock's writer runs (another host's writer is assumed to)."""
    pid, host = owner
    if host != socket.gethostname():
        return True
    if pid == os.getpid():
        return True  # this process holds it already (a second writer in the same process)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # runs, as another user
    except (OSError, OverflowError):
        return False
    return True
