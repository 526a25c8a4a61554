"""Load a robot for clik_pin: a URDF file, an example-robot-data robot, or a ``pin.Model``.

A :class:`Robot` bundles the Pinocchio model with its visual geometry (for the viewer) and a
description of where it came from, so a result file can say which robot produced it and a
viewer can load it again.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from clik_pin.exceptions import FrameNotFound, RobotLoadError, UnknownName

#: Name of the bundled paper arm (Section 4 of the paper, eqs. 47-49).
ELBOW3R = "elbow3r"

_PACKAGE_DIR = Path(__file__).resolve().parent


def bundled_urdf_path() -> Path:
    """Path of the bundled elbow arm URDF.

    In an installed wheel the file ships as ``clik_pin/data/elbow3r.urdf``; in a source
    checkout it is ``urdf/elbow3r.urdf`` at the repository root.

    Raises:
        RobotLoadError: If neither file exists.
    """
    for candidate in (_PACKAGE_DIR / "data" / "elbow3r.urdf", _PACKAGE_DIR.parent / "urdf" / "elbow3r.urdf"):
        if candidate.is_file():
            return candidate
    raise RobotLoadError(
        "the bundled urdf/elbow3r.urdf is missing; reinstall clik-pin or regenerate it with "
        "`python scripts/make_elbow3r.py`"
    )


def example_robot_names() -> list[str]:
    """Names of the robots example-robot-data provides (e.g. ``panda``, ``ur5``)."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def loader_file(loader: Any) -> str:
    """The description file an example-robot-data loader class reads, relative to its model folder.

    E.g. ``"ur_description/urdf/ur5_robot.urdf"``; read from the class, without loading anything.
    """
    if getattr(loader, "urdf_filename", ""):
        parts = (loader.path, loader.urdf_subpath, loader.urdf_filename)
    else:
        parts = (loader.path, getattr(loader, "sdf_subpath", ""), getattr(loader, "sdf_filename", ""))
    return "/".join(str(part) for part in parts if part)


def names_other_robot(name: str, file: str) -> str | None:
    """Whether robot ``name`` would load the description ``file`` of another robot, and which.

    The robot a name stands for is its first word (``ur3`` in ``ur3_limited``, ``talos`` in
    ``talos_arm``). The file is that robot's when the word appears in its path, or when the word is
    a model number (letters and digits, e.g. ``ur3``, ``solo8``) whose letters appear there with no
    other number (``solo_description/robots/solo.urdf`` is ``solo8``'s, ``ur5_robot.urdf`` is not
    ``ur3``'s).

    Args:
        name: The requested name, e.g. ``"ur3"``.
        file: The file the name's loader reads (:func:`loader_file`).

    Returns:
        ``None`` when the file is the named robot's, else the robot the file is of (e.g. ``"ur5"``).
    """
    import re

    word = re.split(r"[_\-]", name.lower())[0]
    path = file.lower()
    model = re.fullmatch(r"([a-z]+)(\d+)", word)
    if re.search(rf"(?<![a-z0-9]){re.escape(word)}(?![0-9])", path) or model is None and word in path:
        return None
    if model is not None:
        letters, number = model.groups()
        others = sorted({m.group(1) for m in re.finditer(rf"(?<![a-z]){letters}(\d+)", path)} - {number})
        if not others and letters in path:
            return None
        if others:
            return letters + others[0]
    return Path(file).stem


@dataclass(frozen=True)
class NameCheck:
    """What an example-robot-data name loads (:func:`check_example_name`).

    Attributes:
        name: The name.
        file: The file its own loader reads (relative to the model folder).
        other: The robot that file is of when it is not the named one (e.g. ``"ur5"``), else ``None``.
        loader: The loader class clik_pin uses for the name: its own, or the one that reads the named
            robot's file (for a name whose own loader reads another robot's), or ``None`` (refused).
        note: For a corrected or refused name, what it loads and what to use instead; else ``""``.
    """

    name: str
    file: str
    other: str | None
    loader: type | None
    note: str


