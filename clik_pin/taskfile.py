"""Task files: several frames tracked at once, described in TOML (``clik-pin run --tasks tasks.toml``).

A task file is a TOML document (read with the standard library's :mod:`tomllib`) with two
optional top-level keys and one ``[[task]]`` table per task of the stack::

    robot = "talos"            # the robot the file is for (a name or a URDF path)
    free_base = true           # let a floating base move (not given: None, the caller decides)
    q0 = [...]                 # the start configuration, model.nq values (not given: the robot's default)

    [[task]]
    name = "left_foot"         # default "<kind>:<frame>" ("com" for the centre of mass)
    kind = "pose"
    frame = "left_sole_link"
    weight = 1.0               # > 0, within its level
    level = 1                  # 1 is the highest priority
    hold = true                # the target: hold, offset/rotation, or position/rpy

Every key is checked here, before any robot is loaded: :func:`load_task_file` reads a file,
:func:`parse_task_document` checks a document already parsed, and :meth:`TaskFile.check`
checks the frames against a Pinocchio model once it is loaded. Every refusal is a
:class:`TaskFileError` whose one-line message names the file, the ``[[task]]`` table (1-based,
with the task's name) and the key, and says what would be right. The format, with examples, is
in docs/task-files.md.

This module only reads and checks: it builds no task and imports nothing of the task stack.
Units: translations [m], angles [rad] (unlike the CLI's ``--rotate-deg``).
"""

from __future__ import annotations

import difflib
import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from clik_pin.exceptions import FrameNotFound, InvalidArgument
from clik_pin.robot import resolve_frame
from clik_pin.tasks import STACK_ONLY_KINDS, TASKS, Task

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser from PyPI (a dependency there only, see pyproject.toml)
    import tomli as tomllib

#: Task kinds a file may name, in the order the messages list them.
KINDS = (
    "position", "orientation", "pose", "planar-position", "planar-pose", "com", "relative-position",
    "relative-pose",
)
#: Kinds whose target is frame ``frame`` relative to frame ``relative_to``.
RELATIVE_KINDS = ("relative-position", "relative-pose")
#: Kinds on a planar xy-motion: their translations have no z and their rotations turn about world z only.
PLANAR_KINDS = ("planar-position", "planar-pose")
#: The kind without a frame.
COM = "com"

#: Keys of the top level, and of one ``[[task]]`` table, in the order the messages list them.
TOP_KEYS = ("robot", "free_base", "q0", "task")
TASK_KEYS = (
    "name", "kind", "frame", "relative_to", "weight", "level", "mask", "hold", "offset", "rotation",
    "position", "rpy",
)
#: The target keys, by form.
OFFSET_KEYS = ("offset", "rotation")
WORLD_KEYS = ("position", "rpy")
#: Which part of a pose each target key sets.
KEY_PART = {"offset": "position", "rotation": "rotation", "position": "position", "rpy": "rotation"}

#: Defaults of a task's weight and level.
DEFAULT_WEIGHT = 1.0
DEFAULT_LEVEL = 1

_Vector3 = tuple[float, float, float]
#: Builds the error of one table: ``fail(key, message)``.
_Fail = Callable[[str | None, str], "TaskFileError"]


class TaskFileError(InvalidArgument):
    """A task file is missing, not TOML, or holds a key or value that is not right (exit code 2).

    Attributes:
        source: The file (as given) or the document's source name.
        table: The 1-based index of the ``[[task]]`` table at fault, or ``None`` for the file or its top level.
        key: The key at fault, or ``None``.
    """

    def __init__(self, message: str, source: str, table: int | None = None, key: str | None = None) -> None:
        self.source = source
        self.table = table
        self.key = key
        super().__init__(message)

    def __reduce__(self) -> tuple[type[TaskFileError], tuple[str, str, int | None, str | None]]:
        """Pickle with every attribute (a process pool sends errors back to the parent)."""
        return (type(self), (str(self), self.source, self.table, self.key))


@dataclass(frozen=True)
class Hold:
    """Keep the task's value where it is at the start of the run."""


