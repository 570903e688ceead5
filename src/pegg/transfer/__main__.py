"""``python -m pegg.transfer``: the command :mod:`pegg.cli.transfer`."""

import sys

from pegg.cli.transfer import main

sys.exit(main())
