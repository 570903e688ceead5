"""Grasp geometry: the single source of truth for grasp conventions in ``pegg``.

Conventions (``docs/protocol.md`` section 1):

- Points are ``(row, col)`` in pixels; rows grow downward.
- A grasp has a centre ``(row, col)``, an angle ``theta`` in radians wrapped to ``[-pi/2, pi/2)``,
  measured from the image's horizontal axis, positive anticlockwise *as seen on screen*, an
  opening (along the grasp axis, pixels) and a jaw size (pixels).
- A rectangle is 4 corners ``(4, 2)`` in ``(row, col)``; corner 0 -> corner 1 is the grasp axis
  (its direction is ``theta``, its length is the opening), corner 1 -> corner 2 is the jaw size.
- Grasps are symmetric under ``pi``.

Every function is vectorised over a leading batch of rectangles ``(N, 4, 2)`` and accepts numpy
arrays or torch tensors (the result has the input's type), so training, evaluation, inference and
the controller all share this one implementation.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Generic, TypeAlias, TypeVar, cast

import numpy as np
import torch

Array: TypeAlias = np.ndarray | torch.Tensor
"""A numpy array or a torch tensor; functions return the kind they were given."""

ArrayT = TypeVar("ArrayT", np.ndarray, torch.Tensor)
"""One kind of :data:`Array` throughout a call: the result has the kind of the input."""

AngleT = TypeVar("AngleT", float, np.ndarray, torch.Tensor)
"""Angles: a float or an :data:`Array`."""

ArrayLike: TypeAlias = Array | Sequence[float] | Sequence[Sequence[float]]
"""What functions turn into an :data:`Array` (nested sequences become numpy arrays)."""

__all__ = [
    "Array",
    "AngleT",
    "ArrayLike",
    "ArrayT",
    "Grasps",
    "angle_difference",
    "grasps_to_rectangles",
    "offset_rectangles",
    "points_in_polygon",
    "polygon_mask",
    "rectangle_centres",
    "rectangles_to_grasps",
    "rotate_rectangles",
    "scale_rectangles",
    "wrap_angle",
    "zoom_rectangles",
]


def _stack(items: Sequence[ArrayT], axis: int) -> ArrayT:
    """Stack arrays of one kind (that of the first)."""
    if isinstance(items[0], torch.Tensor):
        return torch.stack(cast("list[torch.Tensor]", items), dim=axis)
    return np.stack(items, axis=axis)


def _atan2(y: ArrayT, x: ArrayT) -> ArrayT:
    if isinstance(y, torch.Tensor) and isinstance(x, torch.Tensor):
        return torch.atan2(y, x)
    return np.arctan2(y, x)


def _sin(x: ArrayT) -> ArrayT:
    return torch.sin(x) if isinstance(x, torch.Tensor) else np.sin(x)


def _cos(x: ArrayT) -> ArrayT:
    return torch.cos(x) if isinstance(x, torch.Tensor) else np.cos(x)


def _as_float(x: ArrayT) -> ArrayT:
    """Floating-point view of ``x``, keeping its kind (numpy or torch) and float precision."""
    if isinstance(x, torch.Tensor):
        return x if x.is_floating_point() else x.float()
    x = np.asarray(x)
    return x if np.issubdtype(x.dtype, np.floating) else x.astype(np.float64)


def _check_rects(rects: ArrayT) -> ArrayT:
    rects = _as_float(rects)
    if rects.ndim != 3 or tuple(rects.shape[1:]) != (4, 2):
        raise ValueError(
            f"rectangles must have shape (N, 4, 2) in (row, col); got {tuple(rects.shape)}"
        )
    return rects


def wrap_angle(theta: AngleT) -> AngleT:
    """Wrap angles (radians) to ``[-pi/2, pi/2)``, using the grasp's symmetry under ``pi``."""
    return (theta + math.pi / 2) % math.pi - math.pi / 2


def angle_difference(a: AngleT, b: AngleT | float) -> AngleT:
    """Absolute difference of grasp angles modulo ``pi``, in ``[0, pi/2]`` radians."""
    return abs(wrap_angle(a - b))


