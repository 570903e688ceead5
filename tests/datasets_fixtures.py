"""Writers of tiny datasets in the real Cornell and Jacquard layouts, for the data tests (and the
loader benchmark). Rectangles are ``(N, 4, 2)`` (row, col) pixels; depth is in metres."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from pegg.geometry import grasps_to_rectangles

PCD_HEADER = """\
# .PCD v.7 - Point Cloud Data file format
FIELDS {fields}
SIZE {sizes}
TYPE {types}
COUNT {counts}
WIDTH {n}
HEIGHT 1
VIEWPOINT 0 0 0 1 0 0 0
POINTS {n}
DATA ascii
"""

# A direction of unit norm: a point at depth d (mm) is d * (0.6, 0, 0.8), so its norm is d.
_DIRECTION = np.array([0.6, 0.0, 0.8])


def gradient_rgb(shape: tuple[int, int]) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB with R = column, G = row, B = 7 (to check crops)."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    return np.stack([cols % 256, rows % 256, np.full(shape, 7)], axis=-1).astype(np.uint8)


def write_rgb(path: Path, rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def write_pcd(
    path: Path,
    xyz: np.ndarray,
    index: np.ndarray,
    fields: Sequence[str] = ("x", "y", "z", "rgb", "index"),
) -> None:
    """A Cornell-style ASCII PCD v0.7 file; ``xyz`` ``(P, 3)`` mm, ``index`` ``(P,)`` pixels."""
    columns = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "index": index}
    columns["rgb"] = np.full(len(index), 4.2108e06)
    data = np.stack([columns[name] for name in fields], axis=1)
    header = PCD_HEADER.format(
        fields=" ".join(fields),
        sizes=" ".join("4" for _ in fields),
        types=" ".join("U" if f == "index" else "F" for f in fields),
        counts=" ".join("1" for _ in fields),
        n=len(index),
    )
    body = "\n".join(
        " ".join(
            f"{int(v)}" if f == "index" else f"{v:.6g}" for f, v in zip(fields, row, strict=True)
        )
        for row in data
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + body + "\n")


def depth_points(depth: np.ndarray, holes: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Points ``(xyz mm, index)`` whose norms are ``depth`` (metres) at every non-hole pixel."""
    keep = np.ones(depth.shape, bool) if holes is None else ~holes
    index = np.flatnonzero(keep.ravel())
    xyz = depth.ravel()[index, None] * 1000.0 * _DIRECTION
    return xyz, index


def write_cornell_rects(path: Path, rects: np.ndarray, extra_lines: Sequence[str] = ()) -> None:
    """``pcdXXXXcpos.txt``: four lines ``x y`` (column row) per rectangle."""
    lines = [f"{c:.3f} {r:.3f}" for rect in np.asarray(rects) for r, c in rect]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([*lines, *extra_lines]) + "\n")


def box(center: tuple[float, float], length: float, jaw: float, angle: float = 0.0) -> np.ndarray:
    """One rectangle ``(1, 4, 2)``."""
    return grasps_to_rectangles(
        np.array([center], float), np.array([angle]), np.array([length]), np.array([jaw])
    )


def write_cornell_sample(
    root: Path,
    number: int,
    rects: np.ndarray,
    shape: tuple[int, int] = (72, 96),
    depth: np.ndarray | None = None,
    holes: np.ndarray | None = None,
    folder: str | None = None,
) -> dict[str, Path]:
    """Write ``pcdNNNN{r.png,.txt,cpos.txt}`` into ``root/<folder>`` (default: ``01``)."""
    base = root / (folder or "01")
    stem = f"pcd{number:04d}"
    if depth is None:
        depth = 0.5 + 0.001 * np.arange(shape[0] * shape[1]).reshape(shape) / shape[1]
    paths = {
        "rgb": base / f"{stem}r.png",
        "pcd": base / f"{stem}.txt",
        "cpos": base / f"{stem}cpos.txt",
        "depth": base / f"{stem}d.tiff",
    }
    write_rgb(paths["rgb"], gradient_rgb(shape))
    write_pcd(paths["pcd"], *depth_points(depth, holes))
    write_cornell_rects(paths["cpos"], rects)
    return paths


def make_cornell(
    root: Path, count: int = 4, shape: tuple[int, int] = (72, 96), first: int = 100
) -> list[int]:
    """A Cornell dataset of ``count`` samples split over folders ``01`` and ``02``; each has
    two rectangles near the image centre. Returns the sample numbers."""
    numbers = list(range(first, first + count))
    for i, number in enumerate(numbers):
        center = (shape[0] / 2 + 2 * (i % 3) - 2.5, shape[1] / 2 - 3 * (i % 2) + 0.5)
        rects = np.concatenate([box(center, 18, 8), box(center, 14, 6, np.pi / 3)])
        write_cornell_sample(root, number, rects, shape, folder="01" if i < count / 2 else "02")
    return numbers


def jacquard_line(x: float, y: float, theta: float, w: float, h: float) -> str:
    return f"{x};{y};{theta};{w};{h}"


def write_jacquard_sample(
    root: Path,
    part: str,
    obj: str,
    n: int,
    lines: Sequence[str],
    size: int = 64,
    depth: np.ndarray | None = None,
) -> dict[str, Path]:
    """Write ``root/part/obj/n_obj_{RGB.png,perfect_depth.tiff,stereo_depth.tiff,grasps.txt}``;
    the stereo depth is the perfect one plus 1 cm."""
    base = root / part / obj
    base.mkdir(parents=True, exist_ok=True)
    prefix = base / f"{n}_{obj}"
    if depth is None:
        depth = (1.0 + 0.002 * np.mgrid[:size, :size][0]).astype(np.float32)
    paths = {
        "rgb": Path(f"{prefix}_RGB.png"),
        "perfect": Path(f"{prefix}_perfect_depth.tiff"),
        "stereo": Path(f"{prefix}_stereo_depth.tiff"),
        "grasps": Path(f"{prefix}_grasps.txt"),
    }
    write_rgb(paths["rgb"], gradient_rgb((size, size)))
    assert cv2.imwrite(str(paths["perfect"]), depth.astype(np.float32))
    assert cv2.imwrite(str(paths["stereo"]), (depth + 0.01).astype(np.float32))
    paths["grasps"].write_text("".join(f"{line}\n" for line in lines))
    return paths


def make_jacquard(root: Path, count: int = 6, size: int = 64, objects: int = 3) -> list[str]:
    """A Jacquard dataset of ``count`` samples over ``objects`` objects in two parts; each sample
    has two grasps near the centre. Returns the sample names in writing order."""
    names = []
    for i in range(count):
        obj = f"obj{i % objects}"
        part = "part0" if i % objects < 2 else "part1"
        c = size / 2
        lines = [
            jacquard_line(c + i, c - 1, 10 * i, size / 4, size / 10),
            jacquard_line(c - 2, c + 2, -45, size / 5, size / 12),
        ]
        write_jacquard_sample(root, part, obj, i // objects, lines, size)
        names.append(f"{i // objects}_{obj}")
    return names
