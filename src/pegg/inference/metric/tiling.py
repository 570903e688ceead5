"""A frame at the network's scale in one pass (or tiles) of the network, and grasps back, exactly.

- :func:`check_region`: the pixels to search, from a ``roi`` ``(x, y, w, h)`` (pixels: column,
  row, width, height) or a boolean workspace mask, and their bounding box;
- :class:`Tiling`: the region resampled by ``factor`` (network-input pixels per frame pixel,
  isotropic), ``resampled = factor * (frame - box corner)`` with pixel centres at integer
  coordinates (:func:`resample` is this map through ``cv2.warpAffine``), on a canvas padded on
  every side (so that the search reaches the region's edges) whose sides are multiples of the
  network's stride (filled from the frame around the box). The networks are fully
  convolutional, so the whole canvas runs as **one pass** of the network; only a canvas of more
  than ``max_pixels`` (:data:`MAX_PASS_PIXELS` by default: the memory a pass may take) is
  covered by overlapping square tiles of the input side instead, run in batches of at most
  ``max_pixels`` (:func:`run_passes`). Tiles are cut from the canvas normalised as a whole, so
  a tile sees the values the one pass sees and the two agree away from the tiles' borders.
  :meth:`Tiling.grasps_to_frame` is the exact inverse for grasps (centres, openings and jaw
  sizes; angles are unchanged);
- :func:`suppress`: greedy suppression of grasps closer than a distance in metres (within
  one group, e.g. one object).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from pegg.camera import PinholeCamera
from pegg.geometry import Grasps
from pegg.inference.errors import RegionError
from pegg.models import GraspMaps

__all__ = [
    "MAX_PASS_PIXELS",
    "Tiling",
    "check_region",
    "resample",
    "run_passes",
    "suppress",
    "tile_starts",
]

MAX_PASS_PIXELS = 1024 * 1024
"""The most input pixels (height x width x batch) one run of the network takes in the metric
path: a canvas above it is tiled. PEGG-Net in eager PyTorch fp32 peaks at 0.9-1.3 kB of memory
per input pixel (measured at 384-768 px sides), so a pass of this size holds about 1 GB; the
canvas of a 1280x720 frame 0.46 m from the table has 23 k pixels at ``real_pegg_rgbd``'s scale
and 45 k at ``sim_pegg_rgbd``'s."""


def check_region(
    shape: tuple[int, int],
    roi: tuple[int, int, int, int] | None = None,
    workspace_mask: np.ndarray | None = None,
) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """The boolean region ``(H, W)`` of a frame of ``shape`` to search and its bounding box
    ``(top, left, height, width)``: the whole frame, the ``roi`` ``(x, y, w, h)`` and/or the
    ``workspace_mask`` (both: their intersection). A ROI outside the frame, a mask of another
    size or an empty region is a :class:`RegionError`."""
    height, width = int(shape[0]), int(shape[1])
    region = np.ones((height, width), dtype=bool)
    if roi is not None:
        x, y, w, h = (int(v) for v in roi)
        if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > width or y + h > height:
            raise RegionError(
                f"roi {tuple(roi)}: (x, y, w, h) must lie inside the {width}x{height} frame "
                "with w, h > 0"
            )
        region[:] = False
        region[y : y + h, x : x + w] = True
    if workspace_mask is not None:
        mask = np.asarray(workspace_mask)
        if mask.shape != (height, width):
            raise RegionError(
                f"workspace mask of shape {mask.shape}: expected the frame's ({height}, {width})"
            )
        region &= mask.astype(bool)
    if workspace_mask is None:  # a rectangle: its own box
        x, y, w, h = (0, 0, width, height) if roi is None else (int(v) for v in roi)
        return region, (y, x, h, w)
    rows, cols = np.flatnonzero(region.any(axis=1)), np.flatnonzero(region.any(axis=0))
    if not len(rows):
        raise RegionError(
            "the region to search is empty (roi and workspace mask share no pixel)"
            if roi is not None
            else "the workspace mask has no pixel set: nothing to search (expected non-zero "
            "pixels where grasps may lie)"
        )
    top, left = int(rows[0]), int(cols[0])
    return region, (top, left, int(rows[-1]) - top + 1, int(cols[-1]) - left + 1)


