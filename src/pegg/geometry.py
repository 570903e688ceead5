"""Grasp geometry: the single source of truth for grasp conventions in ``pegg``.

Conventions (``shared/PROTOCOL.md`` section 1):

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

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

try:  # torch is a hard dependency of the package, but geometry stays importable without it
    import torch
except ImportError:  # pragma: no cover
    torch = None

Array = Any  # numpy.ndarray or torch.Tensor

__all__ = [
    "Grasps",
    "angle_difference",
    "draw_grasp_maps",
    "grasps_to_rectangles",
    "offset_rectangles",
    "points_in_polygon",
    "polygon_mask",
    "rectangle_centers",
    "rectangle_iou_raster",
    "rectangles_to_grasps",
    "rotate_rectangles",
    "scale_rectangles",
    "wrap_angle",
    "zoom_rectangles",
]


def _is_torch(x: Array) -> bool:
    return torch is not None and isinstance(x, torch.Tensor)


def _stack(items: list[Array], axis: int) -> Array:
    if _is_torch(items[0]):
        return torch.stack(items, dim=axis)
    return np.stack(items, axis=axis)


def _atan2(y: Array, x: Array) -> Array:
    return torch.atan2(y, x) if _is_torch(y) else np.arctan2(y, x)


def _sin(x: Array) -> Array:
    return torch.sin(x) if _is_torch(x) else np.sin(x)


def _cos(x: Array) -> Array:
    return torch.cos(x) if _is_torch(x) else np.cos(x)


def _as_float(x: Array) -> Array:
    """Floating-point view of ``x``, keeping its kind (numpy or torch) and float precision."""
    if _is_torch(x):
        return x if x.is_floating_point() else x.float()
    x = np.asarray(x)
    return x if np.issubdtype(x.dtype, np.floating) else x.astype(np.float64)


def _check_rects(rects: Array) -> Array:
    rects = _as_float(rects)
    if rects.ndim != 3 or tuple(rects.shape[1:]) != (4, 2):
        raise ValueError(
            f"rectangles must have shape (N, 4, 2) in (row, col); got {tuple(rects.shape)}"
        )
    return rects


def wrap_angle(theta: Array) -> Array:
    """Wrap angles (radians) to ``[-pi/2, pi/2)``, using the grasp's symmetry under ``pi``."""
    return (theta + math.pi / 2) % math.pi - math.pi / 2


def angle_difference(a: Array, b: Array) -> Array:
    """Absolute difference of grasp angles modulo ``pi``, in ``[0, pi/2]`` radians."""
    return abs(wrap_angle(a - b))


def grasps_to_rectangles(centers: Array, angles: Array, openings: Array, jaws: Array) -> Array:
    """Corners ``(N, 4, 2)`` of grasps with centres ``(N, 2)`` (row, col), angles ``(N,)`` (rad),
    openings and jaw sizes ``(N,)`` in pixels."""
    centers = _as_float(centers)
    angles = _as_float(angles)
    # Grasp axis in (row, col): rows grow down, so an anticlockwise angle moves up (-row).
    openings = _as_float(openings)
    jaws = _as_float(jaws)
    axis = _stack([-_sin(angles), _cos(angles)], axis=-1) * (openings / 2)[..., None]
    perp = _stack([_cos(angles), _sin(angles)], axis=-1) * (jaws / 2)[..., None]
    return _stack(
        [
            centers - axis - perp,
            centers + axis - perp,
            centers + axis + perp,
            centers - axis + perp,
        ],
        axis=-2,
    )


def rectangle_centers(rects: Array) -> Array:
    """Centres ``(N, 2)`` (row, col) of rectangles ``(N, 4, 2)``: the mean of the corners."""
    return _check_rects(rects).mean(-2)


def rectangles_to_grasps(rects: Array) -> tuple[Array, Array, Array, Array]:
    """Inverse of :func:`grasps_to_rectangles`: ``(centers, angles, openings, jaws)``."""
    rects = _check_rects(rects)
    axis = rects[:, 1] - rects[:, 0]
    jaw = rects[:, 2] - rects[:, 1]
    angles = wrap_angle(_atan2(-axis[:, 0], axis[:, 1]))
    openings = (axis**2).sum(-1) ** 0.5
    jaws = (jaw**2).sum(-1) ** 0.5
    return rects.mean(-2), angles, openings, jaws