def check_example_name(name: str) -> NameCheck:
    """Check what example-robot-data's loader for ``name`` loads against the name.

    example-robot-data maps some names to another robot's loader (``ur3`` to its UR5 loader). Such a
    name is corrected when the package has a loader that reads the named robot's own file
    (``ur3_robot.urdf`` for ``ur3``), and refused otherwise.

    Args:
        name: A name in ``example_robot_data.robots_loader.ROBOTS``.

    Returns:
        The check, with the loader to use.
    """
    from example_robot_data import robots_loader
    from example_robot_data.utils import RobotLoader

    own = robots_loader.ROBOTS[name]
    file = loader_file(own)
    other = names_other_robot(name, file)
    if other is None:
        return NameCheck(name, file, None, own, "")
    candidates = sorted(
        (cls for cls in vars(robots_loader).values()
         if isinstance(cls, type) and issubclass(cls, RobotLoader)
         and Path(loader_file(cls)).stem.lower() in (name.lower(), f"{name.lower()}_robot")),
        key=lambda cls: cls.__name__,
    )
    instead = [n for n, cls in sorted(robots_loader.ROBOTS.items()) if loader_file(cls) == file and n != name]
    if candidates:
        fixed = loader_file(candidates[0])
        note = (f"example-robot-data's {name!r} loads {file}, a {other}; clik_pin loads {fixed} for {name!r}"
                + (f" (use {' or '.join(repr(n) for n in instead)} for the {other})" if instead else ""))
        return NameCheck(name, file, other, candidates[0], note)
    note = (f"example-robot-data's {name!r} loads {file}, a {other}, not a {name}; use "
            + (" or ".join(repr(n) for n in instead) + f" for the {other}, or " if instead else "")
            + f"give the path of the {name} URDF you mean")
    return NameCheck(name, file, other, None, note)


