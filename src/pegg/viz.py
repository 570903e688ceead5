"""Pictures of grasps: rectangles drawn on images, and figures of the predicted maps.

Images are ``(H, W, 3)`` RGB (uint8, or float in [0, 1]; other float ranges are stretched) or
``(H, W)`` depth (float, colour-mapped). Rectangles are corners ``(N, 4, 2)`` in (row, col)
pixels; a grasp's jaws are its edges corner 1 -> 2 and corner 3 -> 0
(``pegg.geometry`` conventions). Every function returns a new uint8 RGB array.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pegg import atomic
from pegg.encoding import OPENING_SCALE
from pegg.geometry import Grasps

__all__ = ["draw_grasps", "draw_rectangles", "grasp_figure", "save_png", "to_rgb"]

Color = tuple[int, int, int]
_SHIFT = 4  # sub-pixel bits for cv2 drawing


def _numpy(x: Any) -> np.ndarray:
    return x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)


def to_rgb(image: Any, depth_cmap: str = "bone") -> np.ndarray:
    """A displayable uint8 RGB copy of ``image`` (RGB or depth, see the module docstring)."""
    img = _numpy(image)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.ndim == 2:
        if img.dtype == np.uint8:
            return np.repeat(img[..., None], 3, axis=2)
        d = img.astype(np.float64)
        finite = np.isfinite(d)
        low, high = (d[finite].min(), d[finite].max()) if finite.any() else (0.0, 1.0)
        scaled = np.where(finite, (d - low) / (high - low) if high > low else 0.0, 0.0)
        rgba = matplotlib.colormaps[depth_cmap](scaled)
        return (rgba[..., :3] * 255).round().astype(np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image: expected (H, W, 3) RGB or (H, W) depth, got {img.shape}")
    if img.dtype == np.uint8:
        return img.copy()
    f = np.nan_to_num(img.astype(np.float64))
    if f.min() < 0 or f.max() > 1:
        low, high = f.min(), f.max()
        f = (f - low) / (high - low) if high > low else np.zeros_like(f)
    return (f * 255).round().astype(np.uint8)


def _points(corners: np.ndarray) -> np.ndarray:
    """(row, col) corners to cv2's fixed-point (x, y) points."""
    return np.round(corners[..., ::-1] * (1 << _SHIFT)).astype(np.int32)


def _rects(rects: Any) -> np.ndarray:
    r = _numpy(rects).astype(np.float64).reshape(-1, 4, 2) if rects is not None else None
    if r is None:
        return np.zeros((0, 4, 2))
    return r[np.isfinite(r).all(axis=(1, 2))]


def draw_rectangles(
    image: Any, rects: Any, color: Color = (0, 200, 0), thickness: int = 1
) -> np.ndarray:
    """``image`` (RGB copy) with rectangles ``(N, 4, 2)`` (row, col) outlined in ``color``."""
    out = to_rgb(image)
    pts = [_points(r) for r in _rects(rects)]
    if pts:
        cv2.polylines(out, pts, True, color, thickness, cv2.LINE_AA, _SHIFT)
    return out


def draw_grasps(
    image: Any,
    grasps: Grasps,
    color: Color = (255, 40, 40),
    jaw_color: Color = (255, 230, 0),
    thickness: int = 1,
    jaw_thickness: int | None = None,
) -> np.ndarray:
    """``image`` (RGB copy) with grasp rectangles in ``color`` and their jaws (edges 1 -> 2 and
    3 -> 0) in ``jaw_color``, ``jaw_thickness`` (default ``thickness + 1``) pixels wide, and a dot
    at each centre. ``grasps`` holds numpy arrays or torch tensors."""
    out = to_rgb(image)
    rects = _rects(grasps.rectangles()) if len(grasps) else np.zeros((0, 4, 2))
    jaw_thickness = thickness + 1 if jaw_thickness is None else jaw_thickness
    for r in rects:
        p = _points(r)
        cv2.polylines(out, [p[[0, 1]], p[[2, 3]]], False, color, thickness, cv2.LINE_AA, _SHIFT)
        cv2.polylines(
            out, [p[[1, 2]], p[[3, 0]]], False, jaw_color, jaw_thickness, cv2.LINE_AA, _SHIFT
        )
        centre = tuple(int(v) for v in np.round(r.mean(0)[::-1] * (1 << _SHIFT)))
        cv2.circle(out, centre, 2 << _SHIFT, color, -1, cv2.LINE_AA, _SHIFT)
    return out


def grasp_figure(
    image: Any,
    quality: Any,
    angle: Any,
    opening_px: Any,
    grasps: Grasps | None = None,
    gt_rects: Any = None,
    title: str | None = None,
    dpi: int = 80,
) -> np.ndarray:
    """RGB figure ``(H, W, 3)`` uint8: the input with ground truth (green) and grasps, beside the
    quality ([0, 1]), angle (radians, [-pi/2, pi/2]) and opening (``opening_px``, pixels,
    [0, ``OPENING_SCALE``]) maps, each with a colour bar. Maps are ``(H, W)`` arrays or tensors;
    the figure size does not depend on them.
    """
    picture = to_rgb(image)
    if gt_rects is not None:
        picture = draw_rectangles(picture, gt_rects)
    if grasps is not None:
        picture = draw_grasps(picture, grasps)
    fig = Figure(figsize=(16, 4.2), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(1, 4)
    axes[0].imshow(picture)
    axes[0].set_title("input" if grasps is None else f"input, {len(grasps)} grasp(s)")
    panels = (
        ("quality", quality, "viridis", 0.0, 1.0),
        ("angle (rad)", angle, "hsv", -math.pi / 2, math.pi / 2),
        ("opening (px)", opening_px, "magma", 0.0, OPENING_SCALE),
    )
    for ax, (name, data, cmap, vmin, vmax) in zip(axes[1:], panels, strict=True):
        shown = ax.imshow(np.squeeze(_numpy(data)), cmap=cmap, vmin=vmin, vmax=vmax)
        ax.set_title(name)
        fig.colorbar(shown, ax=ax, fraction=0.046, pad=0.04)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_png(array: Any, path: str | Path) -> Path:
    """Write an RGB ``(H, W, 3)`` or grey ``(H, W)`` uint8 array as a PNG (folders created),
    atomically (:mod:`pegg.atomic`): a reader finds the previous picture or the new one, and a
    full disk is a :class:`~pegg.atomic.DiskFull` naming the folder."""
    img = _numpy(array)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise ValueError(
            f"save_png: expected uint8 (H, W, 3) or (H, W), got {img.dtype} {img.shape}"
        )
    # encoded in memory, then written whole: a full disk is the one-line DiskFull, not libpng's
    # "Write Error" and a False from cv2.imwrite
    ok, encoded = cv2.imencode(
        ".png", img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    )
    if not ok:
        raise ValueError(f"save_png: OpenCV could not encode a {img.shape} picture for {path}")
    return atomic.write_bytes(path, encoded.tobytes())
