"""The transfer benchmark: every shipped network, and any checkpoint given, scored
side by side on held-out synthetic sets whose sensor, camera distance, table or objects lie
outside the realistic training ranges (``pegg-transfer``; ``docs/results.md``).

- :mod:`pegg.transfer.sets`: the sets, generated once from ``pegg-synth`` presets and reused;
- :mod:`pegg.transfer.scoring`: one frame through a network's two paths (metric scale and
  centre crop) or the oracle, and its scores (plausibility, rectangle metric);
- :mod:`pegg.transfer.benchmark`: every frame of every set, and the per-set summaries;
- :mod:`pegg.transfer.report`: ``results.csv``, ``summary.csv``, ``results.md``, ``results.png``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pegg.lazy import lazy_exports

if TYPE_CHECKING:
    from pegg.transfer.benchmark import (
        FrameRecord,
        Summary,
        estimate_seconds,
        run_benchmark,
        summarise,
    )
    from pegg.transfer.options import BENCHMARK_SEED, DEFAULT_SCENES, PATHS, SETS
    from pegg.transfer.report import summary_table, write_report
    from pegg.transfer.scoring import ORACLE, NetworkEntry, benchmark_networks
    from pegg.transfer.sets import BenchmarkSet, ensure_set

#: Each public name and the module it is imported from on first use (:mod:`pegg.lazy`).
_EXPORTS = {
    "BENCHMARK_SEED": "pegg.transfer.options",
    "DEFAULT_SCENES": "pegg.transfer.options",
    "ORACLE": "pegg.transfer.scoring",
    "PATHS": "pegg.transfer.options",
    "SETS": "pegg.transfer.options",
    "BenchmarkSet": "pegg.transfer.sets",
    "FrameRecord": "pegg.transfer.benchmark",
    "NetworkEntry": "pegg.transfer.scoring",
    "Summary": "pegg.transfer.benchmark",
    "benchmark_networks": "pegg.transfer.scoring",
    "ensure_set": "pegg.transfer.sets",
    "estimate_seconds": "pegg.transfer.benchmark",
    "run_benchmark": "pegg.transfer.benchmark",
    "summarise": "pegg.transfer.benchmark",
    "summary_table": "pegg.transfer.report",
    "write_report": "pegg.transfer.report",
}

__all__ = [
    "BENCHMARK_SEED",
    "DEFAULT_SCENES",
    "ORACLE",
    "PATHS",
    "SETS",
    "BenchmarkSet",
    "FrameRecord",
    "NetworkEntry",
    "Summary",
    "benchmark_networks",
    "ensure_set",
    "estimate_seconds",
    "run_benchmark",
    "summarise",
    "summary_table",
    "write_report",
]


__getattr__ = lazy_exports(__name__, _EXPORTS)
