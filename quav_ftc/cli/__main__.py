"""``python -m quav_ftc.cli ...``: the same as ``quav-ftc ...``."""

import sys

from quav_ftc.cli import main

sys.exit(main())