def _like(value: Array, rects: Array) -> Array:
    """``value`` as a ``(1, 1, 2)`` array of the same kind, dtype and device as ``rects``."""
    if _is_torch(rects):
        return torch.as_tensor(value, dtype=rects.dtype, device=rects.device).reshape(1, 1, 2)
    return np.asarray(value, dtype=rects.dtype).reshape(1, 1, 2)


def offset_rectangles(rects: Array, offset: Array) -> Array:
    """Translate rectangles by ``offset`` ``(row, col)`` pixels."""
    rects = _check_rects(rects)
    return rects + _like(offset, rects)


def scale_rectangles(rects: Array, factor: float) -> Array:
    """Scale coordinates by ``factor`` about the image origin (for resizing a whole image)."""
    return _check_rects(rects) * factor


def rotate_rectangles(rects: Array, angle: float, center: Array) -> Array:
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


def zoom_rectangles(rects: Array, crop_fraction: float, center: Array) -> Array:
    """Rectangles after cropping the centred fraction ``crop_fraction`` of an image around
    ``center`` (row, col) and resizing the crop back to the full size: ``p -> c + (p - c) / f``.

    Lengths and jaw sizes grow by ``1 / crop_fraction``.
    """
    if not 0 < crop_fraction <= 1:
        raise ValueError(f"crop_fraction must be in (0, 1]; got {crop_fraction}")
    rects = _check_rects(rects)
    center = _like(center, rects)
    return center + (rects - center) / crop_fraction


def points_in_polygon(rows: Array, cols: Array, polygon: Array) -> Array:
    """Whether points ``(rows, cols)`` lie inside or on the boundary of polygons.

    ``polygon`` is ``(..., V, 2)`` (row, col); ``rows`` and ``cols`` are ``(..., P)`` with the same
    leading dimensions (or broadcastable to them). Interior points are found by ray crossing and
    points exactly on an edge or vertex count as inside, which reproduces ``skimage.draw.polygon``
    (scikit-image >= 0.16) pixel for pixel, the rasterisation of the reference implementations.
    Works on numpy arrays and torch tensors alike.
    """
    n_vertices = polygon.shape[-2]
    inside = None
    on_edge = None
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
        inside = crosses if inside is None else inside ^ crosses
        on_edge = touches if on_edge is None else on_edge | touches
    return inside | on_edge


def polygon_mask(polygon: Array, shape: tuple[int, int]) -> np.ndarray:
    """Boolean mask ``shape`` (H, W) of the pixels inside a polygon ``(V, 2)`` (row, col).

    Pixel ``(r, c)`` is inside when the point ``(r, c)`` is (see :func:`points_in_polygon`);
    parts outside the image are cut off.
    """
    poly = np.asarray(polygon.detach().cpu() if _is_torch(polygon) else polygon, dtype=np.float64)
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


def rectangle_iou_raster(a: Array, b: Array) -> float:
    """IoU of two polygons ``(V, 2)`` as pixel sets (the reference implementations' rule).

    Pixels are the non-negative integer points inside each polygon (no upper image bound).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    both = np.concatenate([a, b])
    shape = (
        max(int(math.ceil(both[:, 0].max())) + 1, 1),
        max(int(math.ceil(both[:, 1].max())) + 1, 1),
    )
    ma, mb = polygon_mask(a, shape), polygon_mask(b, shape)
    union = np.count_nonzero(ma | mb)
    return float(np.count_nonzero(ma & mb) / union) if union else 0.0


def draw_grasp_maps(
    rects: Array, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Training targets of ``shared/PROTOCOL.md`` section 4 as float32 maps of ``shape`` (H, W).

    For each rectangle in order, its centre third (same centre and angle, ``opening / 3``, full
    jaw size) is painted with quality 1, its angle (radians) and its full opening
    (pixels); later rectangles overwrite earlier ones. Returns ``(quality, angle, opening)``.
    """
    rects = np.asarray(rects.detach().cpu() if _is_torch(rects) else rects, dtype=np.float64)
    quality = np.zeros(shape, dtype=np.float32)
    angle = np.zeros(shape, dtype=np.float32)
    opening = np.zeros(shape, dtype=np.float32)
    if rects.size == 0:
        return quality, angle, opening
    centers, angles, openings, jaws = rectangles_to_grasps(rects)
    thirds = grasps_to_rectangles(centers, angles, openings / 3, jaws)
    for third, theta, length in zip(thirds, angles, openings, strict=True):
        mask = polygon_mask(third, shape)
        quality[mask] = 1.0
        angle[mask] = theta
        opening[mask] = length
    return quality, angle, opening


