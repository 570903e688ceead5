"""The target encoding of the grasp maps and its inverse (``docs/protocol.md`` sections 6 and 7).

The one place that says what the four maps mean:

- :data:`MAP_NAMES`: channel order of targets and network outputs (quality, cos, sin, opening);
  ``opening`` names the normalised map (``opening_px / OPENING_SCALE``, in [0, 1]);
- :func:`draw_grasp_maps` / :func:`grasp_targets`: rectangles to training targets, quality 1 on
  each rectangle's centre third, ``cos(2 theta)``, ``sin(2 theta)`` and
  ``clip(opening, 0, OPENING_SCALE) / OPENING_SCALE``;
- :func:`postprocess`: raw maps back to smoothed quality, angle (radians,
  ``atan2(sin, cos) / 2``) and ``opening_px`` (pixels, ``opening * OPENING_SCALE``), as the
  reference implementations do with ``skimage.filters.gaussian(x, sigma, preserve_range=True)``.

Target maps are numpy ``(H, W)``; network maps are torch ``(B, H, W)`` or ``(B, 1, H, W)``;
points are ``(row, col)`` pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from pegg.geometry import Array, grasps_to_rectangles, rectangles_to_grasps
from pegg.iou import convex_row_spans

__all__ = [
    "MAP_NAMES",
    "OPENING_SCALE",
    "check_maps",
    "draw_grasp_maps",
    "gaussian_blur",
    "gaussian_kernel1d",
    "grasp_targets",
    "postprocess",
    "postprocess_region",
    "smoothing_radius",
]

MAP_NAMES = ("quality", "cos", "sin", "opening")
"""Channel order of the targets ``(4, H, W)`` and of the network's output maps."""

OPENING_SCALE = 150.0
"""Openings (pixels) are regressed as ``clip(opening, 0, OPENING_SCALE) / OPENING_SCALE``."""