def tile_starts(length: int, size: int, stride: int) -> list[int]:
    """Starts of tiles of ``size`` covering ``[0, length)`` (``length >= size``) every
    ``stride`` pixels, the last one flush with the end."""
    last = max(length - size, 0)
    starts = list(range(0, last, max(int(stride), 1))) + [last]
    return sorted(set(starts))


def resample(image: np.ndarray, tiling: Tiling, depth: bool = False) -> np.ndarray:
    """``image`` ``(H, W[, C])`` on the tiling's canvas: ``canvas(v, u) = image(top + v / f,
    left + u / f)``, bilinear, borders replicated (``depth``: as float32).

    A downsampling (``f < 1``) is low-passed first so that it does not alias, to a Gaussian of
    ``sqrt(1 / f^2 - 1) / 2`` frame pixels in all: by halving the image with
    ``cv2.pyrDown`` (a Gaussian of variance 1 pixel^2 of its input, pixel ``j`` centred on
    input pixel ``2 j``) while ``f`` times the level's pixel size is at most 0.5, then by a
    Gaussian of the variance still missing.
    """
    f = tiling.factor
    src = np.ascontiguousarray(image, dtype=np.float32 if depth else image.dtype)
    step, variance = 1, 0.0  # frame pixels per pixel of src, and the low-pass's frame px^2
    while f * step <= 0.5 and min(src.shape[:2]) > 2:
        src = cv2.pyrDown(src, borderType=cv2.BORDER_REPLICATE)
        variance += step**2
        step *= 2
    missing = max((1 / f**2 - 1) / 4 - variance, 0.0) if f < 1 else 0.0
    if missing > 1e-4 * step**2:
        sigma = math.sqrt(missing) / step
        src = cv2.GaussianBlur(src, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
    g = f * step
    matrix = np.array([[g, 0, -f * tiling.left], [0, g, -f * tiling.top]], dtype=np.float64)
    height, width = tiling.canvas
    return cv2.warpAffine(
        src, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )


@dataclass(frozen=True)
class Tiling:
    """The region box's corner ``(top, left)`` (frame pixels, less any pad) resampled by
    ``factor`` onto a canvas of ``canvas`` ``(H, W)`` pixels, run by the network (input side
    ``size``) in passes of ``shape`` ``(h, w)`` at ``starts`` ``(row, col)`` (canvas pixels):
    one pass of the whole canvas, or tiles of side ``size``."""

    top: float
    left: float
    factor: float
    canvas: tuple[int, int]
    size: int
    starts: tuple[tuple[int, int], ...]
    shape: tuple[int, int]

    @property
    def one_pass(self) -> bool:
        """Whether the whole canvas runs in one pass (no tiles)."""
        return self.shape == self.canvas

    @classmethod
    def plan(
        cls,
        box: tuple[int, int, int, int],
        factor: float,
        size: int,
        stride: int,
        multiple: int = 1,
        max_pixels: int = MAX_PASS_PIXELS,
        pad: int = 0,
    ) -> Tiling:
        """The region ``box`` ``(top, left, height, width)`` (frame pixels) resampled by
        ``factor`` and padded by ``pad`` canvas pixels on every side (a peak may not lie within
        the network's border band, so a pad of that band lets the search reach the region's
        edges; beyond the frame the resampling replicates its border), onto a canvas of at
        least one input side ``size`` each way, its sides rounded up to multiples of
        ``multiple`` (the network's stride; the extra pixels are filled from the frame around
        the box); run in one pass when it has at most ``max_pixels`` pixels, else in tiles of
        side ``size`` every ``stride`` pixels."""
        top, left, height, width = box
        sides = (
            max(math.ceil(height * factor) + 2 * pad, size),
            max(math.ceil(width * factor) + 2 * pad, size),
        )
        m = max(int(multiple), 1)
        canvas = (-(-sides[0] // m) * m, -(-sides[1] // m) * m)
        corner = (top - pad / factor, left - pad / factor)
        if canvas[0] * canvas[1] <= max_pixels:
            return cls(*corner, float(factor), canvas, size, ((0, 0),), canvas)
        rows, cols = (tile_starts(n, size, stride) for n in canvas)
        starts = tuple((r, c) for r in rows for c in cols)
        return cls(*corner, float(factor), canvas, size, starts, (size, size))

    def camera(self, frame_camera: PinholeCamera) -> PinholeCamera:
        """The intrinsics of the canvas: the frame's camera scaled by ``factor`` about the
        box corner (a canvas pixel has the ray of the frame point it samples)."""
        f = self.factor
        return PinholeCamera(
            width=self.canvas[1],
            height=self.canvas[0],
            fx=frame_camera.fx * f,
            fy=frame_camera.fy * f,
            cx=(frame_camera.cx - self.left) * f,
            cy=(frame_camera.cy - self.top) * f,
        )

    def tiles(self, canvas: np.ndarray) -> np.ndarray:
        """The passes ``(N, h, w, ...)`` of a resampled image (:func:`resample`)."""
        h, w = self.shape
        return np.stack([canvas[r : r + h, c : c + w] for r, c in self.starts])

    def inputs(self, x: np.ndarray) -> np.ndarray:
        """The network inputs ``(N, C, h, w)`` of the normalised canvas ``x`` ``(C, H, W)``
        (:func:`pegg.data.normalise.make_input` of the whole canvas)."""
        h, w = self.shape
        return np.ascontiguousarray(np.stack([x[:, r : r + h, c : c + w] for r, c in self.starts]))

    def to_frame(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Canvas pixels ``(row, col)`` -> frame pixels."""
        return self.top + np.asarray(rows) / self.factor, self.left + np.asarray(cols) / self.factor

    def grasps_to_frame(self, grasps: Grasps, tile: int) -> Grasps:
        """Grasps (numpy) found in tile ``tile`` (its pixels) -> frame pixels (quality kept)."""
        r0, c0 = self.starts[tile]
        rows, cols = self.to_frame(grasps.centres[:, 0] + r0, grasps.centres[:, 1] + c0)
        return Grasps(
            np.stack([rows, cols], axis=1),
            np.asarray(grasps.angles, dtype=np.float64),
            np.asarray(grasps.openings, dtype=np.float64) / self.factor,
            np.asarray(grasps.jaws, dtype=np.float64) / self.factor,
            None if grasps.quality is None else np.asarray(grasps.quality, dtype=np.float64),
        )

    def frame_boxes(self) -> np.ndarray:
        """Each tile's area in frame pixels ``(N, 4)``: top, left, bottom, right."""
        starts = np.asarray(self.starts, dtype=np.float64).reshape(-1, 2)
        top, left = self.to_frame(starts[:, 0], starts[:, 1])
        bottom, right = self.to_frame(starts[:, 0] + self.shape[0], starts[:, 1] + self.shape[1])
        return np.stack([top, left, bottom, right], axis=1)


def run_passes(
    maps: Callable[[np.ndarray], GraspMaps], x: np.ndarray, max_pixels: int = MAX_PASS_PIXELS
) -> GraspMaps:
    """``maps(x)`` for inputs ``x`` ``(N, C, h, w)``, in batches of at most ``max_pixels``
    input pixels (at least one input each)."""
    per_batch = max(int(max_pixels) // (x.shape[2] * x.shape[3]), 1)
    if len(x) <= per_batch:
        return maps(x)
    parts = [maps(x[i : i + per_batch]) for i in range(0, len(x), per_batch)]
    return GraspMaps(*(torch.cat(list(m)) for m in zip(*parts, strict=True)))


def suppress(
    centres_m: np.ndarray,
    quality: np.ndarray,
    min_separation_m: float,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """Indices of the grasps kept, best first: greedily by ``quality``, each kept grasp drops
    the later ones whose centre ``(N, 3)`` (metres) lies within ``min_separation_m`` and, with
    ``groups`` ``(N,)`` (e.g. the object under each centre), in the same group."""
    order = np.argsort(-np.asarray(quality, dtype=np.float64), kind="stable")
    points = np.asarray(centres_m, dtype=np.float64).reshape(-1, 3)[order]
    near = np.linalg.norm(points[:, None] - points[None], axis=2) < min_separation_m
    if groups is not None:
        group = np.asarray(groups).reshape(-1)[order]
        near &= group[:, None] == group[None, :]
    alive = np.ones(len(order), dtype=bool)
    kept: list[int] = []
    for i in range(len(order)):
        if alive[i]:
            kept.append(int(order[i]))
            alive &= ~near[i]
    return np.asarray(kept, dtype=np.int64)