@dataclass(eq=False)
class Robot:
    """A Pinocchio model with its geometry and provenance.

    Attributes:
        model: The kinematic model.
        name: A short name, e.g. ``"elbow3r"`` or ``"panda"``.
        source: What to hand to :func:`load_robot` to load this robot again: a bundled or
            example-robot-data name, or an absolute URDF path; ``"<pin.Model>"`` for a model
            that came from the caller's code.
        urdf_path: The URDF file, if there is one.
        urdf_sha256: SHA-256 of the URDF file's bytes, if there is one.
        visual_model: Visual geometry, or ``None`` when unknown.
        collision_model: Collision geometry, or ``None`` when unknown.
        package_dirs: Folders searched for ``package://`` mesh paths.
        geometry_error: Why the geometry could not be loaded (e.g. a missing mesh file), or
            ``""``; kinematics do not need it, a viewer does (see :meth:`require_geometry`).
        srdf_path: The SRDF file with the robot's reference postures (``model.referenceConfigurations``),
            if there is one.
        srdf_posture: The reference posture the robot's package designates as its own (example-robot-data's
            ``ref_posture``, e.g. ``"half_sitting"``), or ``None``.
        note: What to know about the name, e.g. that example-robot-data's own ``ur3`` is a UR5
            and clik_pin loads the UR3 (:func:`check_example_name`); ``""`` for most robots.
    """

    model: pin.Model
    name: str
    source: str
    urdf_path: Path | None = None
    urdf_sha256: str | None = None
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    package_dirs: list[str] = field(default_factory=list)
    geometry_error: str = ""
    srdf_path: Path | None = None
    srdf_posture: str | None = None
    note: str = ""

    def require_geometry(self) -> pin.GeometryModel:
        """The visual model, for a viewer.

        Raises:
            RobotLoadError: If it could not be loaded (the message says why, e.g. which mesh
                file is missing) or the robot came without one.
        """
        if self.visual_model is not None:
            return self.visual_model
        if self.geometry_error:
            raise RobotLoadError(f"cannot load the geometry of {self.name!r}: {self.geometry_error}")
        raise RobotLoadError(
            f"robot {self.name!r} has no visual geometry; load it from a URDF or pass visual_model= with the pin.Model"
        )

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model, in model order."""
        return [frame.name for frame in self.model.frames]

    def frame_id(self, frame: str | int) -> int:
        """Index of a frame given by name or index.

        Raises:
            FrameNotFound: If there is no such frame; the message lists the frames.
        """
        return resolve_frame(self.model, frame)

    def describe(self) -> dict[str, object]:
        """JSON-ready provenance: name, source, URDF path and hash, nq and nv (and the name's note, if any)."""
        described: dict[str, object] = {
            "name": self.name,
            "source": self.source,
            "urdf_path": str(self.urdf_path) if self.urdf_path else None,
            "urdf_sha256": self.urdf_sha256,
            "nq": int(self.model.nq),
            "nv": int(self.model.nv),
        }
        if self.note:
            described["note"] = self.note
        return described


def resolve_frame(model: pin.Model, frame: str | int) -> int:
    """Index of ``frame`` (a name or an index) in ``model.frames``.

    Raises:
        FrameNotFound: If the frame does not exist; the message lists the frames.
    """
    if isinstance(frame, (int, np.integer)) and not isinstance(frame, (bool, np.bool_)):
        if 0 <= frame < model.nframes:
            return int(frame)
    elif isinstance(frame, str) and model.existFrame(frame):
        return int(model.getFrameId(frame))  # the first frame of that name, as the list's index()
    raise FrameNotFound(frame, [f.name for f in model.frames])


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code (urdfdom) writes to file descriptor 2, and Python's ``sys.stderr``.

    Yields a list that holds the captured text once the block has ended, so parse errors
    become part of our one-line message instead of noise above it.
    """
    captured: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2 (embedded interpreters): capture Python's only
        buffer = io.StringIO()
        with contextlib.redirect_stderr(buffer):
            yield captured
        captured.append(buffer.getvalue())
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        buffer = io.StringIO()
        try:
            with contextlib.redirect_stderr(buffer):
                yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.append(sink.read().decode(errors="replace") + buffer.getvalue())


def _first_error_line(text: str) -> str:
    """The first ``Error:`` line of urdfdom's output, without the prefix, or ``""``."""
    for line in text.splitlines():
        if line.strip().startswith("Error:"):
            return line.strip()[len("Error:") :].strip()
    return ""


def _load_urdf(path: Path, name: str, source: str) -> Robot:
    if path.is_dir():
        raise RobotLoadError(f"{str(path)!r} is a folder, not a URDF file; give the path of a .urdf file")
    if not path.is_file():
        raise RobotLoadError(f"URDF file {str(path)!r} does not exist; give an existing .urdf path or a robot name")
    package_dirs = [str(path.parent), str(path.parent.parent)]
    try:
        with _captured_stderr() as parser_output:
            model = pin.buildModelFromUrdf(str(path))
    except Exception as error:  # pinocchio raises ValueError/RuntimeError with long texts
        detail = _first_error_line("".join(parser_output))
        if not detail:
            detail = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise RobotLoadError(
            f"cannot parse URDF {str(path)!r}: {detail}; fix the file (it must be valid URDF XML)"
        ) from None
    visual_model = collision_model = None
    geometry_error = ""
    try:
        with _captured_stderr():
            visual_model = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=package_dirs)
            collision_model = pin.buildGeomFromUrdf(
                model, str(path), pin.GeometryType.COLLISION, package_dirs=package_dirs
            )
    except Exception as error:  # noqa: BLE001 - geometry is only needed by the viewer
        visual_model = collision_model = None
        text = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        geometry_error = f"{text} (searched {package_dirs}); fix the mesh paths in the URDF or put the meshes there"
    srdf = _sibling_srdf(path, model)
    return Robot(
        model=model,
        name=name,
        source=source,
        srdf_path=srdf,
        urdf_path=path,
        urdf_sha256=_sha256(path),
        visual_model=visual_model,
        collision_model=collision_model,
        package_dirs=package_dirs,
        geometry_error=geometry_error,
    )


