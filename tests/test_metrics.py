"""The rectangle metric on cases whose answers are known by construction (docs/protocol.md
section 9)."""

import math

import numpy as np
import pytest
import torch

from pegg.geometry import Grasps, angle_difference, grasps_to_rectangles, rectangles_to_grasps
from pegg.iou import rectangle_iou_raster
from pegg.metrics import RectangleMetric, score_grasps

SIZE = 96
CENTRE = (48, 48)
LENGTH = 40.0  # opening; the detected jaw size is LENGTH / 2, as the ground truth's below


def rect(center=CENTRE, angle=0.0, length=LENGTH, jaw=LENGTH / 2) -> torch.Tensor:
    return torch.from_numpy(
        grasps_to_rectangles(
            np.array([center], dtype=np.float64),
            np.array([angle]),
            np.array([length]),
            np.array([jaw]),
        )
    )


def maps(peaks, size=SIZE):
    """Post-processed maps (1, S, S) with quality 1 (then 0.9, ...) at each ``(row, col, angle,
    length)`` of ``peaks``; angle and opening hold each peak's values at its pixel."""
    q, a, w = torch.zeros(3, 1, size, size)
    for i, (r, c, angle, length) in enumerate(peaks):
        q[0, r, c], a[0, r, c], w[0, r, c] = 1.0 - 0.1 * i, angle, length
    return q, a, w


def score(peaks, gt, **options):
    return RectangleMetric(**options).score(*maps(peaks), [gt])


def test_prediction_on_the_ground_truth_is_correct():
    s = score([(48, 48, 0.3, LENGTH)], rect(angle=0.3))
    assert s.correct.tolist() == [True]
    assert s.iou.item() == 1.0 and s.angle_error.item() == pytest.approx(0.0, abs=1e-5)


@pytest.mark.parametrize(
    ("degrees", "correct"), [(29, True), (31, False), (-29, True), (-31, False)]
)
def test_angle_test_accepts_29_and_rejects_31_degrees(degrees, correct):
    s = score([(48, 48, math.radians(degrees), LENGTH)], rect())
    assert s.correct.tolist() == [correct]


def test_at_31_degrees_the_iou_alone_would_pass():
    s = score([(48, 48, math.radians(31), LENGTH)], rect(), angle_threshold=45)
    assert s.correct.tolist() == [True] and s.iou.item() > 0.25


# Ground truth rows 38..58, columns 28..68 (integer corners); the prediction is shifted by s
# columns. Raster: (41 - s) x 21 shared points of 41 x 21 each, IoU = (41 - s) / (41 + s),
# above 1/4 while s < 24.6. Exact: IoU = (40 - s) / (40 + s), above 1/4 while s < 24.
@pytest.mark.parametrize(
    ("shift", "raster", "exact"), [(23, True, True), (24, True, False), (25, False, False)]
)
def test_shift_across_the_iou_threshold(shift, raster, exact):
    peak = [(48, 48 + shift, 0.0, LENGTH)]
    s_raster, s_exact = score(peak, rect()), score(peak, rect(), iou="exact")
    assert s_raster.correct.tolist() == [raster]
    assert s_exact.correct.tolist() == [exact]
    assert s_raster.iou.item() == pytest.approx((41 - shift) / (41 + shift))
    assert s_exact.iou.item() == pytest.approx((40 - shift) / (40 + shift))


def test_no_peak_above_threshold_is_wrong_without_error():
    q, a, w = maps([(48, 48, 0.0, LENGTH)])
    s = RectangleMetric().score(q * 0.1, a, w, [rect()])
    assert s.correct.tolist() == [False] and s.iou.item() == 0.0
    assert math.isnan(s.angle_error.item()) and torch.isnan(s.grasp).all()
    assert len(s.grasps[0]) == 0


def test_peak_near_the_border_is_ignored():
    gt = rect(center=(48, 12), angle=math.pi / 2)
    assert score([(48, 12, math.pi / 2, LENGTH)], gt).correct.tolist() == [False]


def test_top_k_counts_any_of_the_best_k_detections():
    peaks = [(30, 30, 1.0, LENGTH), (60, 65, 0.0, LENGTH)]  # the second one is on the GT
    gt = rect(center=(60, 65))
    assert score(peaks, gt).correct.tolist() == [False]
    s = score(peaks, gt, top_k=2)
    assert s.correct.tolist() == [True] and s.grasp[0, :2].tolist() == [60.0, 65.0]


def test_any_ground_truth_rectangle_may_match():
    gts = torch.cat([rect(center=(30, 30)), rect(angle=1.0), rect()])
    s = score([(48, 48, 0.0, LENGTH)], gts)
    assert s.correct.tolist() == [True] and s.iou.item() == 1.0


def test_image_without_ground_truth_is_wrong():
    s = score([(48, 48, 0.0, LENGTH)], torch.zeros(0, 4, 2))
    assert s.correct.tolist() == [False]


def test_targets_of_the_wrong_shape_are_rejected():
    with pytest.raises(ValueError, match=r"targets\[0\]"):
        score([(48, 48, 0.0, LENGTH)], torch.zeros(3, 2))


def test_state_sums_over_updates_and_resets():
    metric = RectangleMetric(keep_results=True)
    q1, a1, w1 = maps([(48, 48, 0.0, LENGTH)])
    q2, a2, w2 = maps([(48, 48, 1.2, LENGTH)])
    metric.update(
        torch.cat([q1, q2]), torch.cat([a1, a2]), torch.cat([w1, w2]), [rect(), rect()]
    )  # correct, wrong (angle)
    metric.update(q1, a1, w1, [rect()])  # correct
    assert (metric.correct.item(), metric.total.item()) == (2, 3)
    assert metric.compute().item() == pytest.approx(2 / 3)
    assert metric.results()["correct"].tolist() == [True, False, True]
    metric.reset()
    assert (metric.correct.item(), metric.total.item()) == (0, 0)
    assert len(metric.results()["correct"]) == 0


def test_scores_equal_the_per_rectangle_reference_loop():
    rng = np.random.default_rng(0)
    grasps, targets, want_correct, want_iou = [], [], [], []
    for _ in range(24):
        n = int(rng.integers(1, 10))
        gt = grasps_to_rectangles(
            rng.uniform(30, 60, (n, 2)),
            rng.uniform(-1.6, 1.6, n),
            rng.uniform(10, 40, n),
            rng.uniform(5, 20, n),
        )
        gt[: n // 2] = np.round(gt[: n // 2])
        m = int(rng.integers(0, 3))
        centres, angles, openings = (
            torch.from_numpy(x.astype(np.float32))
            for x in (
                rng.integers(30, 60, (m, 2)),
                rng.uniform(-1.6, 1.6, m),
                rng.uniform(10, 40, m),
            )
        )
        det = Grasps(centres, angles, openings, openings / 2)
        rects = grasps_to_rectangles(
            *(x.double().numpy() for x in (det.centres, det.angles, det.openings, det.jaws))
        )
        ious = [
            rectangle_iou_raster(p, g)
            for p, da in zip(rects, det.angles.tolist(), strict=True)
            for g, ga in zip(gt, rectangles_to_grasps(gt)[1], strict=True)
            if angle_difference(da, ga) <= math.pi / 6
        ]
        grasps.append(det)
        targets.append(torch.from_numpy(gt))
        want_correct.append(any(v > 0.25 for v in ious))
        want_iou.append(max(ious, default=0.0))
    s = score_grasps(grasps, targets)
    assert s.correct.tolist() == want_correct
    np.testing.assert_array_equal(s.iou.numpy(), want_iou)
    assert 0 < sum(want_correct) < len(want_correct)
