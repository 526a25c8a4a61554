"""The result of a CLIK run, and its ``.npz`` file format.

A result file is a NumPy ``.npz`` archive (no pickles) holding the arrays below and one
entry ``meta``: UTF-8 JSON with ``format`` (``"clik_pin.result"``), ``format_version``,
the package version, the time of the run, every parameter, and the robot's provenance
(source, URDF path and SHA-256). Files are written atomically: to a temporary file in the
same folder, then renamed.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument, OutputError, ResultFileError
from clik_pin.files import atomic_write, json_default

FORMAT = "clik_pin.result"
FORMAT_VERSION = 1

_HEADER_KEYS = ("diverged", "stop_step", "stop_reason", "params", "meta")
_ARRAYS = (
    "t", "q", "x", "x_desired", "error", "iterations", "alteration", "ratio", "converged", "evaluations", "residual"
)
#: Arrays added with the joint-limit records; files without them load with defaults.
_OPTIONAL_ARRAYS = ("saturated", "task_scale", "level_scale")
#: Statuses a result can have (see :mod:`clik_pin.status`).
STATUSES = ("ok", "missed", "diverged", "singular", "limited", "not-converged")
#: Most bytes a result file may unpack to [B] (also at most half the free memory, checked first).
MAX_RESULT_BYTES = 4 * 2**30
#: Most entries of a result archive (its arrays and ``meta``).
MAX_ENTRIES = 64


#: Types :func:`read_only` returns as they are without looking further.
_PLAIN = frozenset({str, int, float, bool, type(None), list, tuple})


def read_only(value: Any) -> Any:
    """``value`` made read-only: an array as a read-only view, a mapping (nested too) as a read-only mapping.

    Other values (numbers, strings, lists) are returned as they are.
    """
    if type(value) in _PLAIN:  # most entries of params and meta: no ABC check for them
        return value
    if isinstance(value, np.ndarray):
        if not value.flags.writeable:
            return value
        view = value.view()
        view.flags.writeable = False
        return view
    if isinstance(value, Mapping):
        return MappingProxyType({key: read_only(item) for key, item in value.items()})
    return value


class RunRecord(NamedTuple):
    """What an engine records of a run, before its verdict: :class:`Result`'s trajectory fields.

    :func:`clik_pin.stepping.judge` turns it into the run's one :class:`Result`. Shapes as there.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    x: NDArray[np.float64]
    x_desired: NDArray[np.float64]
    error: NDArray[np.float64]
    iterations: NDArray[np.int64]
    alteration: NDArray[np.float64]
    ratio: NDArray[np.float64]
    converged: NDArray[np.bool_]
    evaluations: NDArray[np.int64]
    residual: NDArray[np.float64]
    diverged: bool
    stop_step: int | None
    stop_reason: str
    params: dict[str, Any]
    meta: dict[str, Any]

    @property
    def n_steps(self) -> int:
        """K, the steps taken."""
        return int(self.q.shape[0]) - 1


