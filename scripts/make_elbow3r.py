"""Generate urdf/elbow3r.urdf, the elbow arm of the paper (Sec. 4, Eqs. 47-49).

Usage:
    python scripts/make_elbow3r.py [--out PATH] [--l1 1.0] [--l2 1.0]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # run as a script from a source checkout
    sys.path.insert(0, str(REPO_ROOT))

from clik_pin.tools.screw import elbow3r_arm, write_urdf  # noqa: E402

DEFAULT_OUT = REPO_ROOT / "urdf" / "elbow3r.urdf"
ROBOT_NAME = "elbow3r"


def main(argv: Sequence[str] | None = None) -> int:
    """Write the elbow-arm URDF.

    Args:
        argv: Command-line arguments without the program name; ``None`` means
            ``sys.argv[1:]``.

    Returns:
        Exit status, 0 on success.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help="output file (default: urdf/elbow3r.urdf in the repository)",
    )
    parser.add_argument("--l1", type=float, default=1.0, help="segment length l1 [m]")
    parser.add_argument("--l2", type=float, default=1.0, help="segment length l2 [m]")
    args = parser.parse_args(argv)
    path = write_urdf(elbow3r_arm(l1=args.l1, l2=args.l2), args.out, name=ROBOT_NAME)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
