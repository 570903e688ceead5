"""``python -m pegg.data.synthetic``: the ``pegg-synth`` command, :mod:`pegg.cli.synth`."""

import sys

from pegg.cli.synth import main

sys.exit(main())