@dataclass
class Grasps:
    """A set of image grasps: centres ``(N, 2)`` (row, col) px, angles ``(N,)`` rad, openings
    ``openings`` ``(N,)`` px, jaw sizes ``jaws`` ``(N,)`` px and optional ``quality`` ``(N,)``.

    Fields are numpy arrays or torch tensors (all of one kind).
    """

    centers: Array
    angles: Array
    openings: Array
    jaws: Array
    quality: Array | None = None

    def __len__(self) -> int:
        return int(self.centers.shape[0])

    def rectangles(self) -> Array:
        """Corners ``(N, 4, 2)`` (row, col)."""
        return grasps_to_rectangles(self.centers, self.angles, self.openings, self.jaws)

    @classmethod
    def from_rectangles(cls, rects: Array) -> Grasps:
        return cls(*rectangles_to_grasps(rects))


# --- Batched IoU of convex polygons (rectangles): raster (pixel sets) and exact -------------------

_NEAR_INTEGER = 1e-6  # span ends this close to an integer column: points_in_polygon decides


def _as_torch64(x: Array) -> torch.Tensor:
    if _is_torch(x):
        return x.to(torch.float64)
    return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float64))


def _row_spans(polys: torch.Tensor, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """First and last integer column inside convex polygons ``(N, V, 2)`` on rows ``(N, R)``.

    Columns are non-negative; an empty row has ``first > last``. On a row, a convex polygon is
    the stretch of columns that every edge's half-plane allows, within the polygon's row and
    column extent; a bound within ``_NEAR_INTEGER`` of an integer is decided by
    :func:`points_in_polygon`, so spans agree pixel for pixel with it.
    """
    nxt = polys[:, [*range(1, polys.shape[1]), 0]]
    ri, ci = polys[..., 0], polys[..., 1]
    dr, dc = (nxt - polys).unbind(-1)
    # Orientation (+1 or -1; a flat polygon counts as +1): going down an edge of a polygon of
    # positive orientation, the inside lies at larger columns, so the edge bounds from the left.
    orient = 1 - 2 * (_cross(polys, nxt).sum(-1, keepdim=True) < 0).to(polys.dtype)
    side = (torch.sign(dr) * orient)[..., None]  # +1: left bound, -1: right, 0: horizontal
    slope = dc / torch.where(dr == 0, 1.0, dr)
    inf = torch.tensor(math.inf, dtype=polys.dtype, device=polys.device)
    zero = torch.zeros((), dtype=polys.dtype, device=polys.device)
    x = ci[..., None] + (rows[:, None, :] - ri[..., None]) * slope[..., None]  # (N, V, R)
    # Adding 0 or -inf (+inf) keeps only the left (right) bounds, cheaper than masking.
    left = (x + torch.where(side > 0, zero, -inf)).amax(1)
    right = (x + torch.where(side < 0, zero, inf)).amin(1)
    cmin, cmax = ci.amin(1, keepdim=True), ci.amax(1, keepdim=True)
    in_rows = (ri.amin(1, keepdim=True) <= rows) & (rows <= ri.amax(1, keepdim=True))
    bounds = torch.stack([torch.maximum(left, cmin), torch.minimum(right, cmax)])
    bounds = torch.where(in_rows, bounds, torch.stack([inf, -inf])[:, None, None])
    ends = torch.stack([torch.ceil(bounds[0]), torch.floor(bounds[1])])
    nearest = torch.round(bounds)
    near = (bounds - nearest).abs() < _NEAR_INTEGER
    if bool(near.any()):
        end, idx, row = near.nonzero(as_tuple=True)
        col = nearest[end, idx, row]
        inside = points_in_polygon(rows[idx, row, None], col[:, None], polys[idx])[:, 0]
        step = 1.0 - 2.0 * end.to(polys.dtype)  # outside: first moves right, last moves left
        ends[end, idx, row] = torch.where(inside, col, col + step)
    return ends[0].clamp(min=0), ends[1]


def _row_grid(low: torch.Tensor, count: int) -> torch.Tensor:
    """``count`` integer rows ``(N, count)`` from ``max(0, floor(low))``."""
    start = torch.floor(low).clamp(min=0)
    return start[:, None] + torch.arange(count, dtype=low.dtype, device=low.device)


def _row_count(low: torch.Tensor, high: torch.Tensor) -> int:
    """Rows needed to cover ``[max(0, floor(low)), high]`` for every item (at least 1)."""
    if len(low) == 0:
        return 1
    return int((torch.floor(high) - torch.floor(low).clamp(min=0)).max().clamp(min=0)) + 1


def _span_counts(first: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
    return (last - first + 1).clamp(min=0).sum(-1)


def raster_areas(polys: Array) -> Array:
    """Pixel counts ``(N,)`` of convex polygons ``(N, V, 2)`` (row, col).

    Pixels are the non-negative integer points inside or on the boundary, exactly the pixels
    :func:`polygon_mask` sets (with no upper image bound).
    """
    p = _as_torch64(polys)
    low, high = p[..., 0].amin(-1), p[..., 0].amax(-1)
    rows = _row_grid(low, _row_count(low, high))
    counts = _span_counts(*_row_spans(p, rows))
    return counts if _is_torch(polys) else counts.numpy()


def rectangle_iou_raster_pairs(a: Array, b: Array, pairs: Array | None = None) -> Array:
    """Raster IoU of convex polygons (row, col): ``a[i]`` with ``b[i]`` for ``a``, ``b``
    ``(N, V, 2)``, or ``a[i]`` with ``b[j]`` for each row ``(i, j)`` of ``pairs`` ``(Q, 2)``.

    The batched equal of :func:`rectangle_iou_raster` (pixel sets of non-negative integer points,
    0 for an empty union), computed per row from the polygons' spans instead of per pixel. Each
    polygon's area is counted once however many pairs it is in.
    """
    pa, pb = _as_torch64(a), _as_torch64(b)
    if pairs is None:
        if pa.shape[0] != pb.shape[0]:
            raise ValueError(f"a and b must pair up: got {pa.shape[0]} and {pb.shape[0]} polygons")
        ia = ib = torch.arange(pa.shape[0], device=pa.device)
    else:
        pairs = torch.as_tensor(pairs, device=pa.device).long().reshape(-1, 2)
        ia, ib = pairs[:, 0], pairs[:, 1]
    ua, ia = torch.unique(ia, return_inverse=True)
    ub, ib = torch.unique(ib, return_inverse=True)
    ib = ib + len(ua)
    # Spans of every polygon on its own rows give the areas; a pair's intersection counts, on
    # the rows both polygons cover, the overlap of their spans.
    polys = torch.cat([pa[ua], pb[ub]])
    low, high = polys[..., 0].amin(-1), polys[..., 0].amax(-1)
    count = _row_count(low, high)
    rows = _row_grid(low, count)
    first, last = _row_spans(polys, rows)
    area = _span_counts(first, last)
    start = rows[:, 0]
    pair_rows = _row_grid(torch.maximum(start[ia], start[ib]), count)
    at_a, at_b = (pair_rows - start[ia, None]).long(), (pair_rows - start[ib, None]).long()
    shared = (at_a < count) & (at_b < count)
    at_a, at_b = at_a.clamp(max=count - 1), at_b.clamp(max=count - 1)
    overlap = torch.minimum(last[ia].gather(1, at_a), last[ib].gather(1, at_b)) - torch.maximum(
        first[ia].gather(1, at_a), first[ib].gather(1, at_b)
    )
    inter = ((overlap + 1).clamp(min=0) * shared).sum(-1)
    union = area[ia] + area[ib] - inter
    iou = torch.where(union > 0, inter / union.clamp(min=1), 0.0)
    return iou if _is_torch(a) else iou.numpy()


def _cross(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def polygon_areas(polys: Array) -> Array:
    """Exact areas ``(N,)`` of simple polygons ``(N, V, 2)`` (shoelace formula), square pixels."""
    p = _as_torch64(polys)
    area = _cross(p, p.roll(-1, dims=1)).sum(-1).abs() / 2
    return area if _is_torch(polys) else area.numpy()


def _inside_convex(points: torch.Tensor, polys: torch.Tensor, tol: float) -> torch.Tensor:
    """Whether points ``(N, P, 2)`` lie in (or within ``tol`` of) convex polygons ``(N, V, 2)``."""
    edges = polys.roll(-1, dims=1) - polys
    orient = torch.sign(_cross(polys, polys.roll(-1, dims=1)).sum(-1))[:, None, None]
    side = _cross(edges[:, None], points[:, :, None] - polys[:, None]) * orient
    return (side >= -tol * edges.norm(dim=-1)[:, None]).all(-1) & (orient[:, :, 0] != 0)


def convex_intersection_areas(a: Array, b: Array, tol: float = 1e-9) -> Array:
    """Exact areas ``(N,)`` of ``a[i] & b[i]`` for convex polygons ``(N, V, 2)`` (row, col).

    The intersection is the convex hull of the vertices of each polygon inside the other and the
    crossings of their edges; its area comes from the shoelace formula over those points sorted
    by angle about their mean.
    """
    pa, pb = _as_torch64(a), _as_torch64(b)
    ea, eb = pa.roll(-1, dims=1) - pa, pb.roll(-1, dims=1) - pb
    # Edge crossings: pa_i + t ea_i = pb_j + u eb_j with t, u in [0, 1].
    da, db = ea[:, :, None], eb[:, None]
    offset = pb[:, None] - pa[:, :, None]
    denom = _cross(da, db)
    safe = torch.where(denom.abs() > tol, denom, torch.ones_like(denom))
    t, u = _cross(offset, db) / safe, _cross(offset, da) / safe
    crossing = (denom.abs() > tol) & (t >= -tol) & (t <= 1 + tol) & (u >= -tol) & (u <= 1 + tol)
    crossings = (pa[:, :, None] + t[..., None] * da).flatten(1, 2)
    points = torch.cat([pa, pb, crossings], dim=1)
    valid = torch.cat(
        [_inside_convex(pa, pb, tol), _inside_convex(pb, pa, tol), crossing.flatten(1)], dim=1
    )
    count = valid.sum(1, keepdim=True).clamp(min=1)
    mean = (points * valid[..., None]).sum(1) / count
    angle = torch.atan2(points[..., 0] - mean[:, None, 0], points[..., 1] - mean[:, None, 1])
    order = torch.where(valid, angle, torch.full_like(angle, 10.0)).argsort(dim=1)
    hull = points.gather(1, order[..., None].expand(-1, -1, 2))
    kept = valid.gather(1, order)
    # Invalid points (sorted last) repeat the first valid one and add nothing to the shoelace sum.
    hull = torch.where(kept[..., None], hull, hull[:, :1])
    area = _cross(hull, hull.roll(-1, dims=1)).sum(-1).abs() / 2
    area = torch.where(valid.sum(1) >= 3, area, torch.zeros_like(area))
    return area if _is_torch(a) else area.numpy()


def rectangle_iou_exact(a: Array, b: Array) -> Array:
    """Exact IoU ``(N,)`` of convex polygons ``a[i]`` and ``b[i]`` ``(N, V, 2)`` (0 if no union)."""
    inter = convex_intersection_areas(_as_torch64(a), _as_torch64(b))
    union = polygon_areas(_as_torch64(a)) + polygon_areas(_as_torch64(b)) - inter
    iou = torch.where(union > 0, inter / torch.where(union > 0, union, 1.0), 0.0)
    return iou if _is_torch(a) else iou.numpy()


__all__ += [
    "convex_intersection_areas",
    "polygon_areas",
    "raster_areas",
    "rectangle_iou_exact",
    "rectangle_iou_raster_pairs",
]