def _polygon_pixels(polys: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of convex polygons ``(N, V, 2)`` (row, col) in an image of ``shape`` (H, W):
    ``(ids, flat)``, the polygon of each pixel and its flat index ``row * W + col``, polygon by
    polygon in row-major order. Each polygon's pixels are those of
    :func:`pegg.geometry.polygon_mask`, found from its row spans
    (:func:`pegg.iou.convex_row_spans`) instead of testing every pixel of its bounding box."""
    height, width = int(shape[0]), int(shape[1])
    p = np.ascontiguousarray(polys, dtype=np.float64)
    low = np.floor(p[..., 0].min(-1)).clip(min=0)
    high = p[..., 0].max(-1).clip(max=height - 1)
    count = int((high - low).max().clip(min=0)) + 1
    rows = low[:, None] + np.arange(count, dtype=np.float64)
    first, last = convex_row_spans(p, rows)
    last = last.clip(max=width - 1)
    inside = (rows < height) & (first <= last)
    spans = np.where(inside, last - first + 1, 0).astype(np.int64).ravel()
    start = np.where(inside, rows * width + first, 0).astype(np.int64).ravel()
    ids = np.repeat(np.repeat(np.arange(len(p)), count), spans)
    flat = np.repeat(start - (np.cumsum(spans) - spans), spans) + np.arange(int(spans.sum()))
    return ids, flat


def _paint_centre_thirds(
    rects: Array, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`draw_grasp_maps` paints: ``(pixels, owners, angles, openings)``, the flat
    indices of the painted pixels, the rectangle each one shows (the last covering it) and the
    rectangles' angles (rad) and openings (px), ``(N,)`` float64."""
    if isinstance(rects, torch.Tensor):
        rects = rects.detach().cpu().numpy()
    rects = np.asarray(rects, dtype=np.float64)
    if rects.size == 0:
        none = np.zeros(0, dtype=np.int64)
        return none, none, np.zeros(0), np.zeros(0)
    centres, angles, openings, jaws = rectangles_to_grasps(rects)
    thirds = grasps_to_rectangles(centres, angles, openings / 3, jaws)
    ids, flat = _polygon_pixels(thirds, shape)
    if len(flat) == 0:
        return flat, ids, angles, openings
    first = int(flat.min())  # owners of the pixels first .. last only
    owner = np.full(int(flat.max()) - first + 1, -1, dtype=np.int64)
    np.maximum.at(owner, flat - first, ids)  # a later rectangle overwrites an earlier one
    pixels = np.flatnonzero(owner >= 0)
    return pixels + first, owner[pixels], angles, openings


def draw_grasp_maps(
    rects: Array, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unencoded targets of rectangles ``(N, 4, 2)`` (row, col) as float32 maps of ``shape``.

    For each rectangle in order, its centre third (same centre and angle, ``opening / 3``, full
    jaw size) is painted with quality 1, its angle (radians) and its full opening (pixels);
    later rectangles overwrite earlier ones. Returns ``(quality, angle, opening_px)``, each (H, W).
    A rectangle's pixels are :func:`pegg.geometry.polygon_mask`'s.
    """
    quality = np.zeros(shape, dtype=np.float32)
    angle = np.zeros(shape, dtype=np.float32)
    opening_px = np.zeros(shape, dtype=np.float32)
    pixels, owners, angles, openings = _paint_centre_thirds(rects, shape)
    quality.flat[pixels] = 1.0
    angle.flat[pixels] = angles.astype(np.float32)[owners]
    opening_px.flat[pixels] = openings.astype(np.float32)[owners]
    return quality, angle, opening_px


def grasp_targets(rects: Array, size: int, out: np.ndarray | None = None) -> np.ndarray:
    """Training targets ``(4, S, S)`` float32 in :data:`MAP_NAMES` order from rectangles
    ``(N, 4, 2)`` (row, col): quality, ``cos(2 theta)``, ``sin(2 theta)`` and
    ``clip(opening, 0, 150) / 150`` (opening in pixels). Pixels outside every rectangle have
    angle 0, so cos 1 and sin 0.

    The values are those of encoding :func:`draw_grasp_maps`'s float32 maps pixel by pixel; they
    are computed once per rectangle and copied to its pixels. ``out``: a C-contiguous float32
    array ``(4, S, S)`` to write them into (and return).
    """
    pixels, owners, angles, openings = _paint_centre_thirds(rects, (size, size))
    theta = angles.astype(np.float32)
    if out is None:
        target = np.zeros((4, size, size), dtype=np.float32)
    elif out.shape != (4, size, size) or out.dtype != np.float32 or not out.flags.c_contiguous:
        raise ValueError(f"out must be C-contiguous float32 (4, {size}, {size}); got {out.shape}")
    else:
        target = out
        target[0] = target[2] = target[3] = 0.0
    target[1] = 1.0  # cos(2 * 0) outside every rectangle
    maps = target.reshape(4, -1)
    maps[0, pixels] = 1.0
    maps[1, pixels] = np.cos(2 * theta)[owners]
    maps[2, pixels] = np.sin(2 * theta)[owners]
    maps[3, pixels] = np.clip(openings.astype(np.float32) / OPENING_SCALE, 0.0, 1.0)[owners]
    return target


def _as_maps(x: torch.Tensor, name: str) -> torch.Tensor:
    """``x`` as float32 ``(B, H, W)`` from ``(B, H, W)`` or ``(B, 1, H, W)``."""
    if not isinstance(x, torch.Tensor):
        raise TypeError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
    if x.dim() == 4 and x.shape[1] == 1:
        x = x[:, 0]
    if x.dim() != 3:
        raise ValueError(f"{name}: expected a map (B, H, W) or (B, 1, H, W), got {tuple(x.shape)}")
    return x.float()


def check_maps(**maps: torch.Tensor) -> dict[str, torch.Tensor]:
    """Named maps as float32 ``(B, H, W)`` (from ``(B, H, W)`` or ``(B, 1, H, W)``); raises
    ``TypeError`` / ``ValueError`` naming the map when one is not a tensor of that shape or the
    maps do not share one shape."""
    checked = {name: _as_maps(m, name) for name, m in maps.items()}
    shapes = {name: tuple(m.shape) for name, m in checked.items()}
    if len(set(shapes.values())) > 1:
        raise ValueError(f"maps must share one shape (B, H, W); got {shapes}")
    return checked


def gaussian_kernel1d(sigma: float, truncate: float = 4.0) -> torch.Tensor:
    """Normalised float64 Gaussian taps of radius ``int(truncate * sigma + 0.5)`` (scipy's rule)."""
    radius = int(truncate * float(sigma) + 0.5)
    x = torch.arange(-radius, radius + 1, dtype=torch.float64)
    phi = torch.exp(-0.5 / (float(sigma) ** 2) * x**2)
    return phi / phi.sum()


def gaussian_blur(x: torch.Tensor, sigma: float, truncate: float = 4.0) -> torch.Tensor:
    """Gaussian smoothing of maps ``(B, H, W)``: ``scipy.ndimage.gaussian_filter(x, sigma,
    mode="nearest", truncate=truncate)`` per image (``skimage.filters.gaussian``'s defaults).

    float32 CPU maps go through OpenCV's separable filter (border replicated), others through
    torch; both sum the same taps and agree to float32 rounding (about 1e-7 relative).
    """
    taps = gaussian_kernel1d(sigma, truncate).to(dtype=x.dtype, device=x.device)
    radius = (len(taps) - 1) // 2
    if radius == 0:
        return x.clone()
    if x.device.type == "cpu" and x.dtype == torch.float32:
        kernel = taps.numpy()
        smoothed = np.empty(tuple(x.shape), dtype=np.float32)
        for image, blurred in zip(x.detach().numpy(), smoothed, strict=True):
            cv2.sepFilter2D(
                np.ascontiguousarray(image),
                -1,
                kernel,
                kernel,
                dst=blurred,
                borderType=cv2.BORDER_REPLICATE,
            )
        return torch.from_numpy(smoothed)
    padded = F.pad(x[:, None], (radius, radius, radius, radius), mode="replicate")[:, 0]
    for dim in (1, 2):
        n = padded.shape[dim] - 2 * radius
        out = padded.narrow(dim, radius, n) * taps[radius]
        for k in range(1, radius + 1):
            pair = padded.narrow(dim, radius - k, n) + padded.narrow(dim, radius + k, n)
            out = out + pair * taps[radius + k]
        padded = out
    return padded


_SIGMAS = (2.0, 2.0, 1.0)
"""Gaussian sigma (pixels) of :func:`postprocess`'s quality, angle and opening maps."""


def smoothing_radius() -> int:
    """Radius (pixels) of :func:`postprocess`'s widest Gaussian (scipy's truncation rule)."""
    return max(int(4.0 * sigma + 0.5) for sigma in _SIGMAS)


def postprocess(
    quality: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor, opening: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Raw network maps to ``(quality, angle, opening_px)``, each float32 ``(B, H, W)``.

    ``angle = atan2(sin, cos) / 2`` in radians and ``opening_px = opening * 150`` in pixels; quality
    and angle are smoothed with a Gaussian of sigma 2, opening with sigma 1 (the angle is smoothed
    as a plain map, as the reference implementations do).
    """
    maps = check_maps(**dict(zip(MAP_NAMES, (quality, cos, sin, opening), strict=True)))
    angle = torch.atan2(maps["sin"], maps["cos"]) / 2
    sq, sa, so = _SIGMAS
    return (
        gaussian_blur(maps["quality"], sq),
        gaussian_blur(angle, sa),
        gaussian_blur(maps["opening"] * OPENING_SCALE, so),
    )


def postprocess_region(
    quality: torch.Tensor,
    cos: torch.Tensor,
    sin: torch.Tensor,
    opening: torch.Tensor,
    rows: tuple[int, int],
    cols: tuple[int, int],
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """:func:`postprocess` of the region ``rows = (top, bottom)``, ``cols = (left, right)``
    (pixels, end excluded, inside the maps) of raw maps: ``postprocess(...)`` cut to the region,
    computed on the region grown by :func:`smoothing_radius` only (the closed loop's tracker
    window). The values equal the full-frame ones up to float32 rounding of the filter."""
    maps = check_maps(**dict(zip(MAP_NAMES, (quality, cos, sin, opening), strict=True)))
    height, width = maps["quality"].shape[1:]
    (top, bottom), (left, right) = rows, cols
    if not (0 <= top < bottom <= height and 0 <= left < right <= width):
        raise ValueError(
            f"postprocess_region: region {rows} x {cols} outside maps {height}x{width}"
        )
    r = smoothing_radius()
    r0, r1, c0, c1 = (
        max(top - r, 0),
        min(bottom + r, height),
        max(left - r, 0),
        min(right + r, width),
    )
    grown = postprocess(*(maps[name][:, r0:r1, c0:c1] for name in MAP_NAMES))
    inner = (slice(None), slice(top - r0, bottom - r0), slice(left - c0, right - c0))
    return tuple(m[inner].contiguous() for m in grown)  # type: ignore[return-value]