@dataclass(frozen=True, eq=False)
class Result:
    """One CLIK trajectory, k = 0..K (K = N unless the run stopped early).

    Attributes:
        t: Time stamps k·T_s, shape (K+1,) [s].
        q: Configurations θ[k], shape (K+1, nq).
        x: Task values f(θ[k]), shape (K+1, value_size).
        x_desired: Desired task values x_d[k], shape (K+1, value_size).
        error: Tracking errors x_d[k] ⊖ f(θ[k]), shape (K+1, dim).
        iterations: Implicit-solver iterations of each step, shape (K,).
        alteration: Last alteration of each step's iterate, shape (K,) [rad]; NaN if none.
        ratio: Observed ratio of successive alterations per step (estimate of q, eq. 18),
            shape (K,); NaN if not measurable.
        converged: Whether each step's implicit iteration converged, shape (K,).
        evaluations: Kinematics passes (Jacobians) of each step, shape (K,).
        residual: Final residual of each step's implicit equation, shape (K,); NaN if none.
        diverged: Whether the stop rule ended the run early (values became non-finite or
            exploded, :class:`~clik_pin.stops.StopRule`); a stop at a singular Jacobian is not a
            divergence (its ``status`` is ``singular``).
        stop_step: The step at which the run stopped (first bad θ[k]), or ``None``.
        stop_reason: Why it stopped (empty if it did not).
        params: Every parameter of the run (robot, frame, task, method, theta, alpha, dt,
            n_steps, scenario, solver, iterations, q0, …), JSON-ready.
        meta: Provenance (package version, time of the run, robot source and URDF hash).
        status: Whether the run followed its path: ``"ok"``, ``"missed"``, ``"diverged"``,
            ``"singular"`` or ``"limited"`` (rules in :mod:`clik_pin.status`); by default
            ``"diverged"`` if ``diverged`` else ``"ok"`` (results made without an assessment).
        warnings: What went wrong, in step order: each ``{"step": int | None, "kind": str,
            "message": str}`` with a kind of :data:`clik_pin.status.WARNING_KINDS`.
        saturated: Joints held at a limit in each step, shape (K, nv); shape (K, 0) when the
            run kept no limits (or the file predates them).
        task_scale: Task scale s ∈ [0, 1] of each step (1: the whole task followed), shape (K,).
            With a stack's priorities, the scale of the level the SNS scaled.
        level_scale: A stack with priority levels under the SNS limits: the scale of each level
            in each step, shape (K, L): 1 above the level scaled, its s there and 0 below (those
            dropped), the minimum over the step's Δθ[k] and Δθ[k+1]; shape (K, 0) otherwise.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    x: NDArray[np.float64]
    x_desired: NDArray[np.float64]
    error: NDArray[np.float64]
    iterations: NDArray[np.int64]
    alteration: NDArray[np.float64]
    ratio: NDArray[np.float64]
    converged: NDArray[np.bool_]
    evaluations: NDArray[np.int64]
    residual: NDArray[np.float64]
    diverged: bool = False
    stop_step: int | None = None
    stop_reason: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    status: str = ""
    warnings: tuple[dict[str, Any], ...] = ()
    saturated: NDArray[np.bool_] | None = None
    task_scale: NDArray[np.float64] | None = None
    level_scale: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        # immutable in fact, not only frozen: read-only arrays and mappings
        for name in _ARRAYS + _OPTIONAL_ARRAYS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, read_only(value))
        object.__setattr__(self, "params", read_only(self.params))
        object.__setattr__(self, "meta", read_only(self.meta))
        steps = max(int(self.q.shape[0]) - 1, 0)
        if not self.status:
            object.__setattr__(self, "status", "diverged" if self.diverged else "ok")
        if self.status not in STATUSES:
            raise InvalidArgument(f"status must be one of {STATUSES}, got {self.status!r}")
        object.__setattr__(self, "warnings", tuple(dict(item) for item in self.warnings))
        if self.saturated is None:
            object.__setattr__(self, "saturated", read_only(np.zeros((steps, 0), dtype=bool)))
        if self.task_scale is None:
            object.__setattr__(self, "task_scale", read_only(np.ones(steps)))
        if self.level_scale is None:
            object.__setattr__(self, "level_scale", read_only(np.ones((steps, 0))))

    @property
    def final_error_norm(self) -> float:
        """‖e[K]‖₂ at the last step [task unit]."""
        return float(np.linalg.norm(self.error[-1]))

    def frame_placements(self, robot: Any = None) -> list[Any]:
        """The task frame's world placement at every step k = 0..K, as ``pin.SE3``.

        A pose task's are its values; for other tasks the frame is placed by forward
        kinematics of θ[k] on ``robot`` (anything :func:`clik_pin.load_robot` takes; by default
        the robot the result names in ``params["robot"]``).

        Raises:
            RobotLoadError: If the robot is needed and cannot be loaded (e.g. a ``pin.Model``
                built in code: pass it as ``robot``).
        """
        from clik_pin.poses import placements_of

        if self.params.get("task") == "pose" and self.x.shape[1] == 7 and robot is None:
            return placements_of(self.x, "pose")
        import pinocchio as pin

        from clik_pin.robot import load_robot

        model = load_robot(self.params.get("robot", "") if robot is None else robot).model
        data = model.createData()
        frame_id = model.getFrameId(str(self.params.get("frame")))
        placements = []
        for q in self.q:
            pin.framesForwardKinematics(model, data, q)
            placements.append(pin.SE3(data.oMf[frame_id]))
        return placements

    @property
    def n_steps(self) -> int:
        """K, the number of steps done (N for a complete run)."""
        return int(self.q.shape[0] - 1)

    @property
    def all_converged(self) -> bool:
        """Whether every step's implicit iteration converged."""
        return bool(np.all(self.converged))

    @property
    def max_abs_error(self) -> NDArray[np.float64]:
        """max_k |e_i[k]| per task axis, shape (dim,)."""
        return np.max(np.abs(self.error), axis=0)

    @property
    def max_error_norm(self) -> float:
        """max_k ‖e[k]‖₂ over the run, [task unit]."""
        return float(np.max(np.linalg.norm(self.error, axis=1)))

    @property
    def label(self) -> str:
        """A short label, e.g. ``"it α=10"`` or ``"theta=0.65 α=5 newton"``."""
        method = self.params.get("method", "?")
        if method == "theta":
            method = f"theta={self.params.get('theta')}"
        alpha = self.params.get("alpha")
        text = f"{method} α={alpha:g}" if isinstance(alpha, (int, float)) else str(method)
        solver = self.params.get("solver")
        if solver and solver != "fixed-point" and self.params.get("implicit"):
            text += f" {solver}"
        return text

    def summary(self) -> str:
        """A few lines for a terminal: errors per axis, iterations, convergence, stop."""
        lines = [f"{self.label}: {self.n_steps} of {self.params.get('n_steps', self.n_steps)} steps"]
        axes = ", ".join(f"{value:.3e}" for value in self.max_abs_error)
        lines.append(f"  max |error| per axis: [{axes}]   max ‖error‖: {self.max_error_norm:.3e}")
        if self.iterations.size and np.any(self.iterations > 0):
            text = (
                f"  implicit iterations per step: mean {np.mean(self.iterations):.1f}, "
                f"max {int(np.max(self.iterations))};"
                f" converged in {int(np.sum(self.converged))}/{self.converged.size} steps"
            )
            if not self.all_converged:
                text += f" (first failure at step k={int(np.argmin(self.converged))})"
            lines.append(text)
        elif self.iterations.size:
            lines.append("  explicit method: no implicit iteration")
        lines.extend(self._task_lines())
        limits = self.meta.get("limits") or {}
        if limits.get("message"):
            lines.append(f"  LIMITS: {limits['message']}")
        if self.diverged:
            lines.append(f"  STOPPED at step {self.stop_step}: {self.stop_reason}")
        for warning in self.warnings:
            lines.append(f"  WARNING ({warning['kind']}): {warning['message']}")
        lines.append(
            f"  status: {self.status} (final ‖error‖ {self.final_error_norm:.3e}, max {self.max_error_norm:.3e})"
        )
        return "\n".join(lines)

    def task_errors(self) -> list[dict[str, object]]:
        """Per task of a stack (``params["stack"]``): its name and its final and largest |error| per unit.

        Each entry has ``name``, ``level`` and, for each unit its axes have (``"m"``, ``"rad"``,
        ``""``), ``final`` and ``max``: the largest |e| over those axes at the last kept step
        and over the run. Empty for a run of one task.
        """
        out: list[dict[str, object]] = []
        for entry in self.params.get("stack") or []:
            start, stop = entry["rows"]
            units = entry.get("axis_units") or [""] * (stop - start)
            block = np.abs(self.error[:, start:stop])
            per_unit = {}
            for unit in dict.fromkeys(units):
                columns = [i for i, axis in enumerate(units) if axis == unit]
                per_unit[unit] = {"final": float(block[-1, columns].max()), "max": float(block[:, columns].max())}
            out.append({"name": entry["name"], "level": entry.get("level", 1), "errors": per_unit})
        return out

    def _task_lines(self) -> list[str]:
        """The summary's line per task of a stack."""
        lines = []
        for entry in self.task_errors():
            errors: dict[str, dict[str, float]] = entry["errors"]  # type: ignore[assignment]
            parts = [f"{values['final']:.3e} {unit or '(no unit)'} (max {values['max']:.3e})"
                     for unit, values in errors.items()]
            lines.append(f"  task {entry['name']} (level {entry['level']}): final |error| " + ", ".join(parts))
        return lines

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the result to ``path`` (``.npz`` is appended if missing), atomically.

        Raises:
            OutputError: If the file exists and ``overwrite`` is false, or the folder is not
                writable.
        """
        target = result_path(path)
        header = {"format": FORMAT, "format_version": FORMAT_VERSION, **self._header()}
        arrays = {name: getattr(self, name) for name in _ARRAYS + _OPTIONAL_ARRAYS}
        text = json.dumps(header, allow_nan=True, default=json_default)
        arrays["meta"] = np.frombuffer(text.encode(), dtype=np.uint8)
        return atomic_write(target, lambda handle: np.savez_compressed(handle, **arrays), overwrite=overwrite)

    def _header(self) -> dict[str, Any]:
        return {
            "diverged": self.diverged,
            "stop_step": self.stop_step,
            "stop_reason": self.stop_reason,
            "params": self.params,
            "meta": self.meta,
            "status": self.status,
            "warnings": list(self.warnings),
        }

    def equals(self, other: Result) -> bool:
        """Whether two results hold the same arrays (NaN equal to NaN) and parameters."""
        for item in fields(self):
            mine, theirs = getattr(self, item.name), getattr(other, item.name)
            if isinstance(mine, np.ndarray):
                if mine.shape != theirs.shape or not np.array_equal(mine, theirs, equal_nan=mine.dtype.kind == "f"):
                    return False
            elif mine != theirs:
                return False
        return True


def result_path(path: str | os.PathLike[str]) -> Path:
    """Where :meth:`Result.save` writes ``path``: with ``.npz`` appended if it lacks it."""
    target = Path(path)
    return target if target.suffix == ".npz" else target.with_name(target.name + ".npz")


def check_writable(target: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Check before a long computation that ``target`` could be written.

    Raises:
        OutputError: If ``target`` exists and ``overwrite`` is false, is a folder, or its
            nearest existing parent is not a writable folder.
    """
    target = Path(target)
    if target.is_dir():
        raise OutputError(f"{str(target)!r} is a folder; give a file name inside it")
    if target.exists() and not overwrite:
        raise OutputError(f"{str(target)!r} exists; pass overwrite=True to replace it")
    parent = target.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{str(parent)!r} is a file, not a folder; choose a folder for {target.name!r}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write to folder {str(parent)!r}; choose a writable folder")
    return target