@dataclass(frozen=True)
class Offset:
    """Move the task's value from where it starts.

    The rotation R_off = R_z(rz)·R_y(ry)·R_x(rx) turns the frame about its own origin
    (R_target = R_off·R_start), as :func:`clik_pin.paths.offset_target` does.

    Attributes:
        translation: (dx, dy, dz) [m] along the world axes; for the relative kinds along the axes of
            the frame ``relative_to``; planar kinds have dz = 0.
        rotation: (rx, ry, rz) [rad] about the same axes; planar-pose has rx = ry = 0.
    """

    translation: _Vector3 = (0.0, 0.0, 0.0)
    rotation: _Vector3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class WorldPose:
    """A world target: the parts of a pose the task holds, the others ``None``.

    Attributes:
        position: World (x, y, z) of the frame origin (or of the centre of mass) [m], or ``None``;
            planar kinds have z = 0 (ignored).
        rpy: World roll-pitch-yaw (rx, ry, rz) [rad], R = R_z(rz)·R_y(ry)·R_x(rx)
            (``pin.rpy.rpyToMatrix``), or ``None``; planar-pose has rx = ry = 0.
    """

    position: _Vector3 | None = None
    rpy: _Vector3 | None = None


Target = Hold | Offset | WorldPose


@dataclass(frozen=True)
class TaskEntry:
    """One ``[[task]]`` table, checked, with its defaults filled in.

    Attributes:
        name: The task's name (unique in its file); default ``"<kind>:<frame>"``, ``"com"`` for com.
        kind: One of :data:`KINDS`.
        frame: The frame's name, ``None`` for com.
        relative_to: The reference frame of a relative kind, else ``None``.
        target: :class:`Hold`, :class:`Offset` or :class:`WorldPose`.
        weight: Weight within the task's level (> 0, default 1.0).
        level: Priority level (1 is the highest, default 1).
        mask: Which task axes to track, one bool per axis (:func:`kind_dim` of them), or ``None`` for all.
        table: The 1-based index of its ``[[task]]`` table in the file.
    """

    name: str
    kind: str
    frame: str | None
    relative_to: str | None
    target: Target
    weight: float
    level: int
    mask: tuple[bool, ...] | None
    table: int


@dataclass(frozen=True)
class TaskFile:
    """A checked task file.

    Attributes:
        path: The file as given to :func:`load_task_file` (or the document's source name).
        tasks: The tasks in the order of their ``[[task]]`` tables.
        robot: The robot the file names (a robot name or a URDF path, as written), or ``None``.
        free_base: Whether a floating base may move, or ``None`` when the file does not say.
        q0: The start configuration θ[0], ``model.nq`` values [rad, m] as Pinocchio stores them
            (quaternions, (cos, sin) pairs), or ``None`` for the robot's default start.
        text: The TOML text it was read from (a study's problem carries it to its workers); empty
            when it was built from a parsed document.
    """

    path: str
    tasks: tuple[TaskEntry, ...]
    robot: str | None = None
    free_base: bool | None = None
    q0: tuple[float, ...] | None = None
    text: str = field(default="", compare=False)  # provenance, not content: equal files compare equal

    def levels(self) -> tuple[int, ...]:
        """The distinct priority levels of the tasks, sorted (highest priority first)."""
        return tuple(sorted({task.level for task in self.tasks}))

    def check(self, model: Any) -> None:  # noqa: ANN401 - pin.Model, not imported here
        """Check that every ``frame`` and ``relative_to`` is a frame of ``model``, and ``q0``'s length.

        Args:
            model: The ``pin.Model`` the tasks will run on.

        Raises:
            TaskFileError: For the first frame ``model`` does not have (the message names the
                file, the table and the key, and lists the model's frames), or a ``q0`` that does
                not have ``model.nq`` values.
        """
        robot = f" {model.name!r}" if getattr(model, "name", "") else ""
        if self.q0 is not None and len(self.q0) != model.nq:
            raise TaskFileError(
                f"{self.path}: q0 has {len(self.q0)} values but the model{robot} has nq = {model.nq}; give "
                "nq values (the joints in the model's order), or remove q0 to start from the robot's default posture",
                self.path, key="q0",
            )
        for task in self.tasks:
            for key in ("frame", "relative_to"):
                frame = getattr(task, key)
                if frame is None:
                    continue
                try:
                    resolve_frame(model, frame)
                except FrameNotFound as error:
                    close = difflib.get_close_matches(frame, error.valid, n=1)
                    hint = f" (did you mean {close[0]!r}?)" if close else ""
                    raise TaskFileError(
                        f"{_where(self.path, task.table, task.name)}{key} = {frame!r} is not in the model"
                        f"{robot}{hint}; {error}",
                        self.path, task.table, key,
                    ) from None

    def to_document(self) -> dict[str, Any]:
        """The file as a TOML-shaped document with every default written out.

        :func:`parse_task_document` reads it back to an equal :class:`TaskFile`. Plain ``dict``,
        ``list``, ``str``, ``float``, ``int`` and ``bool`` values, so it also goes into a JSON header as it is.
        """
        document: dict[str, Any] = {}
        if self.robot is not None:
            document["robot"] = self.robot
        if self.free_base is not None:
            document["free_base"] = self.free_base
        if self.q0 is not None:
            document["q0"] = list(self.q0)
        document["task"] = [_entry_document(task) for task in self.tasks]
        return document


