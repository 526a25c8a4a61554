"""The ``clik-pin`` command line: one parser, one module per subcommand.

Each subcommand module defines ``add_parser(subparsers)`` (which registers the subparser and
sets ``func``) and a ``run(args) -> int``. Only the module of the subcommand being run is
imported (the others are listed by name and help text, :data:`SUBCOMMANDS`), so
``clik-pin --version`` and ``clik-pin --help`` import neither NumPy nor Pinocchio.

Errors of the package's family become a one-line message on stderr and the error's
``exit_code``: 2 for usage errors (bad arguments, missing or foreign input files, outputs that
cannot or must not be written), 1 for failed runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from clik_pin._version import __version__
from clik_pin.exceptions import ClikError, OutputError

#: Subcommands and their one-line help, in the order ``--help`` lists them; each is the module
#: ``clik_pin.cli.<name>``, whose ``add_parser`` uses this help text.
SUBCOMMANDS: dict[str, str] = {
    "run": "run CLIK along a path with one method and save the trajectory",
    "replay": "replay result files in the browser (meshcat)",
    "robots": "list the robots, or the frames of one robot",
    "sweep": "run a grid of CLIK runs on any robot and path, in parallel or on Dask, one CSV row per run",
    "margins": "the gains at which each method stops being stable on a robot and path (bisection on α)",
    "paper": "reproduce the paper's Section 4: Figs. 1 and 2, stability margins, claims",
    "bound": "Theorem 1's bound on α along a run (η, ν from Pinocchio's kinematic Hessian)",
}

EPILOG = """examples:
  clik-pin run --scenario paper --method it --alpha 5 --out run.npz
  clik-pin run --robot urdf/elbow3r.urdf --frame ee --scenario paper --method theta --theta 0.65 --alpha 10
  clik-pin <command> --help
"""


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser; the subcommand named in ``argv`` (all of them if ``None``) in full.

    Args:
        argv: The arguments to be parsed: only the subcommand they name is imported and given
            its options; the others get a stub with their help text. ``None`` builds every one.
    """
    parser = argparse.ArgumentParser(
        prog="clik-pin",
        description="Closed-loop inverse kinematics with implicit integration (Drexler), on Pinocchio.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"clik-pin {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = set(SUBCOMMANDS) if argv is None else {next((word for word in argv if word in SUBCOMMANDS), "")}
    for name, help_text in SUBCOMMANDS.items():
        if name in chosen:
            importlib.import_module(f"clik_pin.cli.{name}").add_parser(subparsers)
        else:
            subparsers.add_parser(name, help=help_text)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 failed run, 2 usage error).

    It never raises for bad input or ``--help``, so it can be called in-process
    (``main(["run", "--help"])`` returns 0).
    """
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(words)
    try:
        args = parser.parse_args(words)
    except SystemExit as stop:  # argparse: --help/--version (0) or a usage error (2)
        if stop.code is None:
            return 0
        return stop.code if isinstance(stop.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    with _terminate_as_interrupt():
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    """Run the parsed subcommand; errors of the package become a message and its exit code."""
    try:
        return int(args.func(args) or 0)
    except ClikError as error:
        message = str(error)
        if isinstance(error, OutputError):  # the library's keyword is the command line's --force
            message = message.replace("pass overwrite=True", "pass --force")
        print(f"clik-pin {args.command}: error: {message}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early: not an error of ours
        try:  # so the interpreter's final flush does not fail again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 1
    except KeyboardInterrupt:
        print(f"clik-pin {args.command}: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print(f"clik-pin {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 128 + signal.SIGTERM


class _Terminated(BaseException):
    """SIGTERM arrived: unwinds like Ctrl-C, so a sweep writes its finished rows and children stop."""


@contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated` for the block (main thread, default handler only)."""
    import threading

    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) != signal.SIG_DFL:
        yield
        return

    def stop(signum: int, frame: object) -> None:
        raise _Terminated

    signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
