"""Loader throughput: training samples per second for Cornell and Jacquard at input sizes 224 and
480 (RGB-D, augmentation on), per loader worker (``num_workers=0``) and with 2 workers.

Writes its own small datasets into a temporary folder (Cornell at 640x480 with derived depth
images, Jacquard at 1024x1024) and times one ``pcd_to_depth`` of a full 640x480 point cloud (the
one-off cost of ``CornellDataModule.prepare_data`` per sample)::

    python bench/bench_loaders.py [--samples 16] [--seconds 4]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from torch.utils.data import DataLoader

from pegg.data.cornell import CornellDataset, pcd_to_depth
from pegg.data.dataset import EpochSampler, GraspDataset, collate_grasps
from pegg.data.jacquard import JacquardDataset
from pegg.geometry import grasps_to_rectangles


def _photo(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A textured BGR picture (smooth blobs plus sensor noise), so PNGs decode like photos."""
    small = rng.integers(0, 256, (shape[0] // 16, shape[1] // 16, 3), dtype=np.uint8)
    image = cv2.resize(small, shape[::-1], interpolation=cv2.INTER_CUBIC).astype(np.int16)
    noise = rng.integers(-6, 7, image.shape, dtype=np.int16)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def _depth(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    return (0.7 + 0.0002 * rows + 0.01 * rng.random(shape)).astype(np.float32)


def _grasps(rng: np.random.Generator, count: int, center, spread: float, size: float):
    centers = np.asarray(center) + rng.normal(0, spread, (count, 2))
    angles = rng.uniform(-np.pi / 2, np.pi / 2, count)
    return centers, angles, rng.uniform(0.5, 1.5, count) * size, rng.uniform(0.3, 0.6, count) * size


def write_cornell(root: Path, samples: int, rng: np.random.Generator) -> None:
    shape = (480, 640)
    for i in range(samples):
        folder = root / f"{1 + i // 100:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        stem = f"pcd{100 + i:04d}"
        cv2.imwrite(str(folder / f"{stem}r.png"), _photo(rng, shape))
        cv2.imwrite(str(folder / f"{stem}d.tiff"), _depth(rng, shape))
        (folder / f"{stem}.txt").touch()  # depth already derived: the point cloud is not read
        rects = grasps_to_rectangles(*_grasps(rng, 9, (240, 320), 30, 50))
        lines = [f"{c:.2f} {r:.2f}" for rect in rects for r, c in rect]
        (folder / f"{stem}cpos.txt").write_text("\n".join(lines) + "\n")


def write_jacquard(root: Path, samples: int, rng: np.random.Generator) -> None:
    size = 1024
    for i in range(samples):
        obj = f"object{i // 5:03d}"
        folder = root / "Jacquard_Dataset_0" / obj
        folder.mkdir(parents=True, exist_ok=True)
        prefix = folder / f"{i % 5}_{obj}"
        cv2.imwrite(f"{prefix}_RGB.png", _photo(rng, (size, size)))
        cv2.imwrite(f"{prefix}_perfect_depth.tiff", _depth(rng, (size, size)))
        centers, angles, openings, jaws = _grasps(rng, 21, (512, 512), 80, 120)
        lines = [
            f"{c:.2f};{r:.2f};{-np.degrees(a):.2f};{length:.2f};{w:.2f}"
            for (r, c), a, length, w in zip(centers, angles, openings, jaws, strict=True)
        ]
        Path(f"{prefix}_grasps.txt").write_text("\n".join(lines) + "\n")


def write_point_cloud(path: Path, rng: np.random.Generator) -> None:
    """A full-frame Cornell PCD (about 5 % holes), as big as the real ones."""
    index = np.flatnonzero(rng.random(480 * 640) > 0.05)
    xyz = np.stack(
        [
            rng.normal(0, 300, len(index)),
            rng.normal(0, 300, len(index)),
            rng.uniform(600, 900, len(index)),
        ],
        axis=1,
    )
    header = (
        "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\n"
        f"TYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH {len(index)}\nHEIGHT 1\n"
        f"VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(index)}\nDATA ascii\n"
    )
    with open(path, "w") as f:
        f.write(header)
        np.savetxt(
            f,
            np.column_stack([xyz, np.zeros(len(index)), index]),
            fmt=["%.4f", "%.4f", "%.4f", "%d", "%d"],
        )


def throughput(dataset: GraspDataset, workers: int, seconds: float) -> float:
    """Training samples per second through a DataLoader (batch 8, augmentation on), timed for
    at least ``seconds`` after the first batch (worker start-up is not counted)."""
    sampler = EpochSampler(len(dataset), 0, num_samples=100_000)
    loader = DataLoader(
        dataset, batch_size=8, sampler=sampler, num_workers=workers, collate_fn=collate_grasps
    )
    iterator = iter(loader)
    next(iterator)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        count += len(next(iterator)["index"])
    rate = count / (time.perf_counter() - start)
    del iterator
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=16, help="samples written per format")
    parser.add_argument("--seconds", type=float, default=4.0, help="timing per measurement")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(prefix="pegg-bench-") as tmp:
        tmp = Path(tmp)
        write_cornell(tmp / "cornell", args.samples, rng)
        write_jacquard(tmp / "jacquard", args.samples, rng)
        write_point_cloud(tmp / "pcd0100.txt", rng)
        start = time.perf_counter()
        pcd_to_depth(tmp / "pcd0100.txt")
        pcd_seconds = time.perf_counter() - start

        print(
            f"{'dataset':<10}{'input':>7}{'samples/s (1 worker)':>24}{'samples/s (2 workers)':>24}"
        )
        for name in ("cornell", "jacquard"):
            for size in (224, 480):
                if name == "cornell":
                    dataset = CornellDataset(tmp / name, size, "rgbd", augment=True)
                else:
                    dataset = JacquardDataset(tmp / name, size, "rgbd", augment=True)
                one = throughput(dataset, 0, args.seconds)
                two = throughput(dataset, 2, args.seconds)
                print(f"{name:<10}{size:>7}{one:>24.1f}{two:>24.1f}")
        print(f"pcd_to_depth of one 640x480 point cloud: {pcd_seconds:.2f} s")


if __name__ == "__main__":
    main()
