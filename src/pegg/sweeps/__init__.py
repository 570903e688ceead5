"""Sweep results: one table and one chart per Hydra multirun, beside the paper's figures.

At the end of a multirun, :class:`SweepResults` (a Hydra callback, set up by the sweep configs in
``conf/sweep/``) collects every job's ``result.json`` into ``results.csv``, ``results.md`` and
``results.png`` in the sweep directory; the table is laid out like the paper's (``rows`` x
``columns`` override keys) when those are given, and is a list of runs sorted by score otherwise.
For an existing (e.g. interrupted) sweep::

    python -m pegg.sweeps logs/sweeps/ablation/2024-05-01_12-00-00

One module per job: :mod:`~pegg.sweeps.collect` (job folders -> records, ``results.csv``),
:mod:`~pegg.sweeps.table` (``results.md``), :mod:`~pegg.sweeps.chart` (``results.png``),
:mod:`~pegg.sweeps.callback` (the Hydra callback) and :mod:`~pegg.sweeps.rebuild` (an existing
sweep's files again; the command is :mod:`pegg.cli.sweeps`).
Scores in ``result.json`` are fractions in [0, 1]; the table and the chart show percent.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.sweeps.callback import OUTPUT_FILES, SweepResults, write_results
    from pegg.sweeps.collect import NO_RESULT, collect_results, parse_overrides
    from pegg.sweeps.rebuild import rebuild_results
    from pegg.sweeps.table import results_table

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`): the
#: command's ``--help`` loads neither Hydra nor matplotlib.
_EXPORTS = {
    "NO_RESULT": "pegg.sweeps.collect",
    "OUTPUT_FILES": "pegg.sweeps.callback",
    "SweepResults": "pegg.sweeps.callback",
    "collect_results": "pegg.sweeps.collect",
    "parse_overrides": "pegg.sweeps.collect",
    "rebuild_results": "pegg.sweeps.rebuild",
    "results_table": "pegg.sweeps.table",
    "write_results": "pegg.sweeps.callback",
}

__all__ = [
    "NO_RESULT",
    "OUTPUT_FILES",
    "SweepResults",
    "collect_results",
    "parse_overrides",
    "rebuild_results",
    "results_table",
    "write_results",
]

__getattr__ = lazy_exports(__name__, _EXPORTS)
