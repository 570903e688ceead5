"""Images per second of ``RectangleMetric.update`` beside a per-rectangle reference loop.

The reference is the lineage's scoring: ``skimage.feature.peak_local_max`` for the best peak,
then for every ground-truth rectangle the angle test and ``pegg.iou.rectangle_iou_raster``
(rasterise both rectangles on a canvas and count) in a Python loop. Both score the same
synthetic batches (30 ground-truth rectangles scattered around an object, predictions near
them) and must agree on every decision. "scoring" times the IoU part alone (detections given),
"update" the whole of ``update`` (peak detection included). Each rate is the best of
``--repeats`` interleaved runs, which keeps a busy machine from favouring either side.

    python bench/bench_metric.py [--sizes 224 480] [--batch 8 32] [--images 128] [--device cpu]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
import torch
from scipy import ndimage as ndi
from skimage.feature import peak_local_max

from pegg.detection import detect_grasps
from pegg.geometry import angle_difference, grasps_to_rectangles, rectangles_to_grasps
from pegg.iou import rectangle_iou_raster
from pegg.metrics import RectangleMetric, score_grasps

N_GT = 30


def make_images(rng: np.random.Generator, size: int, n: int):
    """Post-processed maps ``(n, S, S)`` float32 and ``n`` ground-truth sets ``(30, 4, 2)``."""
    q = np.zeros((n, size, size), np.float32)
    angle, opening = np.zeros_like(q), np.zeros_like(q)
    targets = []
    rr, cc = np.mgrid[0:size, 0:size]
    for i in range(n):
        obj = size / 2 + rng.normal(0, size * 0.06, 2)
        centres = obj + rng.normal(0, size * 0.06, (N_GT, 2))
        angles = rng.uniform(-math.pi / 2, math.pi / 2, N_GT)
        openings = rng.uniform(0.08, 0.2, N_GT) * size
        targets.append(
            grasps_to_rectangles(centres, angles, openings, openings * rng.uniform(0.3, 0.6, N_GT))
        )
        # Quality blobs near three ground-truth centres; the strongest one decides.
        picks = rng.choice(N_GT, 3, replace=False)
        for rank, j in enumerate(picks):
            peak = centres[j] + rng.normal(0, size * 0.02, 2)
            d2 = (rr - peak[0]) ** 2 + (cc - peak[1]) ** 2
            q[i] = np.maximum(q[i], (0.9 - 0.2 * rank) * np.exp(-d2 / (2 * (size * 0.03) ** 2)))
        q[i] += ndi.gaussian_filter(rng.normal(0, 0.05, (size, size)), 2)
        angle[i] = angles[picks[0]] + rng.normal(0, 0.4)
        opening[i] = openings[picks[0]] * rng.uniform(0.6, 1.4)
    return q, angle, opening, targets


def reference_detect(q: np.ndarray, angle: np.ndarray, opening: np.ndarray):
    """The lineage's detection: best peak, ``length = opening[peak]``, jaw ``length / 2``."""
    out = []
    for i in range(len(q)):
        peaks = peak_local_max(q[i], min_distance=20, threshold_abs=0.2, num_peaks=1)
        openings = opening[i][tuple(peaks.T)].astype(np.float64)
        angles = angle[i][tuple(peaks.T)].astype(np.float64)
        out.append(
            (grasps_to_rectangles(peaks.astype(np.float64), angles, openings, openings / 2), angles)
        )
    return out


def reference_score(detections, targets) -> list[bool]:
    """The lineage's loop: each detection's best IoU over the ground truths (angle test, then
    raster IoU, per rectangle); correct when one is above 25 %."""
    out = []
    for (rects, angles), gt in zip(detections, targets, strict=True):
        gt_angles = rectangles_to_grasps(gt)[1]
        best = [
            max(
                (
                    rectangle_iou_raster(r, g)
                    for g, ga in zip(gt, gt_angles, strict=True)
                    if angle_difference(a, ga) <= math.pi / 6
                ),
                default=0.0,
            )
            for r, a in zip(rects, angles, strict=True)
        ]
        out.append(any(v > 0.25 for v in best))
    return out


def best_rates(runs: dict[str, tuple[Callable[[], object], int]], repeats: int) -> dict:
    """Images per second of each ``name: (function, images)``, best of interleaved repeats."""
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeats):
        for name, (fn, _) in runs.items():
            start = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - start)
    return {name: runs[name][1] / best[name] for name in runs}


def bench_size(rng, size: int, batch: int, n_images: int, n_ref: int, device, repeats: int):
    q, angle, opening, targets = make_images(rng, size, n_images)
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    chunks = [slice(i, i + batch) for i in range(0, n_images, batch)]
    maps = [tuple(torch.from_numpy(m[c]).to(device) for m in (q, angle, opening)) for c in chunks]
    gts = [[torch.from_numpy(t).to(device) for t in targets[c]] for c in chunks]
    metric = RectangleMetric().to(device)
    dets = [detect_grasps(*m) for m in maps]
    ref_dets = reference_detect(q[:n_ref], angle[:n_ref], opening[:n_ref])

    def update():
        for m, t in zip(maps, gts, strict=True):
            metric.update(*m, t)
        sync()

    def scoring():
        for d, t in zip(dets, gts, strict=True):
            score_grasps(d, t)
        sync()

    def reference_update():
        reference_score(
            reference_detect(q[:n_ref], angle[:n_ref], opening[:n_ref]), targets[:n_ref]
        )

    def reference_scoring():
        reference_score(ref_dets, targets[:n_ref])

    fast = [bool(x) for d, t in zip(dets, gts, strict=True) for x in score_grasps(d, t).correct]
    slow = reference_score(ref_dets, targets[:n_ref])
    if fast[:n_ref] != slow:
        raise SystemExit(f"{size} px: decisions differ from the reference")
    rates = best_rates(
        {
            "update": (update, n_images),
            "ref update": (reference_update, n_ref),
            "scoring": (scoring, n_images),
            "ref scoring": (reference_scoring, n_ref),
        },
        repeats,
    )
    for part in ("update", "scoring"):
        mine, ref = rates[part], rates[f"ref {part}"]
        print(f"{size:>5} {batch:>5} {part:>8} {mine:>12.0f} {ref:>14.0f} {mine / ref:>7.1f}x")
    return sum(slow), n_ref, sum(fast) / len(fast)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[224, 480])
    parser.add_argument(
        "--batch", type=int, nargs="+", default=[8, 32], help="images per update call"
    )
    parser.add_argument("--images", type=int, default=128, help="images per size (fast path)")
    parser.add_argument("--reference-images", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    print(
        f"device {device}, torch threads {args.threads}, {N_GT} ground-truth rectangles per "
        f"image; img/s = images per second, best of {args.repeats}"
    )
    print(
        f"{'size':>5} {'batch':>5} {'part':>8} {'pegg img/s':>12} {'reference img/s':>14} "
        f"{'ratio':>8}"
    )
    for size in args.sizes:
        for batch in args.batch:
            rng = np.random.default_rng(size)
            n_ref = min(args.reference_images, args.images)
            correct, n, accuracy = bench_size(
                rng, size, batch, args.images, n_ref, device, args.repeats
            )
        print(
            f"      {size} px: same decisions as the reference on {n} images ({correct} "
            f"correct); accuracy {accuracy:.3f} over {args.images}"
        )


if __name__ == "__main__":
    main()
