"""``python -m pegg.sim.table``: the command :mod:`pegg.cli.sim_table`."""

import sys

from pegg.cli.sim_table import main

sys.exit(main())