def load_result(path: str | os.PathLike[str]) -> Result:
    """Read a result written by :meth:`Result.save`.

    Raises:
        ResultFileError: If the file is missing, truncated, or not a clik_pin result.
    """
    source = Path(path)
    if source.is_dir():
        raise ResultFileError(
            f"{str(source)!r} is a folder, not a result file; give the .npz written by `clik-pin run --out`"
        )
    if not source.is_file():
        raise ResultFileError(
            f"result file {str(source)!r} does not exist; give the .npz written by `clik-pin run --out`"
        )
    try:
        _check_unpacked_size(source)
        with np.load(source, allow_pickle=False) as archive:
            if "meta" not in archive.files:
                raise ResultFileError(f"{str(source)!r} is an .npz archive but not a clik_pin result (no 'meta' entry)")
            header = json.loads(archive["meta"].tobytes().decode())
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                found = header.get("format") if isinstance(header, dict) else type(header).__name__
                raise ResultFileError(f"{str(source)!r} is not a clik_pin result (format {found!r})")
            version = header.get("format_version")
            if not isinstance(version, int) or isinstance(version, bool) or version < 1:
                raise ResultFileError(
                    f"{str(source)!r} has no valid format_version; it is damaged or from another program"
                )
            if version > FORMAT_VERSION:
                raise ResultFileError(
                    f"{str(source)!r} has result format version {version!r}, this clik_pin reads up to "
                    f"{FORMAT_VERSION}; upgrade clik-pin"
                )
            absent = [key for key in _HEADER_KEYS if key not in header]
            if absent:
                raise ResultFileError(
                    f"{str(source)!r} has a header without {absent}; it is damaged or from another program"
                )
            missing = [name for name in _ARRAYS if name not in archive.files]
            if missing:
                raise ResultFileError(
                    f"{str(source)!r} is missing arrays {missing}; it is truncated or from another program"
                )
            _check_header(source, header)
            arrays = {name: archive[name] for name in _ARRAYS}
            optional = {name: archive[name] for name in _OPTIONAL_ARRAYS if name in archive.files}
        _check_shapes(source, arrays, optional)
        _check_values(source, {**arrays, **optional})
        status = header.get("status") or ("diverged" if header["diverged"] else "ok")
        if status not in STATUSES:
            raise ResultFileError(
                f"{str(source)!r} has an unknown status {status!r}; it is damaged or from a newer clik-pin"
            )
    except ResultFileError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, zlib.error, KeyError, TypeError, MemoryError,
            OverflowError, RecursionError, AttributeError, NotImplementedError) as error:
        # Damaged bytes surface from zipfile/zlib/numpy as any of these; all mean "not readable".
        raise ResultFileError(
            f"cannot read result file {str(source)!r} ({type(error).__name__}); "
            "it is truncated or not a clik_pin result"
        ) from None
    return Result(
        **arrays,
        diverged=bool(header["diverged"]),
        stop_step=header["stop_step"],
        stop_reason=header["stop_reason"],
        params=header["params"],
        meta=header["meta"],
        status=status,
        warnings=tuple(header.get("warnings") or ()),
        **optional,
    )


