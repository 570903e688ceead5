"""The transfer benchmark: every network on every held-out set, both paths, one table.

:func:`run_benchmark` makes or reuses the sets (:mod:`pegg.transfer.sets`), reads each
frame once, runs every network through both paths and the oracle on it
(:mod:`pegg.transfer.scoring`), and returns one :class:`FrameRecord` per set, row and frame;
:func:`summarise` reduces them to one :class:`Summary` per set and row.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from tqdm import tqdm

from pegg.data.jacquard import jacquard_label_files
from pegg.data.scenes import SceneFrame, read_scene_frame, read_set_camera, scene_index
from pegg.geometry import Grasps
from pegg.inference import GraspPredictor
from pegg.transfer.scoring import (
    ORACLE,
    ORACLE_PATH,
    NetworkEntry,
    network_grasps,
    oracle_grasps,
    score_frame,
)
from pegg.transfer.sets import BenchmarkSet

__all__ = [
    "GENERATE_S",
    "ORACLE_S",
    "PREDICT_S",
    "FrameRecord",
    "Summary",
    "estimate_seconds",
    "run_benchmark",
    "summarise",
]

GENERATE_S = 0.5
"""Seconds to generate one 320 px scene on one core (measured here: 2-2.5 scenes/s)."""
PREDICT_S = {"metric": 0.6, "crop": 0.1}
"""Seconds per frame and network of each path on one core of this machine (PEGG-Net and
GR-ConvNet at 128 px: a plane fit of 0.1-0.15 s and 4-9 tiles; GG-CNN2 takes half)."""
ORACLE_S = 0.2
"""Seconds per frame of the oracle (plane fit and labeller)."""


def estimate_seconds(
    sets_to_make: int, sets: int, scenes: int, networks: int, oracle: bool, workers: int = 1
) -> float:
    """Rough wall-clock seconds of a run (the constants above)."""
    make = sets_to_make * scenes * GENERATE_S / max(1, workers)
    frames = sets * scenes
    return make + frames * (networks * sum(PREDICT_S.values()) + (ORACLE_S if oracle else 0.0))


@dataclass(frozen=True)
class FrameRecord:
    """A row's scores on one frame (``results.csv``): set, row (network or oracle), path,
    scene, grasps found, top-1 plausible, top-5 plausible share, rectangle metric (``None``
    without labels; empty for a path the network cannot take) and seconds."""

    set: str
    network: str
    path: str
    scene: str
    grasps: int
    top1_plausible: bool
    top5_plausible_share: float
    correct: bool | None
    seconds: float


@dataclass(frozen=True)
class Summary:
    """A row's rates on one set (fractions in [0, 1]; ``nan`` when not measured)."""

    set: str
    network: str
    path: str
    frames: int
    top1_plausible: float
    top5_plausible_share: float
    rectangle: float


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else math.nan


def summarise(records: Sequence[FrameRecord]) -> list[Summary]:
    """One :class:`Summary` per (set, network, path), in the records' order."""
    groups: dict[tuple[str, str, str], list[FrameRecord]] = {}
    for record in records:
        groups.setdefault((record.set, record.network, record.path), []).append(record)
    return [
        Summary(
            *key,
            len(group),
            _mean([float(r.top1_plausible) for r in group]),
            _mean([r.top5_plausible_share for r in group]),
            _mean([float(r.correct) for r in group if r.correct is not None]),
        )
        for key, group in groups.items()
    ]


def run_benchmark(
    sets: Sequence[BenchmarkSet],
    networks: Sequence[NetworkEntry],
    oracle: bool = True,
    device: str = "cpu",
    progress: bool = True,
    on_frame: Callable[[FrameRecord], None] | None = None,
) -> list[FrameRecord]:
    """Score ``networks`` (through :data:`PATHS`) and, with ``oracle``, the labeller on every
    frame of ``sets``; ``on_frame`` sees each record as it is made."""
    predictors = [(n.name, GraspPredictor(n.source, device=device)) for n in networks]
    records: list[FrameRecord] = []

    def keep(where: str, row: str, path: str, frame: SceneFrame, grasps: Grasps, s: float) -> None:
        score = score_frame(frame, grasps)
        record = FrameRecord(
            where,
            row,
            path,
            frame.name,
            score.grasps,
            score.top1_plausible,
            score.top5_plausible_share,
            score.correct,
            s,
        )
        records.append(record)
        if on_frame is not None:
            on_frame(record)

    for entry in sets:
        camera = read_set_camera(entry.root)
        assert camera is not None, f"{entry.root} is a pegg-synth set with camera.json"
        labels = jacquard_label_files(entry.root)
        for label in tqdm(labels, desc=entry.name, unit="scene", disable=not progress):
            frame = read_scene_frame(label, camera)
            for name, predictor in predictors:
                for path, (grasps, seconds) in network_grasps(predictor, frame).items():
                    keep(entry.name, name, path, frame, grasps, seconds)
            if oracle:
                grasps, seconds = oracle_grasps(frame, seed=scene_index(frame.name) or 0)
                keep(entry.name, ORACLE, ORACLE_PATH, frame, grasps, seconds)
    return records
