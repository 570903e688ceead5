"""Scoring one frame: a network's grasps through both paths, the oracle's, and their scores.

A network runs exactly as on a user's real frame: :meth:`GraspPredictor.predict` on the
colour image and the sensor's depth (holes and all), once with the scene's intrinsics
(``metric``: plane fit, resampling to the network's training scale, tiles) and once without
(``crop``: the largest centred square resized to the input). The ``oracle`` is the antipodal
labeller (:func:`pegg.labeller.sample_grasps`) given the object mask (its connected components
as objects) and the same sensor depth, with the table depth from the fitted plane.

Scores of a frame's best-first grasps (frame pixels): whether the best is plausible, the
plausible share of the top :data:`TOP` (:mod:`pegg.plausibility` with its depth rules, judged
on the true depth and mask) and whether the best passes the rectangle metric against the labels
(:func:`pegg.metrics.score_grasps`).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from pegg.data.scenes import SceneFrame
from pegg.detection import TOP_K
from pegg.geometry import Grasps
from pegg.inference import GraspPredictor
from pegg.inference.files.images import fill_depth_holes
from pegg.inference.metric.plane import fit_plane
from pegg.inference.predictor import ScaleWarning
from pegg.labeller import sample_grasps
from pegg.metrics import score_grasps
from pegg.models.shipped import PREFIX, available_pretrained
from pegg.plausibility import grasp_slots, plausible_grasps
from pegg.transfer.options import PATHS

__all__ = [
    "ORACLE",
    "ORACLE_PATH",
    "PATHS",
    "TOP",
    "FrameScore",
    "NetworkEntry",
    "benchmark_networks",
    "oracle_grasps",
    "network_grasps",
    "score_frame",
]

TOP = TOP_K
"""How many of a frame's best grasps the plausible share judges (:data:`pegg.detection.TOP_K`)."""
ORACLE = "oracle"
"""The row of the antipodal labeller given the masks."""
ORACLE_PATH = "masks"
"""The oracle's path: what it is given beyond the frame."""


@dataclass(frozen=True)
class NetworkEntry:
    """A scored network: its row ``name`` and ``source`` (``pretrained:<name>`` or a path)."""

    name: str
    source: str


def benchmark_networks(
    ckpts: list[str] | None = None, shipped: list[str] | None = None
) -> list[NetworkEntry]:
    """Every shipped network (``shipped``: a subset of their names), then each of ``ckpts``
    (its row named by the path as given, so two ``best.ckpt`` stay apart)."""
    names = available_pretrained() if shipped is None else list(shipped)
    entries = [NetworkEntry(name, f"{PREFIX}{name}") for name in names]
    return entries + [NetworkEntry(str(ckpt), str(ckpt)) for ckpt in ckpts or []]


def network_grasps(
    predictor: GraspPredictor, frame: SceneFrame, k: int = TOP
) -> dict[str, tuple[Grasps, float]]:
    """The best ``k`` grasps (frame pixels, numpy) of ``frame`` through each of :data:`PATHS`
    and the seconds each took (``metric_unchecked`` comes from the ``metric`` call, and shares
    its seconds); the metric paths are missing when the network records no training scale."""
    paths: dict[str, tuple[Grasps, float]] = {}
    if predictor.scale is not None:
        start = time.perf_counter()
        found = predictor.predict(
            frame.rgb, frame.depth, k=k, intrinsics=frame.camera, sanity="off", colour_order="rgb"
        )
        seconds = time.perf_counter() - start
        assert found.unchecked is not None, "the jaw check is on by default"
        paths["metric"] = found.grasps.numpy(), seconds
        paths["metric_unchecked"] = found.unchecked.numpy(), seconds
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScaleWarning)
        cropped = predictor.predict(
            frame.rgb, frame.depth, k=k, sanity="off", colour_order="rgb"
        ).grasps
    paths["crop"] = cropped.numpy(), time.perf_counter() - start
    return paths


def oracle_grasps(frame: SceneFrame, seed: int, k: int = TOP) -> tuple[Grasps, float]:
    """The labeller's first ``k`` grasps of ``frame`` (module docstring) and the seconds taken;
    ``seed`` seeds its candidates."""
    start = time.perf_counter()
    depth = fill_depth_holes(frame.depth)
    _, objects = cv2.connectedComponents(frame.truth.mask.astype(np.uint8), connectivity=8)
    plane = fit_plane(depth, frame.camera, seed=seed)
    h, w = depth.shape
    corners = np.array([0, 0, h - 1, h - 1]), np.array([0, w - 1, 0, w - 1])
    table_depth = float(np.min(plane.depth_at(frame.camera, *corners)))
    rng = np.random.default_rng(seed)
    labels = sample_grasps(depth, objects, table_depth, frame.camera.fx, rng)
    best = labels.positives
    found = Grasps(
        *(np.asarray(getattr(best, f))[:k] for f in ("centres", "angles", "openings", "jaws"))
    )
    return found, time.perf_counter() - start


@dataclass(frozen=True)
class FrameScore:
    """One frame's scores: grasps found (at most :data:`TOP`), whether the best is plausible,
    the plausible share of the top :data:`TOP`, and whether the best passes the rectangle
    metric (``None``: the frame has no labels)."""

    grasps: int
    top1_plausible: bool
    top5_plausible_share: float
    correct: bool | None


def score_frame(frame: SceneFrame, grasps: Grasps, depth_rules: bool = True) -> FrameScore:
    """The :class:`FrameScore` of best-first ``grasps`` (frame pixels) on ``frame``; with
    ``depth_rules`` the plausibility's finger-footprint and antipodal rules apply (the
    frame's camera on the true depth), without them the mask-only score."""
    truth = frame.truth
    cameras = [frame.camera] if depth_rules else None
    plausible = plausible_grasps(
        *grasp_slots([grasps], TOP),
        truth.mask[None],
        truth.depth[None],
        truth.fx,
        cameras=cameras,
    )[0]
    correct = None
    if len(frame.rects):  # the protocol's rectangle metric scores the best grasp only

        def first(name: str) -> torch.Tensor:
            return torch.as_tensor(np.asarray(getattr(grasps, name), dtype=np.float64)[:1])

        best = Grasps(
            first("centres").reshape(-1, 2), first("angles"), first("openings"), first("jaws")
        )
        rects = torch.as_tensor(frame.rects, dtype=torch.float64)
        correct = bool(score_grasps([best], [rects]).correct[0])
    return FrameScore(min(len(grasps), TOP), bool(plausible[0]), float(plausible.mean()), correct)