def grasps_to_rectangles(centres: ArrayT, angles: ArrayT, openings: ArrayT, jaws: ArrayT) -> ArrayT:
    """Corners ``(N, 4, 2)`` of grasps with centres ``(N, 2)`` (row, col), angles ``(N,)`` (rad),
    openings and jaw sizes ``(N,)`` in pixels."""
    centres = _as_float(centres)
    angles = _as_float(angles)
    # Grasp axis in (row, col): rows grow down, so an anticlockwise angle moves up (-row).
    openings = _as_float(openings)
    jaws = _as_float(jaws)
    axis = _stack([-_sin(angles), _cos(angles)], axis=-1) * (openings / 2)[..., None]
    perp = _stack([_cos(angles), _sin(angles)], axis=-1) * (jaws / 2)[..., None]
    return _stack(
        [
            centres - axis - perp,
            centres + axis - perp,
            centres + axis + perp,
            centres - axis + perp,
        ],
        axis=-2,
    )


def rectangle_centres(rects: ArrayT) -> ArrayT:
    """Centres ``(N, 2)`` (row, col) of rectangles ``(N, 4, 2)``: the mean of the corners."""
    return _check_rects(rects).mean(-2)


def rectangles_to_grasps(rects: ArrayT) -> tuple[ArrayT, ArrayT, ArrayT, ArrayT]:
    """Inverse of :func:`grasps_to_rectangles`: ``(centres, angles, openings, jaws)``."""
    rects = _check_rects(rects)
    axis = rects[:, 1] - rects[:, 0]
    jaw = rects[:, 2] - rects[:, 1]
    angles = wrap_angle(_atan2(-axis[:, 0], axis[:, 1]))
    openings = (axis**2).sum(-1) ** 0.5
    jaws = (jaw**2).sum(-1) ** 0.5
    return rects.mean(-2), angles, openings, jaws


def _like(value: ArrayLike, rects: ArrayT) -> ArrayT:
    """``value`` as a ``(1, 1, 2)`` array of the same kind, dtype and device as ``rects``."""
    if isinstance(rects, torch.Tensor):
        return torch.as_tensor(value, dtype=rects.dtype, device=rects.device).reshape(1, 1, 2)
    return np.asarray(value, dtype=rects.dtype).reshape(1, 1, 2)


def offset_rectangles(rects: ArrayT, offset: ArrayLike) -> ArrayT:
    """Translate rectangles by ``offset`` ``(row, col)`` pixels."""
    rects = _check_rects(rects)
    return rects + _like(offset, rects)


def scale_rectangles(rects: ArrayT, factor: float) -> ArrayT:
    """Scale coordinates by ``factor`` about the image origin (for resizing a whole image)."""
    return _check_rects(rects) * factor


def rotate_rectangles(rects: ArrayT, angle: float, center: ArrayLike) -> ArrayT:
    """Rotate rectangles by ``angle`` radians anticlockwise on screen about ``center`` (row, col).

    Matches rotating the image the same way (e.g. ``np.rot90(image, k)`` is ``angle = k * pi/2``
    about the image centre ``((H - 1) / 2, (W - 1) / 2)`` for a square image).
    """
    rects = _check_rects(rects)
    c, s = math.cos(angle), math.sin(angle)
    center = _like(center, rects)
    d = rects - center
    rotated = _stack([c * d[..., 0] - s * d[..., 1], s * d[..., 0] + c * d[..., 1]], axis=-1)
    return rotated + center


def zoom_rectangles(rects: ArrayT, crop_fraction: float, center: ArrayLike) -> ArrayT:
    """Rectangles after cropping the centred fraction ``crop_fraction`` of an image around
    ``center`` (row, col) and resizing the crop back to the full size: ``p -> c + (p - c) / f``.

    Lengths and jaw sizes grow by ``1 / crop_fraction`` (a fraction above 1 zooms out: they
    shrink).
    """
    if not 0 < crop_fraction:
        raise ValueError(f"crop_fraction must be > 0; got {crop_fraction}")
    rects = _check_rects(rects)
    center = _like(center, rects)
    return center + (rects - center) / crop_fraction


