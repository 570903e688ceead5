"""IoU of grasp rectangles (``docs/protocol.md`` section 9): raster (pixel sets) and exact.

The rectangle metric's default is the raster IoU of the reference implementations: each polygon
is the set of non-negative integer pixels inside or on its boundary (``pegg.geometry.polygon_mask``,
``skimage.draw.polygon``'s rule), and the IoU counts pixels. The exact IoU uses polygon areas.

- :func:`rectangle_iou_raster`: one pair, pixel by pixel (the reference rule, for checks);
- :func:`rectangle_iou_raster_pairs`: the same for batches of pairs, counted per row span;
- :func:`rectangle_iou_exact`: exact areas of convex polygon intersections.

Polygons are ``(N, V, 2)`` (row, col) pixels, numpy arrays or torch tensors (the result has the
input's kind); computation is in float64 torch.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from pegg.geometry import Array, ArrayLike, ArrayT, points_in_polygon, polygon_mask

__all__ = [
    "convex_intersection_areas",
    "convex_row_spans",
    "polygon_areas",
    "raster_areas",
    "rectangle_iou_exact",
    "rectangle_iou_raster",
    "rectangle_iou_raster_pairs",
]


def rectangle_iou_raster(a: ArrayLike, b: ArrayLike) -> float:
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


_NEAR_INTEGER = 1e-6  # span ends this close to an integer column: points_in_polygon decides


def _as_torch64(x: Array) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.to(torch.float64)
    return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float64))


def _kind(x: ArrayT) -> Any:
    """The array library of ``x``: ``torch`` for a tensor, else ``numpy``."""
    return torch if isinstance(x, torch.Tensor) else np


def convex_row_spans(polys: ArrayT, rows: ArrayT) -> tuple[ArrayT, ArrayT]:
    """First and last integer column inside convex polygons ``(N, V, 2)`` on rows ``(N, R)``.

    Columns are non-negative; an empty row has ``first > last``. On a row, a convex polygon is
    the stretch of columns that every edge's half-plane allows, within the polygon's row and
    column extent; a bound within ``_NEAR_INTEGER`` of an integer is decided by
    :func:`points_in_polygon`, so spans agree pixel for pixel with it. Float64 numpy arrays or
    torch tensors (the result has the input's kind; numpy is faster for a few polygons).
    """
    xp = _kind(polys)
    nxt = polys[:, [*range(1, polys.shape[1]), 0]]
    ri, ci = polys[..., 0], polys[..., 1]
    dr, dc = (nxt - polys)[..., 0], (nxt - polys)[..., 1]
    # Orientation (+1 or -1; a flat polygon counts as +1): going down an edge of a polygon of
    # positive orientation, the inside lies at larger columns, so the edge bounds from the left.
    orient = xp.where(_cross(polys, nxt).sum(-1)[:, None] < 0, -1.0, 1.0)
    side = (xp.sign(dr) * orient)[..., None]  # +1: left bound, -1: right, 0: horizontal
    slope = dc / xp.where(dr == 0, 1.0, dr)
    x = ci[..., None] + (rows[:, None, :] - ri[..., None]) * slope[..., None]  # (N, V, R)
    # Adding 0 or -inf (+inf) keeps only the left (right) bounds, cheaper than masking.
    left = xp.amax(x + xp.where(side > 0, 0.0, -math.inf), 1)
    right = xp.amin(x + xp.where(side < 0, 0.0, math.inf), 1)
    cmin, cmax = xp.amin(ci, 1)[:, None], xp.amax(ci, 1)[:, None]
    in_rows = (xp.amin(ri, 1)[:, None] <= rows) & (rows <= xp.amax(ri, 1)[:, None])
    bounds = xp.stack([xp.maximum(left, cmin), xp.minimum(right, cmax)])
    empty = xp.stack([xp.full_like(ri[:1, :1], math.inf), xp.full_like(ri[:1, :1], -math.inf)])
    bounds = xp.where(in_rows, bounds, empty)
    ends = xp.stack([xp.ceil(bounds[0]), xp.floor(bounds[1])])
    nearest = xp.round(bounds)
    with np.errstate(invalid="ignore"):  # inf - inf on empty rows: NaN, never near
        near = xp.abs(bounds - nearest) < _NEAR_INTEGER
    if bool(near.any()):
        end, idx, row = near.nonzero(as_tuple=True) if xp is torch else near.nonzero()
        col = nearest[end, idx, row]
        inside = points_in_polygon(rows[idx, row, None], col[:, None], polys[idx])[:, 0]
        step = 1.0 - 2.0 * end  # outside: first moves right, last moves left
        ends[end, idx, row] = xp.where(inside, col, col + step)
    return ends[0].clip(min=0), ends[1]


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


def raster_areas(polys: ArrayT) -> ArrayT:
    """Pixel counts ``(N,)`` of convex polygons ``(N, V, 2)`` (row, col).

    Pixels are the non-negative integer points inside or on the boundary, exactly the pixels
    :func:`polygon_mask` sets (with no upper image bound).
    """
    p = _as_torch64(polys)
    low, high = p[..., 0].amin(-1), p[..., 0].amax(-1)
    rows = _row_grid(low, _row_count(low, high))
    counts = _span_counts(*convex_row_spans(p, rows))
    return counts if isinstance(polys, torch.Tensor) else counts.numpy()


def rectangle_iou_raster_pairs(a: ArrayT, b: ArrayT, pairs: Array | None = None) -> ArrayT:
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
    first, last = convex_row_spans(polys, rows)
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
    return iou if isinstance(a, torch.Tensor) else iou.numpy()


def _cross(u: ArrayT, v: ArrayT) -> ArrayT:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def polygon_areas(polys: ArrayT) -> ArrayT:
    """Exact areas ``(N,)`` of simple polygons ``(N, V, 2)`` (shoelace formula), square pixels."""
    p = _as_torch64(polys)
    area = _cross(p, p.roll(-1, dims=1)).sum(-1).abs() / 2
    return area if isinstance(polys, torch.Tensor) else area.numpy()


def _inside_convex(points: torch.Tensor, polys: torch.Tensor, tol: float) -> torch.Tensor:
    """Whether points ``(N, P, 2)`` lie in (or within ``tol`` of) convex polygons ``(N, V, 2)``."""
    edges = polys.roll(-1, dims=1) - polys
    orient = torch.sign(_cross(polys, polys.roll(-1, dims=1)).sum(-1))[:, None, None]
    side = _cross(edges[:, None], points[:, :, None] - polys[:, None]) * orient
    return (side >= -tol * edges.norm(dim=-1)[:, None]).all(-1) & (orient[:, :, 0] != 0)


def convex_intersection_areas(a: ArrayT, b: ArrayT, tol: float = 1e-9) -> ArrayT:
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
    return area if isinstance(a, torch.Tensor) else area.numpy()


def rectangle_iou_exact(a: ArrayT, b: ArrayT) -> ArrayT:
    """Exact IoU ``(N,)`` of convex polygons ``a[i]`` and ``b[i]`` ``(N, V, 2)`` (0 if no union)."""
    pa, pb = _as_torch64(a), _as_torch64(b)
    inter = convex_intersection_areas(pa, pb)
    union = polygon_areas(pa) + polygon_areas(pb) - inter
    iou = torch.where(union > 0, inter / torch.where(union > 0, union, 1.0), 0.0)
    return iou if isinstance(a, torch.Tensor) else iou.numpy()
