"""The rectangle metric (Jiang et al. 2011) as scored by the reference implementations.

A detection is correct when, for at least one ground-truth rectangle of its image, the angle
difference (modulo pi) is at most ``angle_threshold`` degrees and the IoU is more than
``iou_threshold`` (``docs/protocol.md`` section 9). The default IoU is the pixel-set IoU of
the reference implementations (``pegg.iou.rectangle_iou_raster``), computed in batches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat

from pegg.detection import (
    MIN_DISTANCE_PX,
    THRESHOLD,
    Detection,
    detect_grasps,
    detect_outputs,
)
from pegg.geometry import Grasps, angle_difference, grasps_to_rectangles, rectangles_to_grasps
from pegg.iou import rectangle_iou_exact, rectangle_iou_raster_pairs

__all__ = ["IOU_KINDS", "RectangleMetric", "RectangleScores", "score_grasps"]

IOU_KINDS = ("raster", "exact")


@dataclass
class RectangleScores:
    """Per-image scores of a batch.

    ``correct`` ``(B,)`` bool; ``iou`` ``(B,)``: best IoU over the (detection, ground truth)
    pairs that pass the angle test (0 if none); ``angle_error`` ``(B,)`` degrees: the angle
    difference of that best pair (NaN when its IoU is 0); ``grasp`` ``(B, 5)``: the detection of
    that pair, else the best detection, as (row, col, angle rad, length px, jaw px) (NaN when the
    image has no detection); ``grasps``: all detections, one ``Grasps`` per image.
    """

    correct: torch.Tensor
    iou: torch.Tensor
    angle_error: torch.Tensor
    grasp: torch.Tensor
    grasps: list[Grasps]


def _concat_targets(
    targets: Sequence, batch: int, device: torch.device
) -> tuple[torch.Tensor, list[int]]:
    """Ground-truth corner sets concatenated ``(sum N_i, 4, 2)`` float64 on ``device``, and
    the ``N_i``; each set is checked to be ``(N_i, 4, 2)``."""
    if len(targets) != batch:
        raise ValueError(
            f"targets: expected {batch} rectangle sets (one per image), got {len(targets)}"
        )
    sets = []
    for i, t in enumerate(targets):
        t = t if isinstance(t, torch.Tensor) else torch.as_tensor(np.asarray(t))
        if t.dim() != 3 or tuple(t.shape[1:]) != (4, 2):
            raise ValueError(
                f"targets[{i}]: expected ground-truth corners (N, 4, 2) in (row, col), "
                f"got {tuple(t.shape)}"
            )
        sets.append(t if t.device == device else t.to(device))
    return torch.cat(sets).to(torch.float64), [len(t) for t in sets]


def _flat_index(counts: list[int], device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """Image index and slot within the image of each item of a concatenation."""
    image = [i for i, c in enumerate(counts) for _ in range(c)]
    slot = [j for c in counts for j in range(c)]
    return (
        torch.tensor(image, dtype=torch.long, device=device),
        torch.tensor(slot, dtype=torch.long, device=device),
    )


def _padded(
    values: torch.Tensor, image: torch.Tensor, slot: torch.Tensor, shape: tuple, fill: float
) -> torch.Tensor:
    out = values.new_full((*shape, *values.shape[1:]), fill)
    out[image, slot] = values
    return out


def score_grasps(
    grasps: Sequence[Grasps],
    targets: Sequence,
    iou_threshold: float = 0.25,
    angle_threshold: float = 30.0,
    iou: str = "raster",
) -> RectangleScores:
    """Score detections (one ``Grasps`` per image, best first) against ground-truth corners
    (one ``(N_i, 4, 2)`` (row, col) set per image). Angles in degrees, IoU as a fraction.

    All (detection, ground truth) pairs of a batch are scored together; pairs failing the angle
    test or whose bounding boxes are apart are skipped (their IoU is 0). Detected rectangles are
    built in float64 from the grasps, as the reference does.
    """
    if iou not in IOU_KINDS:
        raise ValueError(f"iou: expected one of {IOU_KINDS}, got {iou!r}")
    batch = len(grasps)
    if batch == 0:
        raise ValueError("score_grasps: empty batch (no images)")
    device = grasps[0].centres.device
    f64 = torch.float64
    gt_rects, gt_counts = _concat_targets(targets, batch, device)
    det_counts = [len(g) for g in grasps]
    n_det, n_gt = max(det_counts + [1]), max(gt_counts + [1])
    fields = [
        torch.cat([getattr(g, f) for g in grasps]).to(f64)
        for f in ("centres", "angles", "openings", "jaws")
    ]
    det_rows = torch.cat([fields[0], torch.stack(fields[1:], 1)], 1)  # row, col, angle, len, jaw
    det_rects = grasps_to_rectangles(*fields)
    d_img, d_slot = _flat_index(det_counts, device)
    g_img, g_slot = _flat_index(gt_counts, device)
    # Padding has a NaN angle, so it fails the angle test.
    det = _padded(det_rects, d_img, d_slot, (batch, n_det), 0.0)  # (B, K, 4, 2)
    det_angle = _padded(fields[1], d_img, d_slot, (batch, n_det), math.nan)
    gt = _padded(gt_rects, g_img, g_slot, (batch, n_gt), 0.0)  # (B, N, 4, 2)
    gt_angle = _padded(rectangles_to_grasps(gt_rects)[1], g_img, g_slot, (batch, n_gt), math.nan)

    angle_err = angle_difference(det_angle[:, :, None], gt_angle[:, None, :])  # (B, K, N)
    dlo, dhi, glo, ghi = det.amin(-2), det.amax(-2), gt.amin(-2), gt.amax(-2)
    apart = ((dlo[:, :, None] > ghi[:, None]) | (glo[:, None] > dhi[:, :, None])).any(-1)
    pair_ok = (angle_err <= math.radians(angle_threshold)) & ~apart
    b, k, n = pair_ok.nonzero(as_tuple=True)
    ious = torch.zeros(batch, n_det, n_gt, dtype=f64, device=device)
    if len(b):
        if iou == "raster":
            gt_first = torch.tensor([0] + gt_counts[:-1], device=device).cumsum(0)
            pairs = torch.stack([b * n_det + k, gt_first[b] + n], dim=1)
            ious[b, k, n] = rectangle_iou_raster_pairs(det.flatten(0, 1), gt_rects, pairs)
        else:
            ious[b, k, n] = rectangle_iou_exact(det[b, k], gt[b, n])
    flat = ious.flatten(1)
    best_iou, best = flat.max(1)
    best_k = torch.where(best_iou > 0, best // n_gt, 0)
    idx = torch.arange(batch, device=device)
    correct = (flat > iou_threshold).any(1)
    err = torch.rad2deg(angle_err[idx, best_k, best % n_gt])
    err = torch.where(best_iou > 0, err, math.nan)
    has_det = torch.tensor(det_counts, device=device) > 0
    offsets = torch.tensor([0] + det_counts[:-1], device=device).cumsum(0)
    grasp = torch.full((batch, 5), math.nan, dtype=f64, device=device)
    grasp[has_det] = det_rows[(offsets + best_k)[has_det]]
    return RectangleScores(correct, best_iou, err, grasp, list(grasps))


class RectangleMetric(Metric):
    """Grasp-detection accuracy: correct images / images (``compute`` returns a float tensor).

    ``update(quality, angle, opening_px, targets)`` takes post-processed maps ``(B, H, W)``
    (quality, angle in radians, opening in pixels, as ``pegg.encoding.postprocess`` gives) and one
    ground-truth corner set ``(N_i, 4, 2)`` (row, col) per image; it detects the ``top_k`` best
    grasps (``detect_grasps`` with ``min_distance`` and ``threshold``) and counts an image as
    correct when any of them matches (``grasps=``, e.g. from :meth:`detect`, gives detections
    already made, so a caller that needs them too detects once). ``iou="raster"`` (default)
    reproduces the reference implementations' pixel-set decisions; ``"exact"`` uses the
    polygons' exact IoU.

    With ``keep_results=True`` the per-image scores are also kept (list states, gathered across
    processes) and :meth:`results` returns them.
    """

    full_state_update = False
    higher_is_better = True
    is_differentiable = False
    correct: torch.Tensor
    total: torch.Tensor
    result_correct: list[torch.Tensor]
    result_iou: list[torch.Tensor]
    result_angle_error: list[torch.Tensor]
    result_grasp: list[torch.Tensor]

    def __init__(
        self,
        iou_threshold: float = 0.25,
        angle_threshold: float = 30.0,
        top_k: int = 1,
        iou: str = "raster",
        min_distance: int = MIN_DISTANCE_PX,
        threshold: float = THRESHOLD,
        keep_results: bool = False,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        if iou not in IOU_KINDS:
            raise ValueError(f"RectangleMetric: iou must be one of {IOU_KINDS}, got {iou!r}")
        if top_k < 1:
            raise ValueError(f"RectangleMetric: top_k must be >= 1, got {top_k}")
        self.iou_threshold = iou_threshold
        self.angle_threshold = angle_threshold
        self.top_k = top_k
        self.iou = iou
        self.min_distance = min_distance
        self.threshold = threshold
        self.keep_results = keep_results
        self.add_state("correct", torch.tensor(0), dist_reduce_fx="sum")
        self.add_state("total", torch.tensor(0), dist_reduce_fx="sum")
        if keep_results:
            for name in ("result_correct", "result_iou", "result_angle_error", "result_grasp"):
                self.add_state(name, [], dist_reduce_fx="cat")

    def detect(self, outputs: Sequence[torch.Tensor]) -> Detection:
        """Raw network outputs ``(quality, cos, sin, opening)`` post-processed and detected with
        this metric's settings (:func:`pegg.detection.detect_outputs`), for :meth:`update`."""
        return detect_outputs(
            outputs, k=self.top_k, min_distance=self.min_distance, threshold=self.threshold
        )

    def score(
        self,
        quality: torch.Tensor,
        angle: torch.Tensor,
        opening_px: torch.Tensor,
        targets: Sequence,
        grasps: list[Grasps] | None = None,
    ) -> RectangleScores:
        """Per-image scores of a batch, without touching the metric's state; ``grasps``: the
        detections of these maps when already made (:meth:`detect`), else detected here."""
        if grasps is None:
            grasps = detect_grasps(
                quality,
                angle,
                opening_px,
                k=self.top_k,
                min_distance=self.min_distance,
                threshold=self.threshold,
            )
        return score_grasps(grasps, targets, self.iou_threshold, self.angle_threshold, self.iou)

    def update(
        self,
        quality: torch.Tensor,
        angle: torch.Tensor,
        opening_px: torch.Tensor,
        targets: Sequence,
        grasps: list[Grasps] | None = None,
    ) -> None:
        scores = self.score(quality, angle, opening_px, targets, grasps)
        self.correct += scores.correct.sum().to(self.correct.device)
        self.total += len(scores.correct)
        if self.keep_results:
            self.result_correct.append(scores.correct)
            self.result_iou.append(scores.iou)
            self.result_angle_error.append(scores.angle_error)
            self.result_grasp.append(scores.grasp)

    def compute(self) -> torch.Tensor:
        return self.correct.float() / self.total

    def results(self) -> dict[str, torch.Tensor]:
        """Per-image scores in update order: ``correct`` ``(M,)``, ``iou`` ``(M,)``,
        ``angle_error`` ``(M,)`` degrees, ``grasp`` ``(M, 5)`` (see :class:`RectangleScores`)."""
        if not self.keep_results:
            raise RuntimeError("RectangleMetric.results() needs keep_results=True")
        if not self.result_correct:
            empty = torch.zeros(0, dtype=torch.float64, device=self.device)
            return {
                "correct": empty.bool(),
                "iou": empty,
                "angle_error": empty,
                "grasp": empty.reshape(0, 5),
            }
        return {
            "correct": dim_zero_cat(self.result_correct),
            "iou": dim_zero_cat(self.result_iou),
            "angle_error": dim_zero_cat(self.result_angle_error),
            "grasp": dim_zero_cat(self.result_grasp),
        }