def points_in_polygon(rows: ArrayT, cols: ArrayT, polygon: ArrayT) -> ArrayT:
    """Whether points ``(rows, cols)`` lie inside or on the boundary of polygons.

    ``polygon`` is ``(..., V, 2)`` (row, col); ``rows`` and ``cols`` are ``(..., P)`` with the same
    leading dimensions (or broadcastable to them). Interior points are found by ray crossing and
    points exactly on an edge or vertex count as inside, which reproduces ``skimage.draw.polygon``
    (scikit-image >= 0.16) pixel for pixel, the rasterisation of the reference implementations.
    Works on numpy arrays and torch tensors alike.
    """
    n_vertices = polygon.shape[-2]
    crossings, touchings = [], []
    for i in range(n_vertices):
        j = (i - 1) % n_vertices
        ri, ci = polygon[..., i, 0][..., None], polygon[..., i, 1][..., None]
        rj, cj = polygon[..., j, 0][..., None], polygon[..., j, 1][..., None]
        dr, dc = rj - ri, cj - ci
        spans = ((ri <= rows) & (rows < rj)) | ((rj <= rows) & (rows < ri))
        # cols < dc * (rows - ri) / dr + ci, written without the division (dr == 0 never spans)
        lhs = (cols - ci) * dr
        rhs = dc * (rows - ri)
        crosses = spans & (((dr > 0) & (lhs < rhs)) | ((dr < 0) & (lhs > rhs)))
        touches = (
            (lhs == rhs)
            & (((ri <= rows) & (rows <= rj)) | ((rj <= rows) & (rows <= ri)))
            & (((ci <= cols) & (cols <= cj)) | ((cj <= cols) & (cols <= ci)))
        )
        crossings.append(crosses)
        touchings.append(touches)
    return functools.reduce(operator.xor, crossings) | functools.reduce(operator.or_, touchings)


def polygon_mask(polygon: ArrayLike, shape: tuple[int, int]) -> np.ndarray:
    """Boolean mask ``shape`` (H, W) of the pixels inside a polygon ``(V, 2)`` (row, col).

    Pixel ``(r, c)`` is inside when the point ``(r, c)`` is (see :func:`points_in_polygon`);
    parts outside the image are cut off.
    """
    if isinstance(polygon, torch.Tensor):
        polygon = polygon.detach().cpu().numpy()
    poly = np.asarray(polygon, dtype=np.float64)
    height, width = int(shape[0]), int(shape[1])
    mask = np.zeros((height, width), dtype=bool)
    r0 = max(0, int(math.floor(poly[:, 0].min())))
    r1 = min(height - 1, int(math.ceil(poly[:, 0].max())))
    c0 = max(0, int(math.floor(poly[:, 1].min())))
    c1 = min(width - 1, int(math.ceil(poly[:, 1].max())))
    if r1 < r0 or c1 < c0:
        return mask
    rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    inside = points_in_polygon(
        rr.reshape(1, -1).astype(np.float64), cc.reshape(1, -1).astype(np.float64), poly[None]
    )
    mask[r0 : r1 + 1, c0 : c1 + 1] = inside.reshape(rr.shape)
    return mask


@dataclass
class Grasps(Generic[ArrayT]):
    """A set of image grasps: centres ``(N, 2)`` (row, col) px, angles ``(N,)`` rad, openings
    ``openings`` ``(N,)`` px, jaw sizes ``jaws`` ``(N,)`` px and optional ``quality`` ``(N,)``.

    Fields are numpy arrays or torch tensors (all of one kind).
    """

    centres: ArrayT
    angles: ArrayT
    openings: ArrayT
    jaws: ArrayT
    quality: ArrayT | None = None

    @property
    def centers(self) -> ArrayT:
        """Deprecated spelling of :attr:`centres`, kept for code written against it."""
        return self.centres

    def __len__(self) -> int:
        return int(self.centres.shape[0])

    def rectangles(self) -> ArrayT:
        """Corners ``(N, 4, 2)`` (row, col)."""
        return grasps_to_rectangles(self.centres, self.angles, self.openings, self.jaws)

    @classmethod
    def from_rectangles(cls, rects: ArrayT) -> Grasps[ArrayT]:
        return cls(*rectangles_to_grasps(rects))

    def numpy(self) -> Grasps[np.ndarray]:
        """The same grasps with numpy fields (tensors detached and moved to the CPU)."""

        def as_numpy(x: ArrayT) -> np.ndarray:
            return x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x)

        quality = None if self.quality is None else as_numpy(self.quality)
        return Grasps(
            as_numpy(self.centres),
            as_numpy(self.angles),
            as_numpy(self.openings),
            as_numpy(self.jaws),
            quality,
        )
