"""Task files (clik_pin.taskfile): every key's checks and messages, defaults, target forms, the examples."""

from __future__ import annotations

import math
import pickle
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from clik_pin.exceptions import InvalidArgument
from clik_pin.robot import load_robot
from clik_pin.taskfile import (
    KINDS,
    TASK_KEYS,
    Hold,
    Offset,
    TaskEntry,
    TaskFileError,
    WorldPose,
    kind_dim,
    load_task_file,
    parse_task_document,
    parse_task_text,
)
from clik_pin.tasks import STACK_ONLY_KINDS, TASKS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "tasks"
#: Axis counts of every kind, as the brief and docs/task-files.md state them (independent of the code's table).
DIMS = {
    "position": 3, "orientation": 3, "pose": 6, "planar-position": 2, "planar-pose": 3, "com": 3,
    "relative-position": 3, "relative-pose": 6,
}


@lru_cache(maxsize=None)
def model_of(name: str) -> pin.Model:
    return load_robot(name).model


def write(tmp_path: Path, text: str, name: str = "tasks.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def one_task(body: str, head: str = "") -> str:
    """A file with one [[task]] table holding ``body``."""
    return f"{head}\n[[task]]\n{body}\n"


def refused(text: str, match: str, tmp_path: Path | None = None) -> TaskFileError:
    """Parse ``text`` as tasks.toml (through a file when ``tmp_path`` is given) and return the error."""
    with pytest.raises(TaskFileError, match=match) as caught:
        if tmp_path is None:
            parse_task_text(text, "tasks.toml")
        else:
            load_task_file(write(tmp_path, text))
    return caught.value


POSE = 'kind = "pose"\nframe = "hand"'


# --- the file and its top level --------------------------------------------------------------------


def test_error_is_an_invalid_argument_with_exit_code_2() -> None:
    error = refused("", "no \\[\\[task\\]\\]")
    assert isinstance(error, InvalidArgument) and isinstance(error, ValueError)
    assert error.exit_code == 2


def test_error_pickles_with_its_attributes() -> None:
    error = refused(one_task(f"{POSE}\nlevel = 0"), "level must be")
    copy = pickle.loads(pickle.dumps(error))
    assert (str(copy), copy.source, copy.table, copy.key) == (str(error), "tasks.toml", 1, "level")


def test_missing_file_and_folder(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(TaskFileError, match=rf"^{re.escape(str(missing))}: no such file; give the path of a TOML"):
        load_task_file(missing)
    with pytest.raises(TaskFileError, match=r": is a folder; give the path of a TOML task file"):
        load_task_file(tmp_path)


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "tasks.toml"
    path.write_bytes(b"# ok\nrobot = \"\xff\"\n")
    with pytest.raises(TaskFileError, match=r"tasks\.toml: not UTF-8 text \(line 2\); save the task file as UTF-8"):
        load_task_file(path)


def test_toml_syntax_error_gives_tomllib_line_and_column(tmp_path: Path) -> None:
    text = 'robot = "talos"\n\n[[task]]\nkind = pose\n'  # an unquoted string on line 4, column 8
    error = refused(text, r"^.*tasks\.toml: not TOML \(line 4, column 8: Invalid value\); fix the syntax there$",
                    tmp_path)
    assert error.table is None and error.key is None
    refused("x = ", r"not TOML \(line 1, column 5, the end of the file: Invalid value\)")


def test_no_task_table() -> None:
    refused('robot = "talos"\n', r"^tasks\.toml: no \[\[task\]\] table; add one \[\[task\]\] table per task")
    refused("task = []\n", r"no \[\[task\]\] table")


def test_single_bracket_table_and_wrong_task_type() -> None:
    refused('[task]\nkind = "com"\n', r"task is a single \[task\] table; write \[\[task\]\] \(double brackets\)")
    refused("task = [1, 2]\n", r"task must be \[\[task\]\] tables \(double brackets\), one per task, got \[1, 2\]")


def test_unknown_top_level_key_suggests_the_close_one() -> None:
    error = refused(one_task('kind = "com"', 'robbot = "talos"'),
                    r"^tasks\.toml: unknown key 'robbot' \(did you mean 'robot'\?\); a task file takes robot, "
                    r"free_base, q0, task$")
    assert error.key == "robbot" and error.table is None
    refused('[[tasks]]\nkind = "com"\n', r"unknown key 'tasks' \(did you mean 'task'\?\)")


def test_top_level_values() -> None:
    refused(one_task('kind = "com"', "robot = 3"), r"robot must be a robot name or a URDF path in quotes, got 3")
    refused(one_task('kind = "com"', 'robot = " "'), r"robot must be a robot name")
    refused(one_task('kind = "com"', 'free_base = "yes"'), r'free_base must be true or false, got "yes"')
    refused(one_task('kind = "com"', "free_base = 1"), r"free_base must be true or false, got 1")
    refused(one_task('kind = "com"', 'q0 = ["a"]'), r"q0 must be a list of numbers \(model\.nq values")
    refused(one_task('kind = "com"', "q0 = [true]"), r"q0 must be a list of numbers")
    refused(one_task('kind = "com"', "q0 = []"), r"q0 must be a list of numbers")
    refused(one_task('kind = "com"', "q0 = [0, nan]"), r"q0 must be finite numbers, got \[0, nan\]")


def test_top_level_defaults_and_values() -> None:
    file = parse_task_text(one_task('kind = "com"'), "tasks.toml")
    assert (file.robot, file.free_base, file.q0, file.path) == (None, None, None, "tasks.toml")
    file = parse_task_text(one_task('kind = "com"', 'robot = "urdf/arm.urdf"\nfree_base = false\nq0 = [1, 0.5]'),
                           "x.toml")
    assert (file.robot, file.free_base, file.q0) == ("urdf/arm.urdf", False, (1.0, 0.5))
    assert all(isinstance(value, float) for value in file.q0 or ())


# --- one [[task]] table: keys ----------------------------------------------------------------------


def test_unknown_task_key_names_file_table_name_and_the_keys() -> None:
    text = one_task('kind = "com"') + '[[task]]\nname = "left_foot"\nkind = "pose"\nframe = "f"\nweigth = 2\n'
    error = refused(text, r"^tasks\.toml: \[\[task\]\] 2 \('left_foot'\): unknown key 'weigth' \(did you mean "
                          r"'weight'\?\); a task takes name, kind, frame, relative_to, weight, level, mask, hold, "
                          r"offset, rotation, position, rpy$")
    assert (error.source, error.table, error.key) == ("tasks.toml", 2, "weigth")
    assert TASK_KEYS == ("name", "kind", "frame", "relative_to", "weight", "level", "mask", "hold", "offset",
                         "rotation", "position", "rpy")


def test_table_label_falls_back_to_the_default_name_or_nothing() -> None:
    refused(one_task('kind = "pose"\nframe = "hand"\nlevel = 0'), r"^tasks\.toml: \[\[task\]\] 1 \('pose:hand'\): ")
    refused(one_task("level = 0"), r"^tasks\.toml: \[\[task\]\] 1: kind is missing")


def test_kind() -> None:
    refused(one_task('frame = "hand"'), r"kind is missing; give kind = one of position, orientation, pose, "
                                        r"planar-position, planar-pose, com, relative-position, relative-pose")
    error = refused(one_task('kind = "poze"\nframe = "hand"'),
                    r"unknown kind \"poze\" \(did you mean 'pose'\?\); valid kinds: position, ")
    assert error.key == "kind"
    refused(one_task('kind = 3\nframe = "hand"'), r"unknown kind 3; valid kinds")


def test_kinds_are_every_registered_kind_and_the_new_ones() -> None:
    assert set(KINDS) == set(TASKS) | set(STACK_ONLY_KINDS)
    assert {kind: kind_dim(kind) for kind in KINDS} == DIMS


@pytest.mark.parametrize("kind", [kind for kind in DIMS if kind != "com"])
def test_frame_required_for_frame_kinds(kind: str) -> None:
    extra = '\nrelative_to = "other"' if kind.startswith("relative") else ""
    error = refused(one_task(f'kind = "{kind}"{extra}'), rf'frame is missing; a {kind} task needs frame = "<frame')
    assert error.key == "frame"


def test_frame_type_and_com_refuses_a_frame() -> None:
    refused(one_task('kind = "pose"\nframe = 3'), r"frame must be a frame name in quotes, got 3")
    refused(one_task('kind = "pose"\nframe = ""'), r'frame must be a frame name in quotes, got ""')
    error = refused(one_task('kind = "com"\nframe = "base"'),
                    r"^tasks\.toml: \[\[task\]\] 1 \('com'\): the com task is the robot's centre of mass and "
                    r"takes no frame; remove frame$")
    assert error.key == "frame"


def test_relative_to() -> None:
    refused(one_task('kind = "relative-pose"\nframe = "a"'),
            r'relative_to is missing; a relative-pose task needs relative_to = "<frame name>"')
    refused(one_task('kind = "relative-position"\nframe = "a"\nrelative_to = "a"'),
            r"relative_to is the task's own frame 'a'; give another frame")
    refused(one_task('kind = "pose"\nframe = "a"\nrelative_to = "b"'),
            r'a pose task takes no relative_to; remove it, or use kind = "relative-pose"')
    refused(one_task('kind = "position"\nframe = "a"\nrelative_to = "b"'),
            r'a position task takes no relative_to; remove it, or use kind = "relative-position"')
    refused(one_task('kind = "com"\nrelative_to = "b"'), r"a com task takes no relative_to")
    refused(one_task('kind = "relative-pose"\nframe = "a"\nrelative_to = 1'), r"relative_to must be a frame name")
    entry = parse_task_text(one_task('kind = "relative-pose"\nframe = "a"\nrelative_to = "b"'), "t").tasks[0]
    assert (entry.frame, entry.relative_to, entry.name) == ("a", "b", "relative-pose:a")


def test_names_default_and_must_be_unique() -> None:
    file = parse_task_text(one_task(POSE) + one_task('kind = "com"') + one_task('name = "x"\nkind = "com"'), "t")
    assert [task.name for task in file.tasks] == ["pose:hand", "com", "x"]
    assert [task.table for task in file.tasks] == [1, 2, 3]
    error = refused(one_task('kind = "com"') + one_task('kind = "com"'),
                    r"^tasks\.toml: \[\[task\]\] 2 \('com'\): name 'com' is already the name of \[\[task\]\] 1; "
                    r'give each task its own name = "\.\.\."$')
    assert (error.table, error.key) == (2, "name")
    refused(one_task(POSE) + one_task('name = "pose:hand"\nkind = "com"'), r"\[\[task\]\] 2 .*already the name of")
    refused(one_task('name = ""\nkind = "com"'), r'name must be a non-empty string, got ""')
    refused(one_task('name = 1\nkind = "com"'), r"name must be a non-empty string, got 1")


# --- weight, level, mask -----------------------------------------------------------------------------


def test_weight_message_names_the_task() -> None:
    text = one_task(POSE) + one_task('kind = "com"')
    text += '[[task]]\nname = "hand"\nkind = "position"\nframe = "h"\nweight = -1\n'
    error = refused(text, r"^tasks\.toml: \[\[task\]\] 3 \('hand'\): weight must be a finite number > 0, got -1$")
    assert (error.table, error.key) == (3, "weight")


@pytest.mark.parametrize("value", ["0", "-0.5", "inf", "-inf", "nan", "true", '"1"', "[1]"])
def test_weight_refused(value: str) -> None:
    refused(one_task(f"{POSE}\nweight = {value}"), rf"weight must be a finite number > 0, got {re.escape(value)}$")


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=1e-300, max_value=1e300, allow_nan=False, allow_infinity=False))
def test_weight_any_finite_positive_is_kept(weight: float) -> None:
    entry = parse_task_document({"task": [{"kind": "com", "weight": weight}]}, "t").tasks[0]
    assert entry.weight == weight and isinstance(entry.weight, float)


