"""``clik-pin replay``: replay result files in the browser (meshcat)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from clik_pin.exceptions import ClikError, OutputError, ResultFileError

EXAMPLES = """\
examples:
  clik-pin replay run.npz
      serve a live viewer on 127.0.0.1 and print its URL; Ctrl-C stops it
  clik-pin replay euler.npz trapezoid.npz --html compare.html
      write one self-contained page (plays offline from disk) comparing two runs:
      the second arm see-through over the first, the error of both plotted under them
  clik-pin replay euler.npz trapezoid.npz --html compare.html --side-by-side
      the same, with the arms side by side instead of over each other
  clik-pin replay run.npz --live --speed 0.5
      play the run step by step in the live viewer, at half speed
"""


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be an integer, got {text!r}") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 1..65535, got {value}")
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def add_parser(subparsers) -> None:
    """Add the ``replay`` subcommand to an ``argparse`` subparsers object."""
    parser = subparsers.add_parser(
        "replay",
        help="replay result files in the browser (meshcat)",
        description=(
            "Replay clik_pin results (.npz) of one robot in meshcat: the arm, the "
            "desired path (green), the actual end-effector trace (arm colour) and the "
            "target. Several files are drawn as differently coloured arms, all but the "
            "first see-through (or side by side with --side-by-side); the scene tree names "
            "them (/clik_pin/<label>/...). The --html page also shows a legend (robot, "
            "method, solver, alpha, status), the time t and step k, and the task error of "
            "every run over time, with its warnings on the time axis; click the plot to seek. A task "
            "stack's result shows each task in its own colour: its trace, its desired path, a legend "
            "line and its error curve(s) in its units."
        ),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("results", nargs="+", type=Path, metavar="RESULT.npz",
                        help="result files written by `clik-pin run`")
    parser.add_argument("--html", type=Path, metavar="OUT.html",
                        help="write one self-contained HTML replay instead of serving")
    parser.add_argument("--side-by-side", action="store_true",
                        help="compare runs side by side instead of over each other")
    parser.add_argument("--paused", action="store_true",
                        help="the --html page opens paused at t=0 instead of playing")
    parser.add_argument("--force", action="store_true", help="overwrite the --html file if it exists")
    parser.add_argument("--live", action="store_true",
                        help="play the runs step by step in the live viewer")
    parser.add_argument("--speed", type=_positive, default=1.0,
                        help="playback speed factor for --live (default: 1)")
    parser.add_argument("--port", type=_port, default=None,
                        help="web port on 127.0.0.1 (default: first free from 7000)")
    parser.add_argument("--zmq-port", type=_port, default=None,
                        help="ZeroMQ port on 127.0.0.1 (default: first free from 6000)")
    parser.add_argument("--max-frames", type=int, default=None,
                        help="most animation key frames per run (default: 2000)")
    parser.add_argument("--no-wait", action="store_true",
                        help="do not keep serving (or wait for a browser); for tests")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="print nothing but errors and, when serving, the viewer's URL")
    parser.set_defaults(func=run)


def _load(paths: list[Path]) -> list:
    from clik_pin.result import load_result

    results = []
    for path in paths:
        try:
            result = load_result(path)
        except ClikError:
            raise
        except Exception as exc:  # noqa: BLE001 - anything unreadable is a bad file
            raise ResultFileError(f"{str(path)!r} is not a clik_pin result: {exc}") from exc
        if not isinstance(result.params.get("robot"), str):
            raise ResultFileError(
                f"{str(path)!r} does not name its robot (params.robot); replay needs the robot: give a result "
                "written by `clik-pin run` or clik_pin.run"
            )
        results.append(result)
    return results


def run(args: argparse.Namespace) -> int:
    """Run ``clik-pin replay``; returns the exit code (ClikError is left to the CLI)."""
    from clik_pin.viewer import LiveReplay, ViewerServer, show_replay, write_replay_html
    from clik_pin.viewer.animation import MAX_FRAMES
    from clik_pin.viewer.colors import arm_color

    if args.html is not None and args.html.exists() and not args.force:
        raise OutputError(f"{str(args.html)!r} exists; pass --force to replace it")
    results = _load(args.results)
    if not args.quiet:
        _note_skeleton(results)
    max_frames = args.max_frames if args.max_frames is not None else MAX_FRAMES
    if args.html is not None:
        path = write_replay_html(results, args.html, max_frames=max_frames, play=not args.paused,
                                 layout="side-by-side" if args.side_by_side else "overlay")
        if not args.quiet:
            print(f"wrote {path}")
        return 0
    with ViewerServer(port=args.port, zmq_port=args.zmq_port) as server:
        vis = server.visualizer
        print(f"meshcat viewer: {server.web_url}", flush=True)
        if args.live:
            if not args.no_wait:
                if not args.quiet:
                    print("waiting for a browser to connect...", flush=True)
                vis.wait()
            from clik_pin.viewer.replay import Replay

            replay = Replay(results)  # checks shapes and robot; gives the labels
            for i, (result, view) in enumerate(zip(results, replay.views, strict=True)):
                live = LiveReplay(vis, replay.robot, label=view.name, color=arm_color(i),
                                  x_desired=None if view.tasks else result.x_desired)
                live.play(result, speed=float("inf") if args.no_wait else args.speed)
        else:
            show_replay(vis, results, max_frames=max_frames,
                        layout="side-by-side" if args.side_by_side else "overlay")
        if args.no_wait:
            return 0
        if not args.quiet:
            print("serving; press Ctrl-C to stop", flush=True)
        try:
            while server.running():
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("", flush=True)
            return 0
        print("clik-pin replay: error: the meshcat server stopped", file=sys.stderr)
        return 1


def _note_skeleton(results: list) -> None:
    """Say on stderr when the robot has no geometry and is drawn as a skeleton."""
    from clik_pin.viewer.replay import load_replay_robot
    from clik_pin.viewer.skeleton import NOTE

    robot = load_replay_robot(results[0].params["robot"])
    if robot.visual_model is None or robot.visual_model.ngeoms == 0:
        print(f"clik-pin replay: note: {NOTE}", file=sys.stderr)
