"""A replay of one or several results of the same robot: :class:`Replay`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from clik_pin.exceptions import ClikError, InvalidArgument, RobotLoadError
from clik_pin.viewer.animation import MAX_FRAMES, key_indices, new_animation
from clik_pin.viewer.colors import PATH_COLOR, RGBA, arm_color, as_rgba, lighter
from clik_pin.viewer.framing import Framing, frame_clouds, reach_points, side_by_side_offsets, view_direction
from clik_pin.viewer.scene import (
    DESIRED_PATH,
    ROOT,
    TARGET,
    ArmView,
    draw_marker,
    draw_polyline,
    draw_tube,
    safe_name,
    set_background,
    set_camera,
    translation,
    unique_names,
)
from clik_pin.viewer.tasks import TaskTrack, is_stack, task_tracks

#: How compared runs are laid out: drawn over each other (all but the first as
#: see-through ghosts) or side by side.
LAYOUTS = ("overlay", "side-by-side")
#: Opacity of the ghosted arms of an overlay comparison (all but the first run).
GHOST_OPACITY = 0.35


@dataclass(frozen=True)
class RunView:
    """Where one result lives in the scene.

    Attributes:
        name: Its scene-tree name (the legend), e.g. ``"it α=10"``.
        color: Its arm and trace colour, RGBA in [0, 1] (alpha < 1 for a ghost).
        group: Scene-tree path of its group (moved by ``offset``).
        arm: Scene-tree path of its arm.
        trace: Scene-tree path of its end-effector trace.
        ee: Scene-tree path of its end-effector marker.
        offset: World offset of the whole run, shape (3,), [m] (zero when overlaid).
        ghost: Whether the arm is drawn see-through (compared runs after the first).
        tasks: A task stack's tasks, each drawn on its own (empty for a run of one task,
            whose end effector is ``trace`` and ``ee``).
    """

    name: str
    color: RGBA
    group: str
    arm: str
    trace: str
    ee: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ghost: bool = False
    tasks: tuple[TaskTrack, ...] = ()

    def task_node(self, track: TaskTrack) -> str:
        """Scene-tree path of a task's group: ``<group>/tasks/<task name>``."""
        return f"{self.group}/tasks/{safe_name(track.name)}"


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
    stack = is_stack(result)  # a stack's tasks say where their values lie
    for name in ("x", "x_desired"):
        x = np.asarray(getattr(result, name))
        if x.ndim != 2 or x.shape[0] != n or (x.shape[1] < 3 and not stack):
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
        layout: ``"overlay"`` (default; compared arms after the first are see-through
            ghosts) or ``"side-by-side"`` (each run shifted across the view, with its
            own copy of the desired path).

    Raises:
        InvalidArgument: No results, bad shapes, different robots, ``q`` does not
            fit the robot, or an unknown ``layout``.
        RobotLoadError: The robot cannot be loaded.
    """

    def __init__(
        self,
        results: Sequence,
        robot=None,
        *,
        labels: Sequence[str] | None = None,
        colors: Sequence[RGBA] | None = None,
        layout: str = "overlay",
    ) -> None:
        if layout not in LAYOUTS:
            raise InvalidArgument(f"`layout` must be one of {', '.join(LAYOUTS)}, got {layout!r}")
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
        self.layout = layout
        #: Whether the runs stand apart (side by side needs two runs; one run is drawn as overlay).
        self.side_by_side = layout == "side-by-side" and len(results) > 1
        tracks = [tuple(task_tracks(robot.model, r, i)) for i, r in enumerate(results)]
        clouds = [np.vstack([reach_points(robot.model, r.q), *_world_points(r, t)])
                  for r, t in zip(results, tracks, strict=True)]
        direction = view_direction(np.vstack(clouds))
        if self.side_by_side:
            offsets = side_by_side_offsets(clouds, direction)
        else:
            offsets = [np.zeros(3)] * len(results)
        #: The camera's aim (see :mod:`clik_pin.viewer.framing`).
        self.framing: Framing = frame_clouds([c + o for c, o in zip(clouds, offsets, strict=True)], direction)
        self.views = []
        for i, (name, color, offset, run_tracks) in enumerate(
                zip(unique_names(labels), colors, offsets, tracks, strict=False)):
            ghost = layout == "overlay" and i > 0
            r, g, b, a = as_rgba(color)
            rgba: RGBA = (r, g, b, GHOST_OPACITY if ghost else a)
            x, y, z = (float(v) for v in offset)
            group = f"{ROOT}/{name}"
            self.views.append(RunView(name, rgba, group, f"{group}/robot", f"{group}/ee trace",
                                      f"{group}/ee", (x, y, z), ghost, run_tracks))
        self._arms: list[ArmView] = []

    # -- drawing -----------------------------------------------------------------

    def extent(self) -> tuple[np.ndarray, float]:
        """Return the centre [m] and size (diameter) [m] of everything the replay shows."""
        return self.framing.center, 2.0 * self.framing.radius

    @property
    def marker_radius(self) -> float:
        """Radius of the target and end-effector markers [m]."""
        return 0.024 * self.framing.radius

    def _targets(self) -> dict[int, str]:
        """Scene-tree path of the target marker(s) of runs of one task, by run index.

        One shared marker (the first such run's) overlaid, or one per run side by side; a
        stack's runs have a target per task instead (under their task nodes).
        """
        single = [i for i, view in enumerate(self.views) if not view.tasks]
        if self.side_by_side:
            return {i: f"{self.views[i].group}/target" for i in single}
        return {single[0]: TARGET} if single else {}

    def draw(self, vis, *, camera: bool = True, trace: bool = True) -> None:
        """Draw the arms, paths and markers, each at the first step.

        Args:
            vis: A ``meshcat.Visualizer`` (live server or
                :class:`~clik_pin.viewer.recorder.RecordingWindow`).
            camera: Also aim the camera at the scene (by shifting it, see
                :func:`~clik_pin.viewer.scene.set_camera`); the HTML page aims its camera itself.
            trace: Draw each run's whole end-effector trace as a polyline (the HTML page
                draws growing traces itself).
        """
        center, size = self.extent()
        radius = self.marker_radius
        set_background(vis)
        if camera:
            set_camera(vis, center, size)
        side_by_side = self.side_by_side
        first = None  # the first run of one task: its desired path is the shared one
        for view, result in zip(self.views, self.results, strict=True):
            vis[view.group].set_transform(translation(view.offset))
            if view.tasks:
                self._draw_tasks(vis, view, radius, trace)
                continue
            if first is None and not side_by_side:
                path_node = DESIRED_PATH
                first = np.asarray(result.x_desired)
            elif (side_by_side or first is None or np.shape(result.x_desired) != first.shape
                  or not np.allclose(result.x_desired, first)):
                path_node = f"{view.group}/desired path"
            else:
                continue
            points = np.asarray(result.x_desired)[:, :3]
            draw_polyline(vis[path_node], points, PATH_COLOR)
            draw_tube(vis[f"{path_node}/tube"], points, 0.2 * radius, PATH_COLOR)
        for i, target in self._targets().items():
            draw_marker(vis[target], radius, PATH_COLOR)
            vis[target].set_transform(translation(np.asarray(self.results[i].x_desired)[0]))
        self._arms = []
        for view, result in zip(self.views, self.results, strict=True):
            arm = ArmView(vis, self.robot.model, self.robot.visual_model, view.arm, view.color)
            arm.display(result.q[0])
            self._arms.append(arm)
            if view.tasks:
                continue
            if trace:
                draw_polyline(vis[view.trace], np.asarray(result.x)[:, :3], view.color)
            draw_marker(vis[view.ee], 0.7 * radius, view.color)
            vis[view.ee].set_transform(translation(np.asarray(result.x)[0]))

    def _draw_tasks(self, vis, view: RunView, radius: float, trace: bool) -> None:
        """Draw a stack run's tasks, each in its colour under ``<group>/tasks/<name>``.

        Per task: its desired path (lighter, a polyline and a thin tube) and a target marker
        on it, its trace (unless ``trace`` is false) and a marker at its current point.
        """
        for track in view.tasks:
            node = view.task_node(track)
            color = track.color
            if track.desired is not None:
                light = lighter(color)
                draw_polyline(vis[f"{node}/desired path"], track.desired, light)
                draw_tube(vis[f"{node}/desired path/tube"], track.desired, 0.2 * radius, light)
                draw_marker(vis[f"{node}/target"], 0.8 * radius, light)
                vis[f"{node}/target"].set_transform(translation(track.desired[0]))
            if track.trace is not None:
                if trace:
                    draw_polyline(vis[f"{node}/trace"], track.trace, color)
                draw_marker(vis[f"{node}/now"], 0.6 * radius, color)
                vis[f"{node}/now"].set_transform(translation(track.trace[0]))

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
        targets = self._targets()
        for i, (view, arm, result) in enumerate(zip(self.views, self._arms, self.results, strict=True)):
            t = np.asarray(result.t, dtype=float)
            for k in key_indices(t, max_frames):
                frame = anim.at_frame(vis, float(t[k] - t[0]))
                arm.key(frame, result.q[k])
                for track in view.tasks:
                    node = view.task_node(track)
                    if track.trace is not None:
                        frame[f"{node}/now"].set_transform(translation(track.trace[k]))
                    if track.desired is not None:
                        frame[f"{node}/target"].set_transform(translation(track.desired[k]))
                if not view.tasks:
                    frame[view.ee].set_transform(translation(np.asarray(result.x)[k]))
                if i in targets:
                    frame[targets[i]].set_transform(translation(np.asarray(result.x_desired)[k]))
        return anim

    def show(self, vis, *, play: bool = True, max_frames: int | None = MAX_FRAMES,
             camera: bool = True, trace: bool = True) -> None:
        """Draw the replay into ``vis`` and load its animation there.

        Args:
            vis: A ``meshcat.Visualizer``.
            play: Start playing as soon as a browser shows it.
            max_frames: See :meth:`animation`.
            camera: See :meth:`draw`.
            trace: See :meth:`draw`.
        """
        self.draw(vis, camera=camera, trace=trace)
        vis.set_animation(self.animation(vis, max_frames), play=play, repetitions=1)


def _label(result) -> str:
    try:
        return str(result.label)
    except Exception:  # noqa: BLE001 - a label is cosmetic
        p = result.params
        return f"{p.get('method', 'run')} α={p.get('alpha', '?')}"



def _world_points(result, tracks: Sequence[TaskTrack]) -> list[np.ndarray]:
    """The world points a run's camera must see [m].

    Its end-effector path and desired path, or for a stack each task's trace and desired path.
    """
    if not tracks:
        return [np.asarray(result.x)[:, :3], np.asarray(result.x_desired)[:, :3]]
    return [p for track in tracks for p in (track.trace, track.desired) if p is not None] or [np.zeros((1, 3))]


def _robot_identity(result) -> str:
    """What makes two results' robots the same: their URDF's SHA-256 when known, else the spec."""
    described = result.meta.get("robot") if isinstance(result.meta, Mapping) else None
    digest = described.get("urdf_sha256") if isinstance(described, Mapping) else None
    return f"sha256:{digest}" if digest else f"spec:{result.params['robot']}"