@settings(max_examples=40, deadline=None)
@given(st.one_of(st.floats(max_value=0.0), st.integers(max_value=0), st.just(math.inf), st.just(math.nan)))
def test_weight_non_positive_or_non_finite_is_refused(weight: float) -> None:
    with pytest.raises(TaskFileError, match="weight must be a finite number > 0"):
        parse_task_document({"task": [{"kind": "com", "weight": weight}]}, "t")


def test_integers_too_large_for_a_float_are_refused() -> None:
    """TOML integers fit in 64 bits, but a document built in Python may hold any integer."""
    with pytest.raises(TaskFileError, match="weight must be a finite number > 0"):
        parse_task_document({"task": [{"kind": "com", "weight": 10**400}]}, "t")
    with pytest.raises(TaskFileError, match=r"q0 must be finite numbers"):
        parse_task_document({"q0": [10**400], "task": [{"kind": "com"}]}, "t")
    with pytest.raises(TaskFileError, match=r"offset must be finite numbers \[m\]"):
        parse_task_document({"task": [{"kind": "com", "offset": [10**400, 0, 0]}]}, "t")


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=1, max_value=10**6))
def test_level_any_integer_from_1_is_kept(level: int) -> None:
    assert parse_task_document({"task": [{"kind": "com", "level": level}]}, "t").tasks[0].level == level


