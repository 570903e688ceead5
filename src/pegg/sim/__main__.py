"""``python -m pegg.sim``: the command :mod:`pegg.cli.sim`."""

import sys

from pegg.cli.sim import main

sys.exit(main())
