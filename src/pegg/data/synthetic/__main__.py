"""``python -m pegg.data.synthetic``: the ``pegg-synth`` command."""

import sys

from pegg.data.synthetic.cli import main

sys.exit(main())
