"""``python -m pegg.sweeps``: see :mod:`pegg.sweeps.cli`."""

from pegg.sweeps.cli import main

main()
