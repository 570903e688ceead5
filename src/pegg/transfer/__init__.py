"""The transfer benchmark: every shipped network, and any checkpoint given, scored
side by side on held-out synthetic sets whose sensor, camera distance, table or objects lie
outside the realistic training ranges (``pegg-transfer``; ``docs/results.md``).

- :mod:`pegg.transfer.sets`: the sets, generated once from ``pegg-synth`` presets and reused;
- :mod:`pegg.transfer.scoring`: one frame through a network's two paths (metric scale and
  centre crop) or the oracle, and its scores (plausibility, rectangle metric);
- :mod:`pegg.transfer.benchmark`: every frame of every set, and the per-set summaries;
- :mod:`pegg.transfer.report`: ``results.csv``, ``summary.csv``, ``results.md``, ``results.png``.
"""

from pegg.transfer.benchmark import FrameRecord, Summary, estimate_seconds, run_benchmark, summarise
from pegg.transfer.report import summary_table, write_report
from pegg.transfer.scoring import ORACLE, PATHS, NetworkEntry, benchmark_networks
from pegg.transfer.sets import BENCHMARK_SEED, DEFAULT_SCENES, SETS, BenchmarkSet, ensure_set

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