def _check_shapes(
    source: Path, arrays: dict[str, NDArray[Any]], optional: dict[str, NDArray[Any]] | None = None
) -> None:
    """Raise :class:`ResultFileError` unless the arrays have the shapes a result has."""
    rows = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
    per_state = ("q", "x", "x_desired", "error")
    per_step = ("iterations", "alteration", "ratio", "converged", "evaluations", "residual")
    bad = [name for name in per_state if arrays[name].ndim != 2 or arrays[name].shape[0] != rows]
    bad += [name for name in per_step if arrays[name].shape != (max(rows - 1, 0),)]
    optional = optional or {}
    saturated = optional.get("saturated")
    if saturated is not None and (saturated.ndim != 2 or saturated.shape[0] != max(rows - 1, 0)):
        bad.append("saturated")
    if "task_scale" in optional and optional["task_scale"].shape != (max(rows - 1, 0),):
        bad.append("task_scale")
    level_scale = optional.get("level_scale")
    if level_scale is not None and (level_scale.ndim != 2 or level_scale.shape[0] != max(rows - 1, 0)):
        bad.append("level_scale")
    if rows < 1 or bad:
        raise ResultFileError(
            f"{str(source)!r} has inconsistent arrays {bad or ['t']}; it is damaged or from another program"
        )


