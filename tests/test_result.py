"""Result files: round trip, self-description, atomic writes, and every way a file can be bad."""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

import clik_pin
from clik_pin import OutputError, ResultFileError, load_result
from clik_pin.paper import run_scenario
from clik_pin.result import FORMAT, atomic_write, check_writable


@pytest.fixture(scope="module")
def result() -> clik_pin.Result:
    return run_scenario("paper", method="it", alpha=5.0)


@pytest.fixture(scope="module")
def saved(result, tmp_path_factory) -> Path:
    return result.save(tmp_path_factory.mktemp("saved") / "run.npz")


def test_round_trip_is_equal(result, saved) -> None:
    loaded = clik_pin.load(saved)
    assert loaded.equals(result)
    for name in ("q", "x", "x_desired", "error", "iterations", "converged", "ratio"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(result, name))
    assert loaded.params == result.params and loaded.meta == result.meta
    assert loaded.summary() == result.summary()


def test_equals_notices_a_difference(result, saved) -> None:
    loaded = load_result(saved)
    changed = clik_pin.Result(**{**loaded.__dict__, "q": loaded.q + 1e-12})
    assert not changed.equals(result)


def test_file_is_plain_npz_with_json_header(result, saved) -> None:
    """Readable without clik_pin: arrays by name and a JSON header with version, params, hash, time."""
    with np.load(saved, allow_pickle=False) as archive:
        assert {"q", "x", "x_desired", "meta"} <= set(archive.files)
        assert archive["q"].shape == (31, 3) and archive["x"].shape == (31, 3)
        header = json.loads(archive["meta"].tobytes().decode())
    assert header["format"] == FORMAT and header["format_version"] == 1
    assert header["meta"]["clik_pin_version"] == clik_pin.__version__
    assert header["meta"]["created"]
    urdf = clik_pin.robot.bundled_urdf_path()
    assert header["meta"]["robot"]["urdf_sha256"] == hashlib.sha256(urdf.read_bytes()).hexdigest()
    assert header["meta"]["robot"]["source"] == "elbow3r"
    for key in ("robot", "frame", "task", "method", "theta", "alpha", "dt", "n_steps", "solver", "iterations", "q0"):
        assert key in header["params"], key
    assert header["params"]["frame"] == "ee"


def test_npz_suffix_is_added(result, tmp_path) -> None:
    written = result.save(tmp_path / "plain")
    assert written == tmp_path / "plain.npz" and written.is_file()


def test_no_overwrite_without_flag(result, tmp_path) -> None:
    target = tmp_path / "run.npz"
    target.write_bytes(b"precious")
    with pytest.raises(OutputError, match=r"exists; pass overwrite=True to replace it$"):
        result.save(target)
    assert target.read_bytes() == b"precious"
    result.save(target, overwrite=True)
    assert load_result(target).equals(result)


def test_written_file_has_normal_permissions(result, tmp_path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    written = result.save(tmp_path / "mode.npz")
    assert written.stat().st_mode & 0o777 == 0o666 & ~umask


def test_atomic_write_leaves_nothing_when_interrupted(tmp_path) -> None:
    target = tmp_path / "out.npz"

    def failing(handle) -> None:
        handle.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, failing)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_keeps_old_file_when_interrupted(tmp_path) -> None:
    target = tmp_path / "out.npz"
    target.write_bytes(b"old")

    def failing(handle) -> None:
        handle.write(b"new-but-half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(target, failing, overwrite=True)
    assert target.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [target]


def test_save_creates_missing_folders(result, tmp_path) -> None:
    written = result.save(tmp_path / "a" / "b" / "run.npz")
    assert load_result(written).equals(result)


def test_unwritable_folder_is_output_error(result, tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match="choose a writable folder"):
        result.save(blocker / "run.npz")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_writable(blocker / "run.npz")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root ignores folder permissions")
def test_read_only_folder_is_output_error(result, tmp_path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="writable folder"):
            result.save(folder / "run.npz")
        with pytest.raises(OutputError, match="writable folder"):
            check_writable(folder / "run.npz")
    finally:
        folder.chmod(0o700)


def test_saving_onto_a_folder_is_output_error(result, tmp_path) -> None:
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(OutputError, match="dir.npz"):
        result.save(tmp_path / "dir.npz", overwrite=True)
    with pytest.raises(OutputError, match="is a folder"):
        check_writable(tmp_path / "dir.npz", overwrite=True)


def test_missing_file(tmp_path) -> None:
    with pytest.raises(ResultFileError, match="does not exist"):
        load_result(tmp_path / "none.npz")
    with pytest.raises(ResultFileError, match="is a folder"):
        load_result(tmp_path)


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_truncated_file(saved, tmp_path, keep: float) -> None:
    data = saved.read_bytes()
    broken = tmp_path / "cut.npz"
    broken.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ResultFileError, match="truncated|not a clik_pin result"):
        load_result(broken)


def test_corrupted_bytes(saved, tmp_path) -> None:
    data = bytearray(saved.read_bytes())
    for i in range(200, min(len(data), 1200)):
        data[i] ^= 0x5A
    broken = tmp_path / "corrupt.npz"
    broken.write_bytes(bytes(data))
    with pytest.raises(ResultFileError):
        load_result(broken)