@pytest.mark.parametrize("value", ["0", "-1", "1.0", "1.5", "true", '"1"'])
def test_level_refused(value: str) -> None:
    error = refused(one_task(f"{POSE}\nlevel = {value}"),
                    rf"level must be an integer >= 1 \(1 is the highest priority\), got {re.escape(value)}$")
    assert error.key == "level"


def test_defaults() -> None:
    entry = parse_task_text(one_task(POSE), "t").tasks[0]
    assert entry == TaskEntry(name="pose:hand", kind="pose", frame="hand", relative_to=None, target=Hold(),
                              weight=1.0, level=1, mask=None, table=1)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(DIMS)), st.data())
def test_mask_of_the_kind_length_with_one_axis_is_kept(kind: str, data: st.DataObject) -> None:
    mask = data.draw(st.lists(st.sampled_from([0, 1, True, False]), min_size=DIMS[kind], max_size=DIMS[kind])
                     .filter(any))
    table = {"kind": kind, "mask": mask}
    if kind != "com":
        table["frame"] = "a"
    if kind.startswith("relative"):
        table["relative_to"] = "b"
    entry = parse_task_document({"task": [table]}, "t").tasks[0]
    assert entry.mask == tuple(bool(axis) for axis in mask)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(DIMS)), st.integers(min_value=0, max_value=8))