def _check_unpacked_size(source: Path) -> None:
    """Refuse, before anything is decompressed, an archive that would unpack to too much.

    The sizes come from the zip directory (which :mod:`zipfile` then holds each entry to) and
    from each ``.npy`` header (shape × item size must fit in its entry), so a small file that
    claims or inflates to gigabytes (a zip bomb) costs nothing.

    Raises:
        ResultFileError: If the archive has too many entries, unpacks to more than
            :data:`MAX_RESULT_BYTES` or half the free memory, or an array header claims more
            than its entry holds.
    """
    from clik_pin.validation import MEMORY_SHARE, available_memory

    with zipfile.ZipFile(source) as archive:
        entries = archive.infolist()
        if len(entries) > MAX_ENTRIES:
            raise ResultFileError(
                f"{str(source)!r} has {len(entries)} entries, a result has at most {MAX_ENTRIES}; "
                "it is not a clik_pin result"
            )
        total = sum(entry.file_size for entry in entries)
        limit = min(MAX_RESULT_BYTES, int(MEMORY_SHARE * available_memory()))
        if total > limit:
            raise ResultFileError(
                f"{str(source)!r} would unpack to {total} bytes, more than the {limit} a result may take here; "
                "it is not a clik_pin result (or one too large to load on this machine)"
            )
        for entry in entries:
            if not entry.filename.endswith(".npy"):
                continue
            with archive.open(entry) as handle:
                version = np.lib.format.read_magic(handle)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
                elif version in ((2, 0), (3, 0)):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
                else:
                    raise ResultFileError(f"{str(source)!r} has an array of unknown .npy version {version}")
            claimed = int(np.prod(shape, dtype=object)) * dtype.itemsize
            if claimed > entry.file_size:
                raise ResultFileError(
                    f"{str(source)!r}: array {entry.filename!r} claims {claimed} bytes in an entry of "
                    f"{entry.file_size}; it is damaged or crafted"
                )