def _write_npz(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def _meta(obj) -> np.ndarray:
    return np.frombuffer(json.dumps(obj).encode(), dtype=np.uint8)


def test_foreign_files(saved, tmp_path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(ResultFileError, match="not a clik_pin result"):
        load_result(text)
    with pytest.raises(ResultFileError, match="no 'meta' entry"):
        load_result(_write_npz(tmp_path / "other.npz", a=np.zeros(3)))
    with pytest.raises(ResultFileError, match="not a clik_pin result"):
        load_result(_write_npz(tmp_path / "list.npz", meta=_meta([1, 2])))
    with pytest.raises(ResultFileError, match="not a clik_pin result"):
        load_result(_write_npz(tmp_path / "fmt.npz", meta=_meta({"format": "someone.else"})))
    with pytest.raises(ResultFileError, match="not a clik_pin result"):
        load_result(_write_npz(tmp_path / "bin.npz", meta=np.frombuffer(b"\xff\xfe\x00", dtype=np.uint8)))
    zipped = tmp_path / "zip.npz"
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.writestr("readme.txt", "no arrays")
    with pytest.raises(ResultFileError):
        load_result(zipped)


def test_damaged_header_or_arrays(saved, tmp_path) -> None:
    with np.load(saved, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    header = json.loads(arrays["meta"].tobytes().decode())

    future = {**arrays, "meta": _meta({**header, "format_version": 99})}
    with pytest.raises(ResultFileError, match="upgrade clik-pin"):
        load_result(_write_npz(tmp_path / "future.npz", **future))

    no_version = {**arrays, "meta": _meta({k: v for k, v in header.items() if k != "format_version"})}
    with pytest.raises(ResultFileError, match="format_version"):
        load_result(_write_npz(tmp_path / "nover.npz", **no_version))

    no_params = {**arrays, "meta": _meta({k: v for k, v in header.items() if k != "params"})}
    with pytest.raises(ResultFileError, match="params"):
        load_result(_write_npz(tmp_path / "noparams.npz", **no_params))

    without_q = {k: v for k, v in arrays.items() if k != "q"}
    with pytest.raises(ResultFileError, match="missing arrays"):
        load_result(_write_npz(tmp_path / "noq.npz", **without_q))

    short_q = {**arrays, "q": arrays["q"][:-3]}
    with pytest.raises(ResultFileError, match="inconsistent arrays"):
        load_result(_write_npz(tmp_path / "shortq.npz", **short_q))

    pickled = {**arrays, "q": np.array([object()], dtype=object)}
    np.savez(tmp_path / "pickle.npz", **pickled)
    with pytest.raises(ResultFileError):
        load_result(tmp_path / "pickle.npz")


def test_numpy_values_in_params_are_saved(result, tmp_path) -> None:
    params = {"alpha": np.float64(2.5), "n": np.int64(3), "v": np.arange(2)}
    custom = clik_pin.Result(**{**result.__dict__, "params": params})
    loaded = load_result(custom.save(tmp_path / "np.npz"))
    assert loaded.params == {"alpha": 2.5, "n": 3, "v": [0, 1]}


def test_status_warnings_and_limit_records_round_trip(result, tmp_path) -> None:
    steps = result.n_steps
    saturated = np.zeros((steps, 3), dtype=bool)
    saturated[5:9, 1] = True
    scale = np.ones(steps)
    scale[7] = 0.25
    warning = {"step": 7, "kind": "limit", "message": "joint limits scaled the task"}
    marked = clik_pin.Result(**{**result.__dict__, "status": "limited", "warnings": (warning,),
                                "saturated": saturated, "task_scale": scale})
    loaded = load_result(marked.save(tmp_path / "limited.npz"))
    assert loaded.equals(marked) and loaded.status == "limited" and loaded.warnings == (warning,)
    np.testing.assert_array_equal(loaded.saturated, saturated)
    np.testing.assert_array_equal(loaded.task_scale, scale)
    assert "WARNING (limit): joint limits scaled the task" in loaded.summary()


def test_a_file_from_before_the_status_loads_with_defaults(result, tmp_path) -> None:
    target = tmp_path / "old.npz"
    header = {"format": FORMAT, "format_version": 1, "diverged": True, "stop_step": 3, "stop_reason": "exploded",
              "params": {}, "meta": {}}
    arrays = {name: getattr(result, name) for name in ("t", "q", "x", "x_desired", "error", "iterations", "alteration",
                                                         "ratio", "converged", "evaluations", "residual")}
    np.savez(target, meta=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8), **arrays)
    loaded = load_result(target)
    assert loaded.status == "diverged" and loaded.warnings == ()
    assert loaded.saturated.shape == (result.n_steps, 0) and np.all(loaded.task_scale == 1.0)


def test_a_result_is_immutable_in_fact():
    """Frozen fields, read-only arrays and read-only params/meta (nested too): nothing of a result can change."""
    import dataclasses

    import clik_pin

    path = clik_pin.straight_line((0.0, -1.0, 1.0), (0.0, 0.1, -0.1), 5, 0.1)
    result = clik_pin.run("elbow3r", "ee", path, (0.0, 0.0, 1.5707963), method="it", warn=False)
    for name in ("q", "x", "error", "iterations", "converged", "saturated", "task_scale"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(result, name)[0] = 0
    with pytest.raises(TypeError):
        result.params["alpha"] = 1.0  # type: ignore[index]
    with pytest.raises(TypeError):
        result.meta["robot"]["source"] = "x"  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.status = "ok"  # type: ignore[misc]
    changed = dataclasses.replace(result, params={**result.params, "alpha": 2.0})
    assert changed.params["alpha"] == 2.0 and result.params["alpha"] != 2.0
