"""Live mode: load results into a running viewer, or draw a run step by step."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from clik_pin.exceptions import InvalidArgument
from clik_pin.viewer.animation import MAX_FRAMES
from clik_pin.viewer.colors import PATH_COLOR, RGBA, arm_color, as_rgba, lighter
from clik_pin.viewer.replay import Replay, check_result, load_replay_robot
from clik_pin.viewer.scene import (
    DESIRED_PATH,
    ROOT,
    TARGET,
    ArmView,
    draw_marker,
    draw_polyline,
    safe_name,
    set_background,
    set_camera,
    translation,
)
from clik_pin.viewer.tasks import is_stack, task_tracks


def show_replay(vis, results: Sequence, robot=None, *, labels: Sequence[str] | None = None,
                play: bool = True, max_frames: int | None = MAX_FRAMES, layout: str = "overlay") -> Replay:
    """Draw ``results`` into a live visualizer and load their animation.

    Args:
        vis: A ``meshcat.Visualizer`` (e.g. :attr:`ViewerServer.visualizer`).
        results: Results of one robot.
        robot: Optional robot or spec; by default ``results[0].params["robot"]``.
        labels: Optional legend names.
        play: Start playing in the browser at once.
        max_frames: Most key frames per result.
        layout: ``"overlay"`` (all but the first arm see-through) or ``"side-by-side"``.

    Returns:
        The :class:`Replay` drawn.
    """
    replay = Replay(results, robot, labels=labels, layout=layout)
    replay.show(vis, play=play, max_frames=max_frames)
    return replay


class LiveReplay:
    """Draw a run while it is computed: call :meth:`step` once per step.

    The arm follows each configuration, the actual end-effector trace grows and the
    target marker moves to the desired position. :meth:`play` feeds a stored result
    through the same path at real speed.

    Args:
        vis: A ``meshcat.Visualizer`` (live server).
        robot: A :class:`clik_pin.robot.Robot` or a spec for ``load_robot``.
        label: Legend name in the scene tree (``/clik_pin/<label>/...``).
        color: Arm and trace colour, RGBA in [0, 1].
        x_desired: Optional whole desired path, shape (N+1, m >= 3), [m], drawn at
            once; :meth:`on_step` also moves the target along it.
        frame: Optional end-effector frame (name or index); with it :meth:`on_step`
            computes the actual position by forward kinematics.
        trace_every: Resend the growing trace every this many steps (>= 1).

    Raises:
        RobotLoadError: The robot cannot be loaded.
        InvalidArgument: ``trace_every`` < 1.
    """

    def __init__(self, vis, robot, *, label: str = "live", color: RGBA | None = None,
                 x_desired: npt.ArrayLike | None = None, frame: str | int | None = None,
                 trace_every: int = 1) -> None:
        if trace_every < 1:
            raise InvalidArgument(f"`trace_every` must be >= 1, got {trace_every}")
        if not hasattr(robot, "model"):
            robot = load_replay_robot(robot)
        self.vis = vis
        self.robot = robot
        self.name = safe_name(label)
        self.color = as_rgba(color) if color is not None else arm_color(0)
        self.trace_every = trace_every
        self.trace_path = f"{ROOT}/{self.name}/ee trace"
        self.ee_path = f"{ROOT}/{self.name}/ee"
        self._trace: list[np.ndarray] = []
        self._k = 0
        set_background(vis)
        self._radius = 0.01
        self._frame_id = None if frame is None else robot.frame_id(frame)
        self._data = robot.model.createData()
        self._x_desired = None if x_desired is None else np.asarray(x_desired, dtype=float)
        if x_desired is not None:
            xd = np.asarray(x_desired, dtype=float)
            if xd.ndim != 2 or xd.shape[1] < 3:
                raise InvalidArgument(f"`x_desired` must have shape (n, m>=3), got {xd.shape}")
            lo, hi = xd[:, :3].min(axis=0), xd[:, :3].max(axis=0)
            size = max(float(np.linalg.norm(hi - lo)), 0.5)
            set_camera(vis, (lo + hi) / 2, 1.5 * size)
            self._radius = 0.012 * size
            draw_polyline(vis[DESIRED_PATH], xd[:, :3], PATH_COLOR)
        draw_marker(vis[TARGET], self._radius, PATH_COLOR)
        self.arm = ArmView(vis, robot.model, robot.visual_model, f"{ROOT}/{self.name}/robot",
                           self.color)
        draw_marker(vis[self.ee_path], 0.7 * self._radius, self.color)

    def step(self, q: npt.ArrayLike, x: npt.ArrayLike | None = None,
             x_desired: npt.ArrayLike | None = None) -> None:
        """Show one step.

        Args:
            q: Configuration, shape (nq,).
            x: Actual task value, shape (m >= 3,), position first [m]; appended to
                the trace.
            x_desired: Desired task value, shape (m >= 3,); moves the target.
        """
        self.arm.display(q)
        if x_desired is not None:
            self.vis[TARGET].set_transform(translation(np.asarray(x_desired)[:3]))
        if x is not None:
            p = np.asarray(x, dtype=float)[:3]
            self._trace.append(p)
            self.vis[self.ee_path].set_transform(translation(p))
            if len(self._trace) >= 2 and self._k % self.trace_every == 0:
                draw_polyline(self.vis[self.trace_path], np.array(self._trace), self.color)
        self._k += 1

    __call__ = step

    def on_step(self, k: int, record) -> None:
        """Per-step callback for :func:`clik_pin.simulate.run` (``callback=live.on_step``).

        Shows θ[k+1] (``record.q``), with the end-effector position from forward
        kinematics of ``frame`` and the target at ``x_desired[k+1]`` when those were
        given.

        Args:
            k: The step index; the record holds θ[k+1].
            record: A :class:`clik_pin.integrators.base.StepRecord` (needs ``.q``).
        """
        import pinocchio as pin

        q = np.asarray(record.q, dtype=float)
        x = None
        if self._frame_id is not None:
            pin.framesForwardKinematics(self.robot.model, self._data, q)
            x = self._data.oMf[self._frame_id].translation.copy()
        xd = None
        if self._x_desired is not None and k + 1 < len(self._x_desired):
            xd = self._x_desired[k + 1]
        self.step(q, x, xd)

    def finish(self) -> None:
        """Send the complete trace (after the last :meth:`step`)."""
        if len(self._trace) >= 2:
            draw_polyline(self.vis[self.trace_path], np.array(self._trace), self.color)

    def play(self, result, speed: float = 1.0,
             sleep: Callable[[float], None] = time.sleep) -> None:
        """Feed a stored result through :meth:`step`, paced at its time stamps.

        A task stack's result is drawn task by task (see :mod:`clik_pin.viewer.tasks`): each
        task's desired path at once, and per step its trace and markers under
        ``/clik_pin/<label>/tasks/<task name>``; pass it without ``x_desired`` to the constructor.

        Args:
            result: A :class:`clik_pin.result.Result` of this robot.
            speed: Playback speed factor (2 is twice as fast); ``inf`` does not wait.
            sleep: The waiting function (tests pass a no-op).

        Raises:
            InvalidArgument: Bad result shapes or ``speed`` <= 0.
        """
        check_result(result)
        if not speed > 0:
            raise InvalidArgument(f"`speed` must be > 0, got {speed}")
        t = np.asarray(result.t, dtype=float)
        show = self._stack_steps(result) if is_stack(result) else None
        start = time.monotonic()
        for k in range(len(t)):
            if show is None:
                self.step(result.q[k], result.x[k], result.x_desired[k])
            else:
                show(k)
            due = (t[k] - t[0]) / speed - (time.monotonic() - start)
            if due > 0 and np.isfinite(due):
                sleep(due)
        self.finish()

    def _stack_steps(self, result) -> Callable[[int], None]:
        """Draw a stack result's tasks' desired paths and markers; return the per-step drawing."""
        tracks = task_tracks(self.robot.model, result)
        points = [p for track in tracks for p in (track.trace, track.desired) if p is not None]
        if points and self._x_desired is None:
            cloud = np.vstack(points)
            lo, hi = cloud.min(axis=0), cloud.max(axis=0)
            size = max(float(np.linalg.norm(hi - lo)), 0.5)
            set_camera(self.vis, (lo + hi) / 2, 1.5 * size)
            self._radius = 0.012 * size
        self.vis[TARGET].delete()  # each task has its own target
        self.vis[self.ee_path].delete()
        nodes = [f"{ROOT}/{self.name}/tasks/{safe_name(track.name)}" for track in tracks]
        for track, node in zip(tracks, nodes, strict=True):
            if track.desired is not None:
                draw_polyline(self.vis[f"{node}/desired path"], track.desired, lighter(track.color))
                draw_marker(self.vis[f"{node}/target"], 0.8 * self._radius, lighter(track.color))
            if track.trace is not None:
                draw_marker(self.vis[f"{node}/now"], 0.6 * self._radius, track.color)

        def show(k: int) -> None:
            self.arm.display(result.q[k])
            for track, node in zip(tracks, nodes, strict=True):
                if track.desired is not None:
                    self.vis[f"{node}/target"].set_transform(translation(track.desired[k]))
                if track.trace is not None:
                    self.vis[f"{node}/now"].set_transform(translation(track.trace[k]))
                    if k >= 1 and (k % self.trace_every == 0 or k == len(track.trace) - 1):
                        draw_polyline(self.vis[f"{node}/trace"], track.trace[: k + 1], track.color)

        return show
