"""The paper's closed-loop table in simulation (``python -m pegg.sim.table``, the command
:mod:`pegg.cli.sim_table`).

Static, dynamic and clutter trials (:func:`pegg.sim.trials.run_trial`, fixed seeds) for each
shipped network (:mod:`pegg.models.shipped`) and the oracle, with the depth noise off (the
renderer's depth) and on (the stereo-like sensor), written as ``results.md`` / ``results.png``
laid out like the paper's table, the paper's real-robot figures beside ours.

- :mod:`~pegg.sim.table.cells`: one cell's trials, run and kept as
  ``<out>/cells/<network>__<noise>__<scenario>.csv`` (a rerun keeps the cells already complete);
- :mod:`~pegg.sim.table.report`: the table and chart, rebuilt from every cell file present, so
  runs with different trial counts (stated in each cell) add up in one folder.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.sim.table.cells import (
        NOISE,
        ORACLE,
        Cell,
        cell_path,
        finished_cell,
        read_cell,
        read_cells,
        run_cell,
        trained_noise,
    )
    from pegg.sim.table.report import PAPER, cell_text, table_markdown, write_chart, write_report

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "NOISE": "pegg.sim.table.cells",
    "ORACLE": "pegg.sim.options",
    "PAPER": "pegg.sim.table.report",
    "Cell": "pegg.sim.table.cells",
    "cell_path": "pegg.sim.table.cells",
    "cell_text": "pegg.sim.table.report",
    "finished_cell": "pegg.sim.table.cells",
    "read_cell": "pegg.sim.table.cells",
    "read_cells": "pegg.sim.table.cells",
    "run_cell": "pegg.sim.table.cells",
    "table_markdown": "pegg.sim.table.report",
    "trained_noise": "pegg.sim.table.cells",
    "write_chart": "pegg.sim.table.report",
    "write_report": "pegg.sim.table.report",
}

__all__ = [
    "NOISE",
    "ORACLE",
    "PAPER",
    "Cell",
    "cell_path",
    "cell_text",
    "finished_cell",
    "read_cell",
    "read_cells",
    "run_cell",
    "table_markdown",
    "trained_noise",
    "write_chart",
    "write_report",
]


__getattr__ = lazy_exports(__name__, _EXPORTS)