def _check_header(source: Path, header: dict[str, Any]) -> None:
    """Raise :class:`ResultFileError` unless the header's entries have the types a result writes."""

    def bad(what: str) -> ResultFileError:
        return ResultFileError(f"{str(source)!r} has a header whose {what}; it is damaged or from another program")

    if not isinstance(header["diverged"], bool):
        raise bad(f"'diverged' is {header['diverged']!r}, not true/false")
    step = header["stop_step"]
    if step is not None and (isinstance(step, bool) or not isinstance(step, int) or step < 0):
        raise bad(f"'stop_step' is {step!r}, not a step number")
    if header["stop_reason"] is not None and not isinstance(header["stop_reason"], str):
        raise bad("'stop_reason' is not text")
    for name in ("params", "meta"):
        if not isinstance(header[name], dict):
            raise bad(f"{name!r} is a {type(header[name]).__name__}, not an object")
    params = header["params"]
    if "robot" in params and (not isinstance(params["robot"], str) or not params["robot"]):
        raise bad(f"'params.robot' is {params['robot']!r}, not a robot name or path")
    for name in ("frame", "task", "method", "solver"):
        if params.get(name) is not None and not isinstance(params[name], str):
            raise bad(f"'params.{name}' is {params[name]!r}, not text")
    for name in ("alpha", "theta", "dt"):
        value = params.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise bad(f"'params.{name}' is {value!r}, not a number")
    for name in ("n_steps",):
        value = params.get(name)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise bad(f"'params.{name}' is {value!r}, not an integer")
    if params.get("implicit") is not None and not isinstance(params["implicit"], bool):
        raise bad(f"'params.implicit' is {params['implicit']!r}, not true/false")
    if header.get("status") is not None and not isinstance(header["status"], str):
        raise bad("'status' is not text")
    warnings = header.get("warnings") or []
    if not isinstance(warnings, list):
        raise bad("'warnings' is not a list")
    for warning in warnings:
        if not isinstance(warning, dict) or not isinstance(warning.get("kind"), str) \
                or not isinstance(warning.get("message"), str):
            raise bad(f"warning {warning!r} is not an object with text 'kind' and 'message'")
        step = warning.get("step")
        if step is not None and (isinstance(step, bool) or not isinstance(step, int)):
            raise bad(f"warning step {step!r} is not a step number")


def _check_values(source: Path, arrays: dict[str, NDArray[Any]]) -> None:
    """Raise :class:`ResultFileError` unless every array is numeric and ``t`` and ``q`` are finite."""
    kinds = {name: array.dtype.kind for name, array in arrays.items()}
    wrong = [name for name, kind in kinds.items() if kind not in "biuf"]
    if wrong:
        raise ResultFileError(
            f"{str(source)!r} has non-numeric arrays {wrong}; it is damaged or from another program"
        )
    infinite = [name for name in ("t", "q") if not np.all(np.isfinite(arrays[name]))]
    if infinite:
        raise ResultFileError(
            f"{str(source)!r} has non-finite values in {infinite} (a run stores only finite θ); "
            "it is damaged or from another program"
        )
