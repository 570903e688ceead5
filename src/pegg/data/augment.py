"""Training augmentation of ``docs/protocol.md`` section 4: a random rotation by a multiple of
90 degrees and a random zoom (crop the centred fraction ``f ~ U(0.5, 1.0)``, resize back), applied
identically to a square image and its rectangles ``(N, 4, 2)`` (row, col).

The image is rotated about its centre ``((S - 1) / 2, (S - 1) / 2)`` and zoomed about the same
point, exactly the maps of :func:`pegg.geometry.rotate_rectangles` and
:func:`pegg.geometry.zoom_rectangles`, so a rectangle keeps covering the same image content.
Randomness comes from a ``numpy.random.Generator``; :func:`sample_rng` derives one per sample from
``(seed, index, epoch, draw)`` so that every sample's augmentation is reproducible whatever the
number of loader workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from pegg.geometry import rotate_rectangles, zoom_rectangles

__all__ = ["ZOOM_RANGE", "Augmentation", "check_zoom_range", "rotate90", "sample_rng", "zoom"]

ZOOM_RANGE = (0.5, 1.0)
"""The published zoom: crop fractions ``U(0.5, 1.0)`` (``docs/protocol.md`` section 4)."""
MAX_ZOOM_OUT = 2.0
"""Largest crop fraction :func:`check_zoom_range` allows (objects shown at half their size)."""


def sample_rng(seed: int, index: int, *stream: int) -> np.random.Generator:
    """Generator for sample ``index`` under ``seed`` and extra stream numbers (epoch, draw)."""
    return np.random.default_rng([int(seed), int(index), *(int(s) for s in stream)])


def _center(image: np.ndarray) -> tuple[float, float]:
    height, width = image.shape[-2:]
    if height != width:
        raise ValueError(f"augmentation needs a square image; got {height}x{width}")
    return ((height - 1) / 2, (width - 1) / 2)


#: OpenCV's codes for ``k`` quarter turns anticlockwise (``np.rot90(image, k)``), k = 1, 2, 3.
_QUARTER_TURNS = {
    1: cv2.ROTATE_90_COUNTERCLOCKWISE,
    2: cv2.ROTATE_180,
    3: cv2.ROTATE_90_CLOCKWISE,
}


def _output(image: np.ndarray, out: np.ndarray | None) -> np.ndarray:
    """``out`` (checked to fit ``image``), or a new array like ``image``."""
    if out is None:
        return np.empty(image.shape, dtype=image.dtype)
    if out.shape != image.shape or out.dtype != image.dtype or not out.flags.c_contiguous:
        raise ValueError(
            f"out must be a C-contiguous {image.dtype} array of shape {image.shape}; got "
            f"{out.dtype} {out.shape}"
        )
    return out


def rotate90(
    image: np.ndarray, rects: np.ndarray, k: int, out: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate a square image ``(..., S, S)`` and its rectangles by ``k * 90`` degrees
    anticlockwise on screen about the image centre (the pixels of ``np.rot90(image, k)``, moved
    plane by plane by OpenCV, which is faster for large images). The image is written into
    ``out`` when given; without it a quarter turn of 0 returns ``image`` itself (contiguous)."""
    center = _center(image)
    rects = rotate_rectangles(rects, k * math.pi / 2, center)
    if k % 4 == 0:
        if out is None:
            return np.ascontiguousarray(image), rects
        _output(image, out)[...] = image
        return out, rects
    size = image.shape[-1]
    rotated = _output(image, out)
    planes = image.reshape(-1, size, size)
    for plane, dst in zip(planes, rotated.reshape(-1, size, size), strict=True):
        cv2.rotate(plane, _QUARTER_TURNS[k % 4], dst=dst)
    return rotated, rects


def zoom(
    image: np.ndarray, rects: np.ndarray, fraction: float, out: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Crop the centred ``fraction`` of a square image ``(..., S, S)`` and resize it back to
    ``S`` (bilinear); rectangles move as ``p -> c + (p - c) / fraction`` (sizes grow by
    ``1 / fraction``). A fraction above 1 zooms out: the image shrinks about its centre and the
    border is filled by repeating its edge pixels. The image is written into ``out`` when given;
    without it a fraction of 1 returns ``image`` itself."""
    center = _center(image)
    rects = zoom_rectangles(rects, fraction, center)
    if fraction == 1.0:
        if out is None:
            return image, rects
        _output(image, out)[...] = image
        return out, rects
    size = image.shape[-1]
    scale = 1.0 / fraction
    cy, cx = center
    forward = np.array([[scale, 0.0, cx * (1 - scale)], [0.0, scale, cy * (1 - scale)]])
    zoomed = _output(image, out)
    planes = np.ascontiguousarray(image).reshape(-1, size, size)
    for plane, dst in zip(planes, zoomed.reshape(-1, size, size), strict=True):
        cv2.warpAffine(
            plane,
            forward,
            (size, size),
            dst=dst,
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
    return zoomed, rects


def check_zoom_range(zoom_range: object) -> tuple[float, float] | None:
    """``zoom_range`` as ``(min, max)`` crop fractions with ``0 < min <= max <= 2``, or ``None``
    (no zoom); a ``ValueError`` saying what was expected otherwise."""
    if zoom_range is None:
        return None
    try:
        lo, hi = (float(f) for f in zoom_range)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        lo = hi = float("nan")
    if not 0.0 < lo <= hi <= MAX_ZOOM_OUT:
        raise ValueError(
            f"zoom={zoom_range!r}: expected [min, max] crop fractions with 0 < min <= max <= "
            f"{MAX_ZOOM_OUT:g} (the published [0.5, 1.0]; above 1 zooms out), or null for none"
        )
    return (lo, hi)


@dataclass(frozen=True)
class Augmentation:
    """The published augmentation: rotation by ``k * 90`` degrees, ``k ~ U{0..3}`` (if
    ``rotate``), then a zoom with crop fraction ``f ~ U(zoom_range)`` (``None``: no zoom; above
    1 zooms out, so the network sees its data at up to ``f`` times the metres per pixel)."""

    rotate: bool = True
    zoom_range: tuple[float, float] | None = ZOOM_RANGE

    def __call__(
        self,
        image: np.ndarray,
        rects: np.ndarray,
        rng: np.random.Generator,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Augmented ``(image, rects)`` for a square image ``(..., S, S)`` (any channels first);
        with ``out`` (not ``image`` itself) the image is written into it and returned."""
        if self.rotate:
            last = self.zoom_range is None
            image, rects = rotate90(image, rects, int(rng.integers(4)), out if last else None)
        if self.zoom_range is not None:
            image, rects = zoom(image, rects, float(rng.uniform(*self.zoom_range)), out)
        if out is not None and image is not out:
            _output(image, out)[...] = image
            image = out
        return image, rects
