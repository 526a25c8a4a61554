"""A replay of one or several results of the same robot: :class:`Replay`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from clik_pin.exceptions import ClikError, InvalidArgument, RobotLoadError
from clik_pin.viewer.animation import MAX_FRAMES, key_indices, new_animation
from clik_pin.viewer.colors import PATH_COLOR, RGBA, arm_color, as_rgba
from clik_pin.viewer.scene import (
    DESIRED_PATH,
    ROOT,
    TARGET,
    ArmView,
    draw_marker,
    draw_polyline,
    draw_tube,
    scene_extent,
    set_background,
    set_camera,
    translation,
    unique_names,
)


@dataclass(frozen=True)
class RunView:
    """Where one result lives in the scene.

    Attributes:
        name: Its scene-tree name (the legend), e.g. ``"it α=10"``.
        color: Its arm and trace colour, RGBA in [0, 1].
        arm: Scene-tree path of its arm.
        trace: Scene-tree path of its end-effector trace.
        ee: Scene-tree path of its end-effector marker.
    """

    name: str
    color: RGBA
    arm: str
    trace: str
    ee: str


def check_result(result, index: int = 0) -> None:
    """Check that ``result`` has the shapes a replay needs.

    Args:
        result: A :class:`clik_pin.result.Result`.
        index: Its position in the list, for the message.

    Raises:
        InvalidArgument: A field has the wrong shape or ``t`` is not increasing.
    """
    where = f"result {index}"
    for name in ("t", "q", "x", "x_desired", "params"):
        if not hasattr(result, name):
            raise InvalidArgument(f"{where} has no `{name}`; expected a clik_pin Result")
    t = np.asarray(result.t, dtype=float)
    n = t.shape[0] if t.ndim == 1 else -1
    if n < 1:
        raise InvalidArgument(f"{where}: `t` must have shape (N+1,), got {t.shape}")
    if n > 1 and not np.all(np.diff(t) > 0):
        raise InvalidArgument(f"{where}: `t` must be strictly increasing")
    q = np.asarray(result.q)
    if q.ndim != 2 or q.shape[0] != n:
        raise InvalidArgument(f"{where}: `q` must have shape ({n}, nq), got {q.shape}")
    for name in ("x", "x_desired"):
        x = np.asarray(getattr(result, name))
        if x.ndim != 2 or x.shape[0] != n or x.shape[1] < 3:
            raise InvalidArgument(
                f"{where}: `{name}` must have shape ({n}, m) with m >= 3 "
                f"(position first), got {x.shape}"
            )
    if "robot" not in result.params:
        raise InvalidArgument(f"{where}: params has no 'robot' to load the arm from")


def load_replay_robot(spec):
    """Load the robot of a result with :func:`clik_pin.robot.load_robot`.

    Raises:
        RobotLoadError: The robot cannot be loaded (any failure is reported so).
    """
    from clik_pin.robot import load_robot

    try:
        return load_robot(spec)
    except RobotLoadError:
        raise
    except ClikError as exc:
        raise RobotLoadError(f"cannot load robot {spec!r} for the replay: {exc}") from exc
    except Exception as exc:  # noqa: BLE001 - any loader failure is the user's input
        raise RobotLoadError(f"cannot load robot {spec!r} for the replay: {exc}") from exc


class Replay:
    """Results of one robot, drawn side by side and animated at their time stamps.

    Args:
        results: One or more :class:`clik_pin.result.Result` of the same robot
            (``params["robot"]``), e.g. explicit Euler and implicit trapezoid at the
            same α.
        robot: The :class:`clik_pin.robot.Robot` to draw, or a spec for
            :func:`~clik_pin.robot.load_robot`; by default
            ``results[0].params["robot"]``.
        labels: Legend names, one per result; by default each ``result.label``.
        colors: Arm colours, one per result; by default :data:`ARM_COLORS`.

    Raises:
        InvalidArgument: No results, bad shapes, different robots, or ``q`` does not
            fit the robot.
        RobotLoadError: The robot cannot be loaded.
    """

    def __init__(
        self,
        results: Sequence,
        robot=None,
        *,
        labels: Sequence[str] | None = None,
        colors: Sequence[RGBA] | None = None,
    ) -> None:
        results = list(results)
        if not results:
            raise InvalidArgument("a replay needs at least one result")
        for i, result in enumerate(results):
            check_result(result, i)
        if robot is None:
            specs = [str(r.params["robot"]) for r in results]
            # the same URDF loaded by name and by path is the same robot: compare file contents
            if len({_robot_identity(r) for r in results}) > 1:
                raise InvalidArgument(
                    "results to compare must be of the same robot, got " + ", ".join(specs)
                )
            robot = results[0].params["robot"]
        if not hasattr(robot, "model"):
            robot = load_replay_robot(robot)
        nq = robot.model.nq
        for i, result in enumerate(results):
            if np.asarray(result.q).shape[1] != nq:
                raise InvalidArgument(
                    f"result {i}: `q` has {np.asarray(result.q).shape[1]} columns but "
                    f"robot {robot.name!r} has nq={nq}"
                )
        if labels is None:
            labels = [_label(r) for r in results]
        if len(labels) != len(results):
            raise InvalidArgument(f"{len(labels)} labels for {len(results)} results")
        if colors is None:
            colors = [arm_color(i) for i in range(len(results))]
        self.results = results
        self.robot = robot
        self.views = [
            RunView(name, as_rgba(color), f"{ROOT}/{name}/robot", f"{ROOT}/{name}/ee trace",
                    f"{ROOT}/{name}/ee")
            for name, color in zip(unique_names(labels), colors, strict=False)
        ]
        self._arms: list[ArmView] = []

    # -- drawing -----------------------------------------------------------------

    def extent(self) -> tuple[np.ndarray, float]:
        """Return the centre [m] and size [m] of everything the replay shows."""
        model = self.robot.model
        data = model.createData()
        clouds = []
        for r in self.results:
            clouds += [np.asarray(r.x)[:, :3], np.asarray(r.x_desired)[:, :3]]
            for k in key_indices(r.t, 50):
                pin.forwardKinematics(model, data, np.asarray(r.q[k], dtype=float))
                clouds.append(np.array([M.translation for M in data.oMi]))
        return scene_extent(clouds)

    def draw(self, vis, *, camera: bool = True) -> None:
        """Draw the arms, paths and markers, each at the first step.

        Args:
            vis: A ``meshcat.Visualizer`` (live server or
                :class:`~clik_pin.viewer.recorder.RecordingWindow`).
            camera: Also aim the camera at the scene.
        """
        center, size = self.extent()
        radius = 0.012 * size
        set_background(vis)
        if camera:
            set_camera(vis, center, size)
        first = self.results[0]
        draw_polyline(vis[DESIRED_PATH], np.asarray(first.x_desired)[:, :3], PATH_COLOR)
        draw_tube(vis[f"{DESIRED_PATH}/tube"], np.asarray(first.x_desired)[:, :3], 0.25 * radius, PATH_COLOR)
        draw_marker(vis[TARGET], radius, PATH_COLOR)
        vis[TARGET].set_transform(translation(np.asarray(first.x_desired)[0]))
        for i, result in enumerate(self.results[1:], start=1):
            if not np.allclose(result.x_desired, first.x_desired):
                view = self.views[i]
                draw_polyline(vis[f"{ROOT}/{view.name}/desired path"],
                              np.asarray(result.x_desired)[:, :3], PATH_COLOR)
        self._arms = []
        for view, result in zip(self.views, self.results, strict=True):
            arm = ArmView(vis, self.robot.model, self.robot.visual_model, view.arm, view.color)
            arm.display(result.q[0])
            self._arms.append(arm)
            draw_polyline(vis[view.trace], np.asarray(result.x)[:, :3], view.color)
            draw_marker(vis[view.ee], 0.7 * radius, view.color)
            vis[view.ee].set_transform(translation(np.asarray(result.x)[0]))

    def animation(self, vis, max_frames: int | None = MAX_FRAMES):
        """Return the replay as a ``meshcat.animation.Animation``.

        Key frames sit at each result's time stamps ``t - t[0]`` [s] (subsampled
        evenly beyond ``max_frames``); they move the arms, the end-effector markers
        and the target. Call :meth:`draw` first.

        Args:
            vis: The same visualizer :meth:`draw` drew into.
            max_frames: Most key frames per result, or ``None`` for every step.
        """
        if not self._arms:
            raise InvalidArgument("call Replay.draw(vis) before Replay.animation(vis)")
        anim = new_animation()
        for i, (view, arm, result) in enumerate(zip(self.views, self._arms, self.results, strict=True)):
            t = np.asarray(result.t, dtype=float)
            for k in key_indices(t, max_frames):
                frame = anim.at_frame(vis, float(t[k] - t[0]))
                arm.key(frame, result.q[k])
                frame[view.ee].set_transform(translation(np.asarray(result.x)[k]))
                if i == 0:
                    frame[TARGET].set_transform(translation(np.asarray(result.x_desired)[k]))
        return anim

    def show(self, vis, *, play: bool = True, max_frames: int | None = MAX_FRAMES) -> None:
        """Draw the replay into ``vis`` and load its animation there.

        Args:
            vis: A ``meshcat.Visualizer``.
            play: Start playing as soon as a browser shows it.
            max_frames: See :meth:`animation`.
        """
        self.draw(vis)
        vis.set_animation(self.animation(vis, max_frames), play=play, repetitions=1)

    def node_paths(self) -> list[str]:
        """Scene-tree paths (relative to ``/meshcat``) of the replay's own objects."""
        paths = [DESIRED_PATH, TARGET]
        for view in self.views:
            paths += [view.trace, view.ee]
        return paths


def _label(result) -> str:
    try:
        return str(result.label)
    except Exception:  # noqa: BLE001 - a label is cosmetic
        p = result.params
        return f"{p.get('method', 'run')} α={p.get('alpha', '?')}"



def _robot_identity(result) -> str:
    """What makes two results' robots the same: their URDF's SHA-256 when known, else the spec."""
    described = result.meta.get("robot") if isinstance(result.meta, dict) else None
    digest = described.get("urdf_sha256") if isinstance(described, dict) else None
    return f"sha256:{digest}" if digest else f"spec:{result.params['robot']}"