def test_mask_of_another_length_is_refused(kind: str, length: int) -> None:
    assume(length != DIMS[kind])
    table: dict[str, object] = {"kind": kind, "mask": [1] * length}
    if kind != "com":
        table["frame"] = "a"
    if kind.startswith("relative"):
        table["relative_to"] = "b"
    with pytest.raises(TaskFileError, match=rf"mask must be {DIMS[kind]} entries of 0/1 for a {kind} task"):
        parse_task_document({"task": [table]}, "t")


def test_mask_entries_and_empty_selection() -> None:
    refused(one_task('kind = "com"\nmask = [1, 2, 0]'), r"mask entries must be 0/1 or true/false, got \[1, 2, 0\]")
    refused(one_task('kind = "com"\nmask = [1.0, 0, 0]'), r"mask entries must be 0/1")
    error = refused(one_task('kind = "com"\nmask = [0, false, 0]'),
                    r"mask \[0, false, 0\] selects no axis; set at least one entry to 1")
    assert error.key == "mask"
    refused(one_task('kind = "com"\nmask = "xy"'), r'mask must be 3 entries of 0/1 for a com task \(one per axis, '
                                                  r'e\.g\. \[1, 1, 1\]\), got "xy"')


# --- targets -------------------------------------------------------------------------------------------


def target_of(body: str) -> object:
    return parse_task_text(one_task(body), "t").tasks[0].target


def test_no_target_key_holds_and_hold_true_holds() -> None:
    assert target_of(POSE) == Hold()
    assert target_of(f"{POSE}\nhold = true") == Hold()


def test_hold_false_alone_and_hold_of_wrong_type_are_refused() -> None:
    error = refused(one_task(f"{POSE}\nhold = false"),
                    r"hold = false gives no target; give offset/rotation or position/rpy instead")
    assert error.key == "hold"
    refused(one_task(f"{POSE}\nhold = 1"), r"hold must be true or false, got 1")


@pytest.mark.parametrize(
    ("keys", "second"),
    [("hold = true\noffset = [0, 0, 0]", "offset"), ("hold = false\nrotation = [0, 0, 0]", "rotation"),
     ("offset = [0, 0, 0]\nposition = [0, 0, 0]", "position"), ("rotation = [0, 0, 0]\nrpy = [0, 0, 0]", "rpy"),
     ("position = [0, 0, 0]\nrpy = [0, 0, 0]\nhold = true", "position")],
)
def test_mixed_target_forms_are_refused(keys: str, second: str) -> None:
    error = refused(one_task(f"{POSE}\n{keys}"),
                    r"are two target forms; give one: hold = true, offset/rotation \(a move from the start\) or "
                    r"position/rpy \(a world target\)")
    assert error.key == second