def _sibling_srdf(urdf: Path, model: pin.Model) -> Path | None:
    """The SRDF of a URDF file (same stem, in its folder or a sibling ``srdf`` folder), its postures loaded.

    The reference postures (SRDF ``group_state``) go into ``model.referenceConfigurations`` by joint
    name (:func:`pinocchio.loadReferenceConfigurations`). An SRDF that does not parse is ignored:
    postures are a convenience, the kinematics do not need them.
    """
    for candidate in (urdf.with_suffix(".srdf"), urdf.parent.parent / "srdf" / f"{urdf.stem}.srdf"):
        if candidate.is_file():
            try:
                with _captured_stderr(), contextlib.redirect_stdout(io.StringIO()):
                    pin.loadReferenceConfigurations(model, str(candidate), False)
            except Exception:  # noqa: BLE001 - an unreadable SRDF only costs the named postures
                return None
            return candidate
    return None


def _load_example_robot(name: str) -> Robot:
    check = check_example_name(name)
    if check.loader is None:
        raise RobotLoadError(check.note)
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            loader = check.loader()
    except Exception as error:  # noqa: BLE001
        raise RobotLoadError(f"example-robot-data could not load {name!r}: {error}") from None
    wrapper = loader.robot
    path = Path(loader.df_path)
    srdf = getattr(loader, "srdf_path", None)
    designated = getattr(loader, "ref_posture", None)
    return Robot(
        model=wrapper.model,
        name=name,
        source=name,
        urdf_path=path if path.suffix == ".urdf" else None,
        urdf_sha256=_sha256(path) if path.is_file() else None,
        visual_model=wrapper.visual_model,
        collision_model=wrapper.collision_model,
        package_dirs=[str(loader.model_path)],
        srdf_path=Path(srdf) if srdf and Path(srdf).is_file() else None,
        srdf_posture=designated if srdf and isinstance(designated, str) else None,
        note=check.note,
    )


def load_robot(
    spec: str | Path | pin.Model | pin.RobotWrapper | Robot, *, visual_model: pin.GeometryModel | None = None
) -> Robot:
    """Load a robot.

    Args:
        spec: One of
            - ``"elbow3r"``: the paper's arm, bundled as ``urdf/elbow3r.urdf``;
            - a path to a URDF file (``str`` ending in ``.urdf`` or a ``Path``);
            - an example-robot-data name such as ``"panda"`` or ``"ur5"``
              (see :func:`example_robot_names`);
            - a ``pin.Model`` from the caller's own code (optionally with ``visual_model``);
            - a ``pin.RobotWrapper`` (its model and geometry);
            - a :class:`Robot`, returned as is.
        visual_model: Visual geometry to attach to a ``pin.Model`` spec.

    Returns:
        The loaded robot.

    Raises:
        RobotLoadError: If a URDF is missing or does not parse.
        UnknownName: If a name is neither bundled, nor a file, nor an example-robot-data robot.
    """
    if isinstance(spec, Robot):
        return spec
    if isinstance(spec, pin.Model):
        return Robot(model=spec, name=spec.name or "model", source="<pin.Model>", visual_model=visual_model)
    if isinstance(spec, pin.RobotWrapper):
        return Robot(
            model=spec.model,
            name=spec.model.name or "model",
            source="<pin.RobotWrapper>",
            visual_model=visual_model if visual_model is not None else spec.visual_model,
            collision_model=spec.collision_model,
        )
    if isinstance(spec, str) and spec.startswith("<pin."):
        raise RobotLoadError(
            f"this result was made with a {spec[1:-1]} built in code, which a file cannot name; "
            "pass that model (robot=model in Python) to use it again"
        )
    if isinstance(spec, Path) or (isinstance(spec, str) and (spec.endswith(".urdf") or "/" in spec)):
        path = Path(spec).expanduser().resolve()
        return _load_urdf(path, name=path.stem, source=str(path))
    if not isinstance(spec, str):
        raise UnknownName("robot", spec, [ELBOW3R], "give a robot name, a URDF path or a pin.Model")
    if spec == ELBOW3R:
        return _load_urdf(bundled_urdf_path(), name=ELBOW3R, source=ELBOW3R)
    names = example_robot_names()
    if spec in names:
        return _load_example_robot(spec)
    raise UnknownName("robot", spec, [ELBOW3R, *names], "or give the path of a .urdf file")
