"""``python -m uarm_tui``: the same as the ``uarm-tui`` command."""

import sys

from uarm_tui.cli import main

sys.exit(main())
