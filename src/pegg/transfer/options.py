"""The choices of the transfer benchmark: its sets, its default seed and scene count, and the
paths a frame takes to a network. Plain data without imports, so that ``pegg-transfer`` lists
them in its ``--help`` before it loads torch, pybullet or OpenCV (:mod:`pegg.transfer.sets`,
:mod:`pegg.transfer.scoring`)."""

from __future__ import annotations

__all__ = ["BENCHMARK_SEED", "DEFAULT_SCENES", "PATHS", "SETS"]

SETS = ("realistic", "transfer_sensor", "transfer_distance", "transfer_table", "transfer_objects")
"""The benchmark's sets: the training ranges (in distribution), then the held-out presets."""
BENCHMARK_SEED = 20
"""The scenes' seed: not the training sets' (``pegg-synth``'s default 0), so ``realistic`` here
is a held-out draw of the training ranges."""
DEFAULT_SCENES = 30
"""Scenes per set by default: with 8 networks about 12 minutes on 2 cores (the estimate
that `pegg-transfer` prints, :func:`pegg.transfer.benchmark.estimate_seconds`)."""
PATHS = ("metric", "metric_unchecked", "crop")
"""The ways a frame reaches a network: at its training scale (intrinsics) with the jaw
clearance check (:mod:`pegg.inference.metric.jaws`, what ``pegg-predict`` gives), the same without
it (the network's openings alone, from the same call), or centre-cropped."""