def test_offset_form_fills_the_missing_part_with_zeros() -> None:
    assert target_of(f"{POSE}\noffset = [0.1, 0, -2]") == Offset((0.1, 0.0, -2.0), (0.0, 0.0, 0.0))
    assert target_of(f"{POSE}\nrotation = [0, 0.5, 0]") == Offset((0.0, 0.0, 0.0), (0.0, 0.5, 0.0))
    target = target_of(f"{POSE}\noffset = [1, 2, 3]\nrotation = [4, 5, 6]")
    assert target == Offset((1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    assert all(isinstance(value, float) for value in (*target.translation, *target.rotation))  # type: ignore[attr-defined]


def test_world_pose_form() -> None:
    assert target_of('kind = "position"\nframe = "h"\nposition = [0.5, 0.2, 1]') == WorldPose((0.5, 0.2, 1.0), None)
    assert target_of('kind = "orientation"\nframe = "h"\nrpy = [0, 0, 1]') == WorldPose(None, (0.0, 0.0, 1.0))
    assert target_of(f"{POSE}\nposition = [1, 2, 3]\nrpy = [0, 0, 1]") == WorldPose((1.0, 2.0, 3.0), (0.0, 0.0, 1.0))
    assert target_of('kind = "com"\nposition = [0, 0, 0.9]') == WorldPose((0.0, 0.0, 0.9), None)


def test_world_pose_of_a_pose_needs_both_parts() -> None:
    error = refused(one_task(f"{POSE}\nposition = [1, 2, 3]"),
                    r"rpy is missing: a pose world target needs position and rpy; give rpy too, or move from the "
                    r"start with offset/rotation instead of position")
    assert error.key == "rpy"
    refused(one_task('kind = "planar-pose"\nframe = "h"\nrpy = [0, 0, 1]'), r"position is missing: a planar-pose")


@pytest.mark.parametrize("kind", ["position", "planar-position", "com", "relative-position"])
@pytest.mark.parametrize("key", ["rotation", "rpy"])
def test_position_kinds_refuse_rotations(kind: str, key: str) -> None:
    frame = "" if kind == "com" else '\nframe = "a"' + ('\nrelative_to = "b"' if kind.startswith("relative") else "")
    error = refused(one_task(f'kind = "{kind}"{frame}\n{key} = [0, 0, 1]'), rf"has no orientation: remove {key}")
    assert error.key == key


@pytest.mark.parametrize("key", ["offset", "position"])
def test_orientation_refuses_translations(key: str) -> None:
    refused(one_task(f'kind = "orientation"\nframe = "a"\n{key} = [0, 0, 1]'),
            rf"an? orientation task does not move the frame's origin: remove {key}, or use kind = \"pose\"")


@pytest.mark.parametrize("kind", ["relative-position", "relative-pose"])
def test_relative_kinds_refuse_world_targets(kind: str) -> None:
    refused(one_task(f'kind = "{kind}"\nframe = "a"\nrelative_to = "b"\nposition = [0, 0, 0]'),
            rf"a {kind} task has no world target; give offset/rotation \(in the axes of the frame relative_to\)")
    target = target_of(f'kind = "{kind}"\nframe = "a"\nrelative_to = "b"\noffset = [0, 0.1, 0]')
    assert target == Offset((0.0, 0.1, 0.0), (0.0, 0.0, 0.0))


def test_planar_kinds_follow_offset_target() -> None:
    """What the planar classes read of an offset and a pose (x, y; planar-pose also rz) is all a file may give."""
    assert target_of('kind = "planar-position"\nframe = "a"\noffset = [0.1, 0.2]') == Offset((0.1, 0.2, 0.0))
    assert target_of('kind = "planar-position"\nframe = "a"\noffset = [0.1, 0.2, 0]') == Offset((0.1, 0.2, 0.0))
    refused(one_task('kind = "planar-position"\nframe = "a"\noffset = [0.1, 0.2, 0.3]'),
            r"a planar-position task moves in the world xy-plane, so offset's z would be ignored: give \[x, y\]")
    refused(one_task('kind = "planar-pose"\nframe = "a"\nrotation = [0.1, 0, 0.3]'),
            r"a planar-pose task turns about world z only, so rotation's rx and ry would be ignored: give \[0, 0, rz\]")
    target = target_of('kind = "planar-pose"\nframe = "a"\nposition = [1, 2]\nrpy = [0, 0, 0.5]')
    assert target == WorldPose((1.0, 2.0, 0.0), (0.0, 0.0, 0.5))
    # the registered classes agree: the dropped z and rx, ry are what their offset_value ignores
    start = np.array([0.0, 0.0, 0.0])
    moved = TASKS["planar-pose"].offset_value(start, np.array([0.1, 0.2, 9.0]), np.array([9.0, 9.0, 0.3]))
    np.testing.assert_allclose(moved, [0.1, 0.2, 0.3], rtol=0, atol=1e-15)  # the yaw is wrapped


@pytest.mark.parametrize("value", ["[1, 2]", "[1, 2, 3, 4]", '["a", 0, 0]', "[true, 0, 0]", "1", "[]"])
def test_vectors_need_three_numbers(value: str) -> None:
    error = refused(one_task(f"{POSE}\noffset = {value}"), r"offset must be \[x, y, z\] \(numbers, \[m\]\), got ")
    assert error.key == "offset"
    refused(one_task(f"{POSE}\nrotation = {value}"), r"rotation must be \[rx, ry, rz\] \(numbers, \[rad\]\)")


def test_vectors_must_be_finite() -> None:
    refused(one_task(f"{POSE}\noffset = [0, inf, 0]"), r"offset must be finite numbers \[m\], got \[0, inf, 0\]")
    refused(one_task(f"{POSE}\nposition = [0, 0, 0]\nrpy = [nan, 0, 0]"), r"rpy must be finite numbers \[rad\]")


# --- levels, check(model), round trip ---------------------------------------------------------------


def test_levels_sorted_and_distinct() -> None:
    text = "".join(one_task(f'name = "t{i}"\nkind = "com"\nlevel = {level}') for i, level in enumerate([3, 1, 3, 2]))
    assert parse_task_text(text, "t").levels() == (1, 2, 3)


def test_check_accepts_existing_frames_and_lists_frames_for_a_missing_one(tmp_path: Path) -> None:
    model = model_of("elbow3r")
    frames = [frame.name for frame in model.frames]
    good = load_task_file(write(tmp_path, one_task('kind = "position"\nframe = "ee"')))
    good.check(model)
    path = write(tmp_path, one_task('kind = "position"\nframe = "ee"')
                 + one_task('name = "grip"\nkind = "relative-pose"\nframe = "ee"\nrelative_to = "e"'))
    with pytest.raises(TaskFileError) as caught:
        load_task_file(path).check(model)
    message = str(caught.value)
    assert message.startswith(f"{path}: [[task]] 2 ('grip'): relative_to = 'e' is not in the model")
    assert "(did you mean 'ee'?)" in message
    assert message.endswith("valid frames: " + ", ".join(sorted(frames)))
    assert (caught.value.table, caught.value.key) == (2, "relative_to")


def test_check_refuses_a_q0_of_the_wrong_length() -> None:
    model = model_of("elbow3r")
    file = parse_task_text(one_task('kind = "com"', "q0 = [0, 0]"), "tasks.toml")
    with pytest.raises(TaskFileError, match=rf"^tasks\.toml: q0 has 2 values but the model .*has nq = {model.nq}; "):
        file.check(model)


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_round_trip_of_generated_files(data: st.DataObject) -> None:
    """to_document, then parse: the same TaskFile (every default written out reads back the same)."""
    tables = []
    for index in range(data.draw(st.integers(min_value=1, max_value=4))):
        kind = data.draw(st.sampled_from(sorted(DIMS)))
        table: dict[str, object] = {"name": f"t{index}", "kind": kind}
        if kind != "com":
            table["frame"] = "a"
        if kind.startswith("relative"):
            table["relative_to"] = "b"
        if data.draw(st.booleans()):
            table["weight"] = data.draw(st.floats(min_value=1e-3, max_value=1e3))
        if data.draw(st.booleans()):
            table["level"] = data.draw(st.integers(min_value=1, max_value=4))
        if data.draw(st.booleans()):
            table["mask"] = [1] + [data.draw(st.sampled_from([0, 1])) for _ in range(DIMS[kind] - 1)]
        if data.draw(st.booleans()) and "position" in (TASKS[kind].pose_parts if kind in TASKS else ("position",)):
            table["offset"] = [data.draw(st.floats(-1, 1)), data.draw(st.floats(-1, 1)),
                               0.0 if kind.startswith("planar") else data.draw(st.floats(-1, 1))]
        tables.append(table)
    file = parse_task_document({"robot": "r", "free_base": True, "task": tables}, "t")
    assert parse_task_document(file.to_document(), "t") == file


# --- the shipped examples ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["talos", "baxter", "tiago_pro"])
def test_example_loads_checks_and_round_trips(name: str) -> None:
    file = load_task_file(EXAMPLES / f"{name}.toml")
    assert file.robot == name
    model = model_of(name)
    file.check(model)
    assert parse_task_document(file.to_document(), file.path) == file
    if file.q0 is not None:  # a start inside the limits, as the files' comments say
        q0 = np.array(file.q0)
        bounded = np.isfinite(model.lowerPositionLimit) & (model.upperPositionLimit - model.lowerPositionLimit < 100)
        inside = (q0 > model.lowerPositionLimit) & (q0 < model.upperPositionLimit)
        assert np.all(inside[bounded]), np.flatnonzero(~inside & bounded)
        assert np.allclose(pin.normalize(model, q0), q0)


def test_talos_example() -> None:
    file = load_task_file(EXAMPLES / "talos.toml")
    tasks = {task.name: task for task in file.tasks}
    assert file.free_base is True and file.levels() == (1,)
    for foot, frame in (("left_foot", "left_sole_link"), ("right_foot", "right_sole_link")):
        entry = tasks[foot]
        assert (entry.kind, entry.frame, entry.target, entry.level) == ("pose", frame, Hold(), 1)
    assert (tasks["com"].kind, tasks["com"].mask, tasks["com"].target) == ("com", (True, True, False), Hold())
    hand = tasks["left_hand"]
    assert (hand.kind, hand.level, hand.target) == ("position", 1, Offset((0.10, 0.0, 0.0)))
    assert hand.frame is not None and hand.frame.startswith("gripper_left")
    # the soles are the frames at the bottom of the feet in the default start (half_sitting)
    robot = load_robot("talos")
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, model.referenceConfigurations["half_sitting"])
    for frame in ("left_sole_link", "right_sole_link"):
        assert abs(data.oMf[model.getFrameId(frame)].translation[2]) < 1e-3  # on the ground [m]


def test_baxter_example() -> None:
    file = load_task_file(EXAMPLES / "baxter.toml")
    grasp, hand = file.tasks
    assert (grasp.kind, grasp.frame, grasp.relative_to, grasp.target) == ("relative-pose", "right_gripper",
                                                                          "left_gripper", Hold())
    assert (hand.kind, hand.frame, hand.target) == ("pose", "left_gripper", Offset((0.0, 0.0, 0.10)))
    assert grasp.level < hand.level
    model = model_of("baxter")
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array(file.q0))
    left, right = (data.oMf[model.getFrameId(frame)].translation for frame in ("left_gripper", "right_gripper"))
    assert np.linalg.norm(left - right) == pytest.approx(0.367, abs=0.005)  # "hands 37 cm apart" [m]
    assert left[0] > 0.3 and right[0] > 0.3  # in front of the robot


