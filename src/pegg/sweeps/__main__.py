"""``python -m pegg.sweeps``: the command :mod:`pegg.cli.sweeps`."""

import sys

from pegg.cli.sweeps import main

sys.exit(main())
