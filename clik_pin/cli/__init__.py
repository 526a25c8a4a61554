"""The ``clik-pin`` command line: one parser, one module per subcommand.

Each subcommand module defines ``add_parser(subparsers)`` (which registers the subparser and
sets ``func``) and a ``run(args) -> int``. Errors of the package's family become a one-line
message and exit code 1; usage errors exit with 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from clik_pin._version import __version__
from clik_pin.exceptions import ClikError, InvalidArgument

#: Subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[str, ...] = ("run", "robots")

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
    """Run the command line; returns the exit code (0 ok, 1 failed run, 2 usage error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InvalidArgument as error:
        print(f"clik-pin {args.command}: error: {error}", file=sys.stderr)
        return 2
    except ClikError as error:
        print(f"clik-pin {args.command}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"clik-pin {args.command}: interrupted", file=sys.stderr)
        return 130