def kind_dim(kind: str) -> int:
    """The number of axes of a task of ``kind`` (the length of its mask).

    Raises:
        KeyError: If ``kind`` is not one of :data:`KINDS`.
    """
    return int(_kind_class(kind).dim)


def kind_pose_parts(kind: str) -> tuple[str, ...]:
    """The parts of a pose (``"position"``, ``"rotation"``) a task of ``kind`` holds.

    Raises:
        KeyError: If ``kind`` is not one of :data:`KINDS`.
    """
    return tuple(_kind_class(kind).pose_parts)


def _kind_class(kind: str) -> type[Task]:
    """The task class of ``kind``: a stack-only kind's or a registered one's (KeyError for neither)."""
    return STACK_ONLY_KINDS[kind] if kind in STACK_ONLY_KINDS else TASKS[kind]


def load_task_file(path: str | Path) -> TaskFile:
    """Read and check the task file at ``path``.

    Args:
        path: The TOML file; messages name it as given.

    Returns:
        The checked file (its frames are checked against a model by :meth:`TaskFile.check`).

    Raises:
        TaskFileError: If the file is missing, a folder, unreadable, not UTF-8, not TOML (the
            message gives tomllib's line and column), or if any key or value is not right.
    """
    source = str(path)
    file = Path(path).expanduser()
    if file.is_dir():
        raise TaskFileError(f"{source}: is a folder; give the path of a TOML task file (docs/task-files.md)", source)
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise TaskFileError(
            f"{source}: no such file; give the path of a TOML task file (examples in examples/tasks/)", source
        ) from None
    except OSError as error:
        raise TaskFileError(f"{source}: cannot be read ({error.strerror or error}); check its path and rights",
                            source) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        raise TaskFileError(f"{source}: not UTF-8 text (line {line}); save the task file as UTF-8", source) from None
    return parse_task_text(text, source)


def parse_task_text(text: str, source: str = "<string>") -> TaskFile:
    """Parse and check the TOML text of a task file.

    Args:
        text: The TOML document.
        source: The name messages give the document (a file name).

    Raises:
        TaskFileError: If ``text`` is not TOML (with tomllib's line and column) or its content is not right.
    """
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise TaskFileError(
            f"{source}: not TOML ({_toml_position(error, text)}); fix the syntax there", source
        ) from None
    return replace(parse_task_document(document, source), text=text)


def parse_task_document(document: Mapping[str, Any], source: str) -> TaskFile:
    """Check a parsed task-file document and fill in its defaults.

    Args:
        document: The document as :func:`tomllib.loads` returns it (or :meth:`TaskFile.to_document`).
        source: The file name (or source name) messages give.

    Returns:
        The checked file.

    Raises:
        TaskFileError: For an unknown top-level key, a ``robot``, ``free_base`` or ``q0`` of the
            wrong type, no ``[[task]]`` table, any bad key or value of a table, or two tasks of one name.
    """
    if not isinstance(document, Mapping):
        raise TaskFileError(f"{source}: a task file is a TOML table of keys, got {type(document).__name__}", source)
    _refuse_unknown(document, TOP_KEYS, f"{source}: ", "a task file takes", source, None)
    robot = document.get("robot")
    if robot is not None and not (isinstance(robot, str) and robot.strip()):
        raise TaskFileError(
            f"{source}: robot must be a robot name or a URDF path in quotes, got {_show(robot)}", source, key="robot"
        )
    free_base = document.get("free_base")
    if free_base is not None and not isinstance(free_base, bool):
        raise TaskFileError(
            f"{source}: free_base must be true or false, got {_show(free_base)}", source, key="free_base"
        )
    q0 = document.get("q0")
    if q0 is not None:
        if not (isinstance(q0, list) and q0 and all(_is_number(entry) for entry in q0)):
            raise TaskFileError(
                f"{source}: q0 must be a list of numbers (model.nq values [rad, m]), got {_show(q0)}", source, key="q0"
            )
        if not all(_is_finite(entry) for entry in q0):
            raise TaskFileError(f"{source}: q0 must be finite numbers, got {_show(q0)}", source, key="q0")
        q0 = tuple(float(entry) for entry in q0)
    tables = document.get("task")
    if tables is None or (isinstance(tables, list) and not tables):
        raise TaskFileError(
            f"{source}: no [[task]] table; add one [[task]] table per task (kind, frame and target, "
            "see docs/task-files.md)", source, key="task",
        )
    if isinstance(tables, Mapping):
        raise TaskFileError(
            f"{source}: task is a single [task] table; write [[task]] (double brackets), one per task",
            source, key="task",
        )
    if not isinstance(tables, list) or not all(isinstance(table, Mapping) for table in tables):
        raise TaskFileError(
            f"{source}: task must be [[task]] tables (double brackets), one per task, got {_show(tables)}",
            source, key="task",
        )
    tasks: list[TaskEntry] = []
    names: dict[str, int] = {}
    for index, table in enumerate(tables, start=1):
        entry = _parse_task(table, source, index)
        if entry.name in names:
            raise TaskFileError(
                f"{_where(source, index, entry.name)}name {entry.name!r} is already the name of [[task]] "
                f"{names[entry.name]}; give each task its own name = \"...\"", source, index, "name",
            )
        names[entry.name] = index
        tasks.append(entry)
    return TaskFile(path=source, tasks=tuple(tasks), robot=robot, free_base=free_base, q0=q0)


