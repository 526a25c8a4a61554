"""The ``clik-pin`` command line: one parser, one module per subcommand.

Each subcommand module defines ``add_parser(subparsers)`` (which registers the subparser and
sets ``func``) and a ``run(args) -> int``. Errors of the package's family become a one-line
message on stderr and the error's ``exit_code``: 2 for usage errors (bad arguments, missing or
foreign input files, outputs that cannot or must not be written), 1 for failed runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from clik_pin._version import __version__
from clik_pin.exceptions import ClikError

#: Subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[str, ...] = ("run", "replay", "robots", "sweep", "paper", "bound")

EPILOG = """examples:
  clik-pin run --scenario paper --method it --alpha 5 --out run.npz
  clik-pin run --robot urdf/elbow3r.urdf --frame ee --scenario paper --method theta --theta 0.65 --alpha 10
  clik-pin <command> --help
"""


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser."""
    parser = argparse.ArgumentParser(
        prog="clik-pin",
        description="Closed-loop inverse kinematics with implicit integration (Drexler), on Pinocchio.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"clik-pin {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"clik_pin.cli.{name}").add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 failed run, 2 usage error).

    It never raises for bad input or ``--help``, so it can be called in-process
    (``main(["run", "--help"])`` returns 0).
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # argparse: --help/--version (0) or a usage error (2)
        if stop.code is None:
            return 0
        return stop.code if isinstance(stop.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except ClikError as error:
        print(f"clik-pin {args.command}: error: {error}", file=sys.stderr)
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
