"""``python -m clik_pin`` runs the command line."""

import sys

from clik_pin.cli import main

sys.exit(main())