def test_tiago_pro_example_moves_the_torso_toward_its_limit() -> None:
    file = load_task_file(EXAMPLES / "tiago_pro.toml")
    tasks = {task.name: task for task in file.tasks}
    model = model_of("tiago_pro")
    joint = model.joints[model.getJointId("torso_lift_joint")]
    upper = model.upperPositionLimit[joint.idx_q]
    torso = tasks["torso"]
    assert (torso.kind, torso.frame, torso.mask, torso.level) == ("position", "torso_lift_joint",
                                                                  (False, False, True), 1)
    assert isinstance(torso.target, Offset)
    # the frame of a vertical prismatic joint rises with the joint: the target height is start + offset
    assert file.q0 is not None
    end = file.q0[joint.idx_q] + torso.target.translation[2]
    assert upper - 0.02 <= end < upper
    assert end == pytest.approx(upper - 0.01)  # "1 cm below the lift's upper limit"
    data = model.createData()
    q = np.array(file.q0)
    pin.framesForwardKinematics(model, data, q)
    before = data.oMf[model.getFrameId("torso_lift_joint")].translation.copy()
    q[joint.idx_q] = end
    pin.framesForwardKinematics(model, data, q)
    np.testing.assert_allclose(data.oMf[model.getFrameId("torso_lift_joint")].translation - before,
                               torso.target.translation, rtol=0, atol=1e-12)
    assert {tasks[name].frame for name in ("left_tool", "right_tool")} == {"arm_left_tool_link", "arm_right_tool_link"}



