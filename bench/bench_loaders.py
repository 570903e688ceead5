"""Loader throughput, raw files against prepared datasets, side by side in one run.

Training samples per second (RGB-D, augmentation on, batch 8) for Cornell and Jacquard at input
sizes 224 and 480, read from the raw files and from a prepared dataset (``pegg.data.prepared``),
per loader worker (``num_workers=0``) and with 2 workers; the time per sample of each loader stage
(decode and crop or resize, normalisation, reading the prepared arrays, augmentation, target
drawing; batches are written in place, see ``GraspDataset.__getitems__``); the time to load one
epoch of the paper's schedule (8,000 samples) from the prepared datasets in the training process
and with 2 workers (start-up included); and, for comparison, how many samples per second a
PEGG-Net training step consumes at 224 px on this machine's device (``bench_precision.py``'s
step, fp32 and bf16 + channels_last).

Writes its own small datasets into a temporary folder (Cornell at 640x480 with derived depth
images, Jacquard at 1024x1024) and times one ``pcd_to_depth`` of a full 640x480 point cloud (the
one-off cost of ``CornellDataModule.prepare_data`` per sample)::

    python bench/bench_loaders.py [--samples 16] [--seconds 4] [--epoch 8000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from bench_precision import make_step
from torch.utils.data import DataLoader

from pegg.data.augment import sample_rng
from pegg.data.cornell import pcd_to_depth
from pegg.data.dataset import EpochSampler, GraspDataset, collate_grasps
from pegg.data.normalise import make_input, needs_depth, needs_rgb
from pegg.data.prepared import PreparedDataset, PreparedSettings, prepare_dataset, raw_dataset
from pegg.encoding import grasp_targets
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
    centres = np.asarray(center) + rng.normal(0, spread, (count, 2))
    angles = rng.uniform(-np.pi / 2, np.pi / 2, count)
    return centres, angles, rng.uniform(0.5, 1.5, count) * size, rng.uniform(0.3, 0.6, count) * size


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
        centres, angles, openings, jaws = _grasps(rng, 21, (512, 512), 80, 120)
        lines = [
            f"{c:.2f};{r:.2f};{-np.degrees(a):.2f};{length:.2f};{w:.2f}"
            for (r, c), a, length, w in zip(centres, angles, openings, jaws, strict=True)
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


def _init_worker(worker_id: int) -> None:
    cv2.setNumThreads(1)  # as the data modules do: one OpenCV thread per loader worker


class Keys:
    """Sampler keys (``EpochSampler``'s, ``samples`` at most) until :meth:`stop` is called, so a
    loader can be timed for a while and then finish its last batches and stop its workers."""

    def __init__(self, n: int, samples: int) -> None:
        self.sampler = EpochSampler(n, 0, num_samples=samples)
        self.stopped = False

    def stop(self) -> None:
        self.stopped = True

    def __len__(self) -> int:
        return len(self.sampler)

    def __iter__(self):
        for key in self.sampler:
            if self.stopped:
                return
            yield key


def loader(dataset: GraspDataset, workers: int, keys: Keys) -> DataLoader:
    """The training loader of the data modules: batch 8, epoch keys, spawned workers."""
    return DataLoader(
        dataset,
        batch_size=8,
        sampler=keys,
        num_workers=workers,
        collate_fn=collate_grasps,
        worker_init_fn=_init_worker if workers else None,
        multiprocessing_context="spawn" if workers else None,
    )


def throughput(dataset: GraspDataset, workers: int, seconds: float) -> float:
    """Training samples per second through the loader, timed for at least ``seconds`` after the
    first batch (worker start-up is not counted)."""
    keys = Keys(len(dataset), 1_000_000)
    iterator = iter(loader(dataset, workers, keys))
    next(iterator)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        count += len(next(iterator)["index"])
    rate = count / (time.perf_counter() - start)
    keys.stop()
    for _ in iterator:  # the batches already asked for; then the workers stop
        pass
    return rate


def epoch_seconds(dataset: GraspDataset, workers: int, samples: int) -> float:
    """Seconds to load ``samples`` training samples, worker start-up included."""
    start = time.perf_counter()
    for _ in loader(dataset, workers, Keys(len(dataset), samples)):
        pass
    return time.perf_counter() - start


def _ms(step, repeats: int) -> float:
    step(0)
    start = time.perf_counter()
    for i in range(repeats):
        step(i)
    return (time.perf_counter() - start) / repeats * 1000


def stages(raw: GraspDataset, ready: PreparedDataset, repeats: int = 16) -> dict[str, float]:
    """Milliseconds per sample of each loader stage, on the raw files and the prepared arrays."""
    n = len(raw)
    modality = raw.modality
    use = (needs_depth(modality), needs_rgb(modality))
    views = [raw.view(i, *use) for i in range(n)]
    inputs = [ready.network_input(i) for i in range(n)]
    augmented = [raw.augmentation(x, r, sample_rng(0, i, 0)) for i, (x, r) in enumerate(inputs)]
    return {
        "decode + crop/resize": _ms(lambda i: raw.view(i % n, *use), repeats),
        "normalise": _ms(lambda i: make_input(views[i % n].depth, views[i % n].rgb, modality), 50),
        "read prepared": _ms(lambda i: ready.network_input(i % n)[0].copy(), 50),
        "augment": _ms(lambda i: raw.augmentation(*inputs[i % n], sample_rng(0, i, 1)), 50),
        "targets": _ms(lambda i: grasp_targets(augmented[i % n][1], raw.input_size), 50),
    }


def appetite(size: int = 224, batch: int = 8) -> dict[str, float]:
    """PEGG-Net training samples per second (RGB-D, ``size`` px), fp32 and bf16 + channels_last,
    on the GPU when there is one, else on this machine's CPU cores."""
    torch.set_num_threads(os.cpu_count() or 1)
    device = "cuda" if torch.cuda.is_available() else "cpu"
    rates = {}
    for name, fast in (("fp32", False), ("bf16 + channels_last", True)):
        step = make_step("pegg", 4, size, batch, fast, device)
        times = [step() for _ in range(6 if device == "cuda" else 3)][1:]
        rates[f"{device} {name}"] = batch / statistics.median(times)
    torch.set_num_threads(1)
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=16, help="samples written per format")
    parser.add_argument("--seconds", type=float, default=4.0, help="timing per measurement")
    parser.add_argument("--epoch", type=int, default=8000, help="samples of the epoch timed")
    args = parser.parse_args()
    cv2.setNumThreads(1)  # per-worker figures: one thread, as in a loader worker
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory(prefix="pegg-bench-") as tmp:
        tmp = Path(tmp)
        write_cornell(tmp / "cornell", args.samples, rng)
        write_jacquard(tmp / "jacquard", args.samples, rng)
        write_point_cloud(tmp / "pcd0100.txt", rng)
        start = time.perf_counter()
        pcd_to_depth(tmp / "pcd0100.txt")
        pcd_seconds = time.perf_counter() - start

        rows, profiles = [], {}
        for name in ("cornell", "jacquard"):
            for size in (224, 480):
                depth = "perfect" if name == "jacquard" else None
                settings = PreparedSettings(name, size, "rgbd", depth)
                start = time.perf_counter()
                location = prepare_dataset(
                    settings, tmp / name, tmp / "prepared" / settings.tag, workers=2, progress=False
                )
                prepare_rate = args.samples / (time.perf_counter() - start)
                raw = raw_dataset(settings, tmp / name).subset(range(args.samples), augment=True)
                ready = PreparedDataset(location, augment=True)
                rates = [throughput(d, w, args.seconds) for w in (0, 2) for d in (raw, ready)]
                epochs = [epoch_seconds(ready, w, args.epoch) for w in (0, 2) if args.epoch]
                rows.append((name, size, *rates, prepare_rate, *(epochs or [float("nan")] * 2)))
                profiles[f"{name} {size}"] = stages(raw, ready)

        print("samples/s, RGB-D, augmentation on, batch 8 (x: prepared over raw)")
        print(
            f"{'dataset':<10}{'input':>6}{'raw 1w':>9}{'prep 1w':>9}{'x':>7}{'raw 2w':>9}"
            f"{'prep 2w':>9}{'x':>7}{'prepare/s':>11}{'epoch s 1w':>12}{'epoch s 2w':>12}"
        )
        for name, size, raw1, ready1, raw2, ready2, prepare_rate, epoch1, epoch2 in rows:
            print(
                f"{name:<10}{size:>6}{raw1:>9.1f}{ready1:>9.1f}{ready1 / raw1:>7.1f}{raw2:>9.1f}"
                f"{ready2:>9.1f}{ready2 / raw2:>7.1f}{prepare_rate:>11.1f}{epoch1:>12.1f}"
                f"{epoch2:>12.1f}"
            )
        print(f"(epoch: {args.epoch} prepared samples; 1w: in the training process)")
        print("\nms per sample and stage, one thread")
        names = list(next(iter(profiles.values())))
        print(f"{'stage':<22}" + "".join(f"{key:>15}" for key in profiles))
        for stage in names:
            print(f"{stage:<22}" + "".join(f"{p[stage]:>15.2f}" for p in profiles.values()))
        print(f"\npcd_to_depth of one 640x480 point cloud: {pcd_seconds:.2f} s")
        print("PEGG-Net training at 224 px, batch 8, samples/s:", end="")
        print("".join(f"  {k} {v:.1f}" for k, v in appetite().items()))


if __name__ == "__main__":
    main()