# --- one [[task]] table ---------------------------------------------------------------------------


def _parse_task(table: Mapping[str, Any], source: str, index: int) -> TaskEntry:
    """Check one ``[[task]]`` table (1-based ``index``) and fill in its defaults."""
    where = _where(source, index, _label(table))

    def fail(key: str | None, message: str) -> TaskFileError:
        return TaskFileError(f"{where}{message}", source, index, key)

    _refuse_unknown(table, TASK_KEYS, where, "a task takes", source, index)
    kind = table.get("kind")
    if kind is None:
        raise fail("kind", f"kind is missing; give kind = one of {', '.join(KINDS)}")
    if kind not in KINDS:
        close = difflib.get_close_matches(str(kind), KINDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise fail("kind", f"unknown kind {_show(kind)}{hint}; valid kinds: {', '.join(KINDS)}")
    frame = _frame(table, "frame", fail)
    relative_to = _frame(table, "relative_to", fail)
    if kind == COM:
        if frame is not None:
            raise fail("frame", "the com task is the robot's centre of mass and takes no frame; remove frame")
    elif frame is None:
        raise fail("frame", f"frame is missing; a {kind} task needs frame = \"<frame name>\"")
    if kind in RELATIVE_KINDS:
        if relative_to is None:
            raise fail("relative_to", f"relative_to is missing; a {kind} task needs relative_to = \"<frame name>\"")
        if relative_to == frame:
            raise fail("relative_to", f"relative_to is the task's own frame {frame!r}; give another frame")
    elif relative_to is not None:
        relative = "relative-pose" if "rotation" in kind_pose_parts(kind) else "relative-position"
        raise fail("relative_to", f"a {kind} task takes no relative_to; remove it, or use kind = \"{relative}\"")
    name = table.get("name")
    if name is None:
        name = COM if kind == COM else f"{kind}:{frame}"
    elif not (isinstance(name, str) and name.strip()):
        raise fail("name", f"name must be a non-empty string, got {_show(name)}")
    weight = table.get("weight", DEFAULT_WEIGHT)
    if not (_is_finite(weight) and weight > 0):
        raise fail("weight", f"weight must be a finite number > 0, got {_show(weight)}")
    level = table.get("level", DEFAULT_LEVEL)
    if not (isinstance(level, int) and not isinstance(level, bool) and level >= 1):
        raise fail("level", f"level must be an integer >= 1 (1 is the highest priority), got {_show(level)}")
    mask = _mask(table.get("mask"), kind, fail)
    target = _target(table, kind, fail)
    return TaskEntry(
        name=name, kind=kind, frame=frame, relative_to=relative_to, target=target, weight=float(weight),
        level=level, mask=mask, table=index,
    )


def _frame(table: Mapping[str, Any], key: str, fail: _Fail) -> str | None:
    """The frame name under ``key``, or ``None`` when absent."""
    value = table.get(key)
    if value is not None and not (isinstance(value, str) and value):
        raise fail(key, f"{key} must be a frame name in quotes, got {_show(value)}")
    return value


def _mask(value: Any, kind: str, fail: _Fail) -> tuple[bool, ...] | None:
    """The mask as a tuple of bools, or ``None`` when absent."""
    if value is None:
        return None
    dim = kind_dim(kind)
    example = ", ".join(["1"] * dim)
    if not (isinstance(value, list) and len(value) == dim):
        raise fail("mask", f"mask must be {dim} entries of 0/1 for a {kind} task (one per axis, e.g. "
                           f"[{example}]), got {_show(value)}")
    if not all(isinstance(entry, bool) or (isinstance(entry, int) and entry in (0, 1)) for entry in value):
        raise fail("mask", f"mask entries must be 0/1 or true/false, got {_show(value)}")
    if not any(value):
        raise fail("mask", f"mask {_show(value)} selects no axis; set at least one entry to 1 (or remove the task)")
    return tuple(bool(entry) for entry in value)


def _target(table: Mapping[str, Any], kind: str, fail: _Fail) -> Target:
    """The target form of a table: hold (also when no target key is given), an offset, or a world pose."""
    given = [key for key in ("hold", *OFFSET_KEYS, *WORLD_KEYS) if key in table]
    forms = {"hold" if key == "hold" else "offset" if key in OFFSET_KEYS else "world" for key in given}
    if len(forms) > 1:
        first, second = given[0], next(key for key in given if _form(key) != _form(given[0]))
        raise fail(second, f"{first} and {second} are two target forms; give one: hold = true, offset/rotation "
                           "(a move from the start) or position/rpy (a world target)")
    if not given:
        return Hold()
    if "hold" in table:
        hold = table["hold"]
        if not isinstance(hold, bool):
            raise fail("hold", f"hold must be true or false, got {_show(hold)}")
        if not hold:
            raise fail("hold", "hold = false gives no target; give offset/rotation or position/rpy instead "
                               "(a task with no target key holds)")
        return Hold()
    parts = kind_pose_parts(kind)
    for key in given:
        if KEY_PART[key] not in parts:
            raise fail(key, _wrong_part(kind, key))
    if forms == {"world"} and kind in RELATIVE_KINDS:
        raise fail(given[0], f"a {kind} task has no world target; give offset/rotation (in the axes of the "
                             "frame relative_to) or hold = true")
    vectors = {key: _vector(table[key], key, kind, fail) for key in given}
    if forms == {"offset"}:
        zero = (0.0, 0.0, 0.0)
        return Offset(translation=vectors.get("offset", zero), rotation=vectors.get("rotation", zero))
    for key in WORLD_KEYS:
        if KEY_PART[key] in parts and key not in vectors:
            other = next(iter(vectors))
            raise fail(key, f"{key} is missing: a {kind} world target needs {' and '.join(WORLD_KEYS)}; give "
                            f"{key} too, or move from the start with offset/rotation instead of {other}")
    return WorldPose(position=vectors.get("position"), rpy=vectors.get("rpy"))


def _form(key: str) -> str:
    return "hold" if key == "hold" else "offset" if key in OFFSET_KEYS else "world"


def _wrong_part(kind: str, key: str) -> str:
    """Why ``key`` does not fit a task of ``kind`` and what would."""
    if KEY_PART[key] == "rotation":
        better = "relative-pose" if kind in RELATIVE_KINDS else "planar-pose" if kind in PLANAR_KINDS else "pose"
        if kind == COM:
            return f"the com task has no orientation: remove {key}"
        return f"a {kind} task has no orientation: remove {key}, or use kind = \"{better}\""
    return f"a {kind} task does not move the frame's origin: remove {key}, or use kind = \"pose\""


def _vector(value: Any, key: str, kind: str, fail: _Fail) -> _Vector3:
    """Three finite numbers [m] or [rad] (two for a planar translation); axes a planar task ignores must be 0."""
    unit = "m" if KEY_PART[key] == "position" else "rad"
    planar_xy = kind in PLANAR_KINDS and KEY_PART[key] == "position"
    lengths = (2, 3) if planar_xy else (3,)
    shape = "[x, y] or [x, y, 0]" if planar_xy else "[x, y, z]" if unit == "m" else "[rx, ry, rz]"
    if not (isinstance(value, list) and len(value) in lengths and all(_is_number(entry) for entry in value)):
        raise fail(key, f"{key} must be {shape} (numbers, [{unit}]), got {_show(value)}")
    if not all(_is_finite(entry) for entry in value):
        raise fail(key, f"{key} must be finite numbers [{unit}], got {_show(value)}")
    numbers = [float(entry) for entry in value] + [0.0] * (3 - len(value))
    if planar_xy and numbers[2] != 0.0:
        raise fail(key, f"a {kind} task moves in the world xy-plane, so {key}'s z would be ignored: "
                        f"give [x, y], got {_show(value)}")
    if kind == "planar-pose" and unit == "rad" and (numbers[0] != 0.0 or numbers[1] != 0.0):
        raise fail(key, f"a planar-pose task turns about world z only, so {key}'s rx and ry would be ignored: "
                        f"give [0, 0, rz], got {_show(value)}")
    return (numbers[0], numbers[1], numbers[2])


# --- messages -------------------------------------------------------------------------------------


def _label(table: Mapping[str, Any]) -> str | None:
    """The name a table's messages give it: its name, else its default name when kind and frame read, else None."""
    name, kind, frame = table.get("name"), table.get("kind"), table.get("frame")
    if isinstance(name, str) and name.strip():
        return name
    if kind == COM:
        return COM
    if isinstance(kind, str) and isinstance(frame, str) and frame:
        return f"{kind}:{frame}"
    return None


def _where(source: str, index: int, name: str | None) -> str:
    """``"tasks.toml: [[task]] 2 ('left_foot'): "``."""
    return f"{source}: [[task]] {index}" + (f" ({name!r})" if name else "") + ": "


def _refuse_unknown(
    table: Mapping[str, Any], known: Sequence[str], where: str, takes: str, source: str, index: int | None
) -> None:
    """Refuse the first key of ``table`` not in ``known``, suggesting the closest known one."""
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TaskFileError(
                f"{where}unknown key {str(key)!r}{hint}; {takes} {', '.join(known)}", source, index, str(key)
            )


def _is_number(value: Any) -> bool:  # noqa: ANN401
    """A TOML integer or float, not a boolean."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_finite(value: Any) -> bool:  # noqa: ANN401
    """A TOML number that is a finite float (an integer too large for a float is not)."""
    try:
        return _is_number(value) and math.isfinite(float(value))
    except OverflowError:
        return False


def _show(value: Any) -> str:  # noqa: ANN401
    """A value as TOML would write it (``true``, ``"text"``, ``[1, 0]``, ``nan``), shortened."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    elif isinstance(value, list):
        text = "[" + ", ".join(_show(entry) for entry in value) + "]"
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{key} = {_show(entry)}" for key, entry in value.items()) + "}"
    else:
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _toml_position(error: tomllib.TOMLDecodeError, text: str) -> str:
    """The TOML parser's message as ``"line 4, column 7: Expected '=' ..."``.

    Python 3.11's ``TOMLDecodeError`` has no line attributes, so they are read from its message.
    """
    message = str(error)
    found = re.match(r"(?s)(.*?) \(at line (\d+), column (\d+)\)\s*$", message)
    if found:
        return f"line {found.group(2)}, column {found.group(3)}: {found.group(1)}"
    found = re.match(r"(?s)(.*?) \(at end of document\)\s*$", message)
    if found:
        lines = text.split("\n")
        return f"line {len(lines)}, column {len(lines[-1]) + 1}, the end of the file: {found.group(1)}"
    return message


def _entry_document(task: TaskEntry) -> dict[str, Any]:
    """One task as a ``[[task]]`` table with every default written out."""
    table: dict[str, Any] = {"name": task.name, "kind": task.kind}
    if task.frame is not None:
        table["frame"] = task.frame
    if task.relative_to is not None:
        table["relative_to"] = task.relative_to
    table["weight"] = task.weight
    table["level"] = task.level
    if task.mask is not None:
        table["mask"] = list(task.mask)
    parts = kind_pose_parts(task.kind)
    target = task.target
    if isinstance(target, Hold):
        table["hold"] = True
    elif isinstance(target, Offset):
        if "position" in parts:
            table["offset"] = list(target.translation)
        if "rotation" in parts:
            table["rotation"] = list(target.rotation)
    else:
        if target.position is not None:
            table["position"] = list(target.position)
        if target.rpy is not None:
            table["rpy"] = list(target.rpy)
    return table


__all__ = [
    "KINDS",
    "Hold",
    "Offset",
    "TaskEntry",
    "TaskFile",
    "TaskFileError",
    "WorldPose",
    "kind_dim",
    "kind_pose_parts",
    "load_task_file",
    "parse_task_document",
    "parse_task_text",
]