DOC = Path(__file__).resolve().parents[1] / "docs" / "task-files.md"
#: Files whose refusal docs/task-files.md prints under "Messages", as a user would write them.
DOC_CASES = [
    'robot = "talos"\n\n[[task]]\nkind = pose\n',
    'robot="talos"',
    '[task]\nkind="com"',
    'robbot="talos"\n[[task]]\nkind="com"',
    '[[task]]\nkind="com"\n[[task]]\nname="left_foot"\nkind="pose"\nframe="left_sole_link"\nweigth=2',
    '[[task]]\nkind="com"\n[[task]]\nkind="pose"\nframe="f"\n[[task]]\nname="hand"\nkind="position"\nframe="h"\n'
    'weight=-1',
    '[[task]]\nname="hand"\nkind="pose"\nframe="h"\nlevel=0',
    '[[task]]\nkind="com"\n[[task]]\nkind="com"',
    '[[task]]\nkind="poze"\nframe="h"',
    '[[task]]\nkind="com"\nframe="h"',
    '[[task]]\nname="com"\nkind="com"\nmask=[1,1]',
    '[[task]]\nname="hand"\nkind="position"\nframe="h"\nrotation=[0,0,1]',
    '[[task]]\nname="hand"\nkind="pose"\nframe="h"\nhold=true\noffset=[0,0,0.1]',
    '[[task]]\nname="hand"\nkind="pose"\nframe="h"\nhold=false',
    '[[task]]\nname="hand"\nkind="pose"\nframe="h"\nposition=[0.5,0,1]',
    '[[task]]\nname="grasp"\nkind="relative-pose"\nframe="a"\nrelative_to="b"\nposition=[0.5,0,1]\nrpy=[0,0,0]',
]


