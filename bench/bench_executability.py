"""The executability checks' cost: 20 candidates on a 1280x720 frame, one thread.

    python bench/bench_executability.py --repeats 200

The frame: a table 0.45 m below a camera looking straight down (``fx`` 920 px, about 0.5 mm
per pixel), twenty 30-60 mm boxes 15-45 mm tall; one candidate across each box with a
30-70 mm opening. Timed: :func:`pegg.executability.check_grasps` on the 20 candidates and
:func:`pegg.executability.object_labels` (once a frame, for the per-object suppression).
Medians and the 10th-90th percentiles of the thread's CPU time; the goal is <= 2 ms a frame
for the checks.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pegg.camera import PinholeCamera  # noqa: E402
from pegg.executability import check_grasps, object_labels  # noqa: E402
from pegg.geometry import Grasps  # noqa: E402
from pegg.inference.metric.plane import Plane  # noqa: E402


def scene(rng: np.random.Generator) -> tuple[np.ndarray, PinholeCamera, Plane, Grasps]:
    camera = PinholeCamera(1280, 720, 920.0, 920.0, 639.5, 359.5)
    plane = Plane(np.array([0.0, 0.0, 1.0]), 0.45, 1.0)
    height = np.zeros((720, 1280))
    centres, angles, openings = [], [], []
    for i in range(20):
        row, col = 90 + 140 * (i // 5), 130 + 250 * (i % 5)
        half = int(rng.integers(30, 60)) // 2
        height[row - half : row + half, col - half : col + half] = rng.uniform(0.015, 0.045)
        centres.append((row, col))
        angles.append(rng.uniform(-0.3, 0.3))
        openings.append((2 * half + 20) * 0.45 / 0.45)
    depth = (0.45 - height).astype(np.float32)
    n = len(centres)
    grasps = Grasps(
        np.array(centres, float), np.array(angles), np.array(openings), np.full(n, 40.0)
    )
    return depth, camera, plane, grasps


def spread(seconds: list[float]) -> str:
    ms = 1000 * np.asarray(seconds)
    low, high = np.percentile(ms, [10, 90])
    return f"median {np.median(ms):.2f} ms (10-90 %: {low:.2f}-{high:.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    depth, camera, plane, grasps = scene(np.random.default_rng(0))
    checks, labels = [], []
    result = check_grasps(grasps, depth, camera, plane)
    for _ in range(args.repeats):  # CPU time of this thread: a loaded machine waits less in it
        t0 = time.thread_time()
        check_grasps(grasps, depth, camera, plane)
        t1 = time.thread_time()
        object_labels(depth, camera, plane)
        t2 = time.thread_time()
        checks.append(t1 - t0)
        labels.append(t2 - t1)
    print(f"check_grasps, {len(grasps)} candidates: {spread(checks)}")
    print(f"object_labels, 1280x720: {spread(labels)}")
    reasons = ", ".join(sorted(set(result.reasons())))
    print(f"passed: {int(result.ok.sum())} of {len(grasps)} ({reasons})")


if __name__ == "__main__":
    main()