@pytest.mark.parametrize("text", DOC_CASES)
def test_docs_print_the_messages_as_they_are(text: str) -> None:
    with pytest.raises(TaskFileError) as caught:
        parse_task_text(text, "tasks.toml")
    assert f"\n{caught.value}\n" in DOC.read_text(encoding="utf-8")


def test_docs_print_the_model_messages_as_they_are(tmp_path: Path) -> None:
    doc = DOC.read_text(encoding="utf-8")
    missing = tmp_path / "tasks.toml"
    with pytest.raises(TaskFileError) as caught:
        load_task_file(missing)
    assert str(caught.value).replace(str(missing), "tasks.toml") in doc
    text = 'q0 = [0, 0]\n[[task]]\nname = "left_foot"\nkind = "pose"\nframe = "left_sole"'
    file = parse_task_text(text, "tasks.toml")
    with pytest.raises(TaskFileError) as caught:
        file.check(model_of("talos"))
    assert f"\n{caught.value}\n" in doc  # q0 is checked first
    file = parse_task_text('[[task]]\nname = "left_foot"\nkind = "pose"\nframe = "left_sole"', "tasks.toml")
    with pytest.raises(TaskFileError) as caught:
        file.check(model_of("talos"))
    assert str(caught.value).split("valid frames: ")[0] + "valid frames: arm_left_1_joint, ..." in doc


TOML_VALUES = st.recursive(
    st.one_of(st.booleans(), st.integers(), st.integers(min_value=2**1024), st.floats(), st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=7), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.dictionaries(st.sampled_from([*TASK_KEYS, "other"]), TOML_VALUES, max_size=6), max_size=3),
       st.dictionaries(st.sampled_from(["robot", "free_base", "q0"]), TOML_VALUES, max_size=3))
def test_any_document_is_read_or_refused_with_a_task_file_error(tables: list, top: dict) -> None:
    """No value in any key ends in another exception (a TypeError from deep inside, a KeyError)."""
    try:
        file = parse_task_document({**top, "task": tables}, "tasks.toml")
    except TaskFileError as error:
        assert str(error).startswith("tasks.toml: ")
    else:
        assert len(file.tasks) == len(tables)
        assert parse_task_document(file.to_document(), "tasks.toml") == file
