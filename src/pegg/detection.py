"""Peak detection: the best grasps of post-processed maps (``docs/protocol.md`` section 8).

- :func:`detect_grasps`: the best local maxima of quality with the semantics of
  ``skimage.feature.peak_local_max(q, min_distance, threshold_abs, num_peaks=k)``;
- :func:`detect_outputs`: raw network maps to grasps, :func:`pegg.encoding.postprocess` then
  :func:`detect_grasps`, keeping the post-processed maps: the one path that validation,
  testing, evaluation and prediction share (:func:`predict_grasps` is its grasps).

Maps are ``(B, H, W)`` (or ``(B, 1, H, W)`` for the raw maps); points are ``(row, col)`` pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from pegg.encoding import MAP_NAMES, check_maps, postprocess
from pegg.geometry import Grasps
from pegg.peaks import MIN_DISTANCE_PX, THRESHOLD, TOP_K, PeakSettings

__all__ = [
    "MIN_DISTANCE_PX",
    "THRESHOLD",
    "TOP_K",
    "Detection",
    "PeakSettings",
    "detect_grasps",
    "detect_outputs",
    "max_filter",
    "predict_grasps",
    "spread_grasps",
]


def _max_filter_1d(x: torch.Tensor, radius: int, dim: int) -> torch.Tensor:
    """Maximum over windows of ``2 * radius + 1`` along ``dim`` (out-of-image samples ignored),
    by doubling: a window of ``2w`` is the maximum of two shifted windows of ``w``."""
    pad = [0, 0] * (x.dim() - 1 - dim) + [radius, radius]
    m = F.pad(x, pad, value=-math.inf)
    size, w = 2 * radius + 1, 1
    while w < size:
        step = min(w, size - w)
        n = m.shape[dim] - step
        m = torch.maximum(m.narrow(dim, 0, n), m.narrow(dim, step, n))
        w += step
    return m


def max_filter(x: torch.Tensor, radius: int) -> torch.Tensor:
    """Maximum of maps ``(B, H, W)`` over square windows of side ``2 * radius + 1``.

    Equals ``scipy.ndimage.maximum_filter(x, size=2 * radius + 1, mode="nearest")`` per image.
    """
    return _max_filter_1d(_max_filter_1d(x, radius, 2), radius, 1)


def _peak_mask(q: torch.Tensor, min_distance: int, threshold: torch.Tensor) -> torch.Tensor:
    """Candidate peaks ``(B, H, W)``: window maxima above ``threshold``, off the border."""
    if min_distance == 0:
        return q > threshold[:, None, None]
    mask = (q == max_filter(q, min_distance)) & (q > threshold[:, None, None])
    mask[:, :min_distance] = False
    mask[:, -min_distance:] = False
    mask[:, :, :min_distance] = False
    mask[:, :, -min_distance:] = False
    # A constant image (every pixel equal to its window maximum) has no peak.
    flat = q.flatten(1)
    mask &= (flat.amax(1) > flat.amin(1))[:, None, None]
    return mask


def _sorted_candidates(
    mask: torch.Tensor, q: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Candidates per image, highest first (ties in row-major order), padded to ``(B, M)``:
    positions ``(B, M, 2)`` (row, col), values and validity ``(B, M)``."""
    b, r, c = mask.nonzero(as_tuple=True)
    v = q[b, r, c]
    order = torch.sort(v, descending=True, stable=True).indices
    order = order[torch.sort(b[order], stable=True).indices]
    b, r, c, v = b[order], r[order], c[order], v[order]
    counts = torch.bincount(b, minlength=q.shape[0])
    width = int(counts.max()) if len(b) else 0
    slot = torch.arange(len(b), device=q.device) - (counts.cumsum(0) - counts)[b]
    pos = torch.zeros(q.shape[0], width, 2, dtype=torch.long, device=q.device)
    val = torch.full((q.shape[0], width), -math.inf, dtype=q.dtype, device=q.device)
    valid = torch.zeros(q.shape[0], width, dtype=torch.bool, device=q.device)
    pos[b, slot] = torch.stack([r, c], dim=1)
    val[b, slot] = v
    valid[b, slot] = True
    return pos, val, valid


def _spaced_peaks(
    pos: torch.Tensor, valid: torch.Tensor, k: int, min_distance: int, p_norm: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Greedy spacing in candidate order (``skimage``'s ``ensure_spacing``): each accepted peak
    removes the later candidates closer than ``min_distance`` (Minkowski ``p_norm``).

    Returns the accepted slots ``(B, k)`` and whether each exists ``(B, k)``.
    """
    alive = valid.clone()
    rows = torch.arange(pos.shape[0], device=pos.device)
    slots, found = [], []
    posf = pos.to(torch.float64)
    for i in range(k):
        slot = alive.to(torch.uint8).argmax(1)  # first live candidate (the highest)
        found.append(alive[rows, slot])
        slots.append(slot)
        if i + 1 == k:
            break
        gap = (posf - posf[rows, slot][:, None]).abs()
        dist = gap.amax(-1) if math.isinf(p_norm) else (gap**p_norm).sum(-1) ** (1 / p_norm)
        alive &= dist >= min_distance
        alive[rows, slot] = False
    return torch.stack(slots, 1), torch.stack(found, 1)


def _batch_peaks(
    q: torch.Tensor, thr: torch.Tensor, k: int, min_distance: int, p_norm: float
) -> tuple[torch.Tensor, torch.Tensor, list[int]]:
    """Peaks of a batch of maps ``(B, H, W)`` at once (GPU maps): image index ``(N,)`` and
    position ``(N, 2)`` of each, best first within an image, and the count per image."""
    mask = _peak_mask(q, min_distance, thr)
    pos, _, valid = _sorted_candidates(mask, q)
    if pos.shape[1] == 0:
        found = torch.zeros(q.shape[0], k, dtype=torch.bool, device=q.device)
        image, peaks = found.nonzero()[:, 0], pos.new_zeros(0, 2)
    else:
        slots, found = _spaced_peaks(pos, valid, k, min_distance, p_norm)
        image, rank = found.nonzero(as_tuple=True)  # per image, best first
        peaks = pos[image, slots[image, rank]]
    return image, peaks, found.sum(1).tolist()


def _image_peaks(
    q: np.ndarray,
    threshold: float,
    k: int,
    min_distance: int,
    p_norm: float,
    tie_tolerance: float = 0.0,
) -> np.ndarray:
    """Peaks ``(n, 2)`` int64 (row, col), best first, of one float32 map ``(H, W)`` (CPU maps):
    the rule of :func:`_peak_mask`, :func:`_sorted_candidates` and :func:`_spaced_peaks`, with
    OpenCV's window maximum (border replicated, which ignores samples outside the image) and
    the spacing loop over this image's candidates only. ``tie_tolerance``: see
    :func:`detect_grasps`."""
    q = np.ascontiguousarray(q)
    if min_distance == 0:
        rows, cols = np.nonzero(q > threshold)
    elif not q.max() > q.min():  # a constant image has no peak
        rows = cols = np.zeros(0, dtype=np.int64)
    else:
        side = 2 * min_distance + 1
        window = cv2.dilate(q, np.ones((side, side), np.uint8), borderType=cv2.BORDER_REPLICATE)
        inner = (slice(min_distance, -min_distance),) * 2
        rows, cols = np.nonzero((q[inner] == window[inner]) & (q[inner] > threshold))
        rows, cols = rows + min_distance, cols + min_distance
    return _spaced_pixels(q, rows, cols, k, min_distance, p_norm, tie_tolerance)


def _spaced_pixels(
    q: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    k: int,
    min_distance: int,
    p_norm: float,
    tie_tolerance: float = 0.0,
) -> np.ndarray:
    """The first ``k`` of the candidate pixels ``rows, cols`` of map ``q``, highest first
    (ties in row-major order), each skipping the later ones closer than ``min_distance``
    (Minkowski ``p_norm``): ``(n, 2)`` int64 (row, col)."""
    order = np.argsort(-q[rows, cols], kind="stable")  # highest first, ties in row-major order
    pos = np.stack([rows[order], cols[order]], axis=1).astype(np.int64)
    posf = pos.astype(np.float64)
    alive = np.ones(len(pos), dtype=bool)
    accepted: list[int] = []
    while len(accepted) < k:
        live = np.flatnonzero(alive)
        if not len(live):
            break
        best = int(live[0])
        if tie_tolerance > 0:  # the first in row-major order of the near-equal best ones
            values = q[pos[live, 0], pos[live, 1]]
            tied = live[values >= values[0] - tie_tolerance]
            best = int(tied[np.lexsort((pos[tied, 1], pos[tied, 0]))[0]])
        accepted.append(best)
        gap = np.abs(posf - posf[best])
        dist = gap.max(1) if math.isinf(p_norm) else (gap**p_norm).sum(1) ** (1 / p_norm)
        alive &= dist >= min_distance
        alive[best] = False
    return pos[accepted].reshape(-1, 2)


def _cell_maxima(q: np.ndarray, spacing: int) -> tuple[np.ndarray, np.ndarray]:
    """The best pixel (row, col) of each ``spacing``-square cell of ``q``'s part at least
    ``spacing`` from its border (the first in row-major order of a tie): two pixels of one
    cell lie closer than ``spacing``, so the spacing keeps at most one of them, the best."""
    inner = q[spacing:-spacing, spacing:-spacing]
    h, w = inner.shape
    if h <= 0 or w <= 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ch, cw = -(-h // spacing), -(-w // spacing)
    padded = np.full((ch * spacing, cw * spacing), -np.inf, np.float32)
    padded[:h, :w] = inner
    cells = padded.reshape(ch, spacing, cw, spacing).transpose(0, 2, 1, 3).reshape(ch, cw, -1)
    best = cells.argmax(axis=2)
    rows = np.arange(ch)[:, None] * spacing + best // spacing + spacing
    cols = np.arange(cw)[None, :] * spacing + best % spacing + spacing
    return rows.reshape(-1), cols.reshape(-1)


def spread_grasps(
    quality: np.ndarray,
    angle: np.ndarray,
    opening_px: np.ndarray,
    k: int,
    spacing: int,
    threshold: float,
) -> list[Grasps]:
    """Up to ``k`` grasps of each post-processed map ``(B, H, W)`` (numpy) at its best pixels
    rather than only its peaks: every pixel above ``threshold`` and at least ``spacing`` from
    the border is a candidate, highest first, each skipping the later ones within ``spacing``
    (Chebyshev, as :func:`detect_grasps`). A quality ridge along a long object or a broad
    plateau gives several grasps ``spacing`` apart where it has one peak; the first is its
    best peak. Grasps as :func:`detect_grasps`'s (numpy): angle and opening at the pixel, jaw
    size half the opening."""
    if k < 1 or spacing < 1:
        raise ValueError(f"spread_grasps: need k >= 1 and spacing >= 1; got {k}, {spacing}")
    found = []
    for q, a, o in zip(quality, angle, opening_px, strict=True):
        q = np.ascontiguousarray(q, dtype=np.float32)
        rows, cols = _cell_maxima(q, spacing)
        keep = q[rows, cols] > threshold
        peaks = _spaced_pixels(q, rows[keep], cols[keep], k, spacing, math.inf)
        r, c = peaks[:, 0], peaks[:, 1]
        length = np.asarray(o)[r, c].astype(np.float64)
        found.append(
            Grasps(
                peaks.astype(np.float64),
                np.asarray(a)[r, c].astype(np.float64),
                length,
                length / 2,
                q[r, c].astype(np.float64),
            )
        )
    return found


def detect_grasps(
    quality: torch.Tensor,
    angle: torch.Tensor,
    opening_px: torch.Tensor,
    k: int = 1,
    min_distance: int = MIN_DISTANCE_PX,
    threshold: float | None = THRESHOLD,
    p_norm: float = math.inf,
    tie_tolerance: float = 0.0,
) -> list[Grasps]:
    """The best ``k`` grasps of each image from post-processed maps ``(B, H, W)``.

    Peaks follow ``skimage.feature.peak_local_max(quality, min_distance, threshold_abs=threshold,
    num_peaks=k, p_norm=p_norm)``: pixels equal to the maximum of their
    ``(2 * min_distance + 1)``-square window, above ``threshold`` (``None``: the image minimum),
    at least ``min_distance`` pixels from the border, none in a constant image; highest first
    (ties in row-major order), skipping those closer than ``min_distance`` to a better one.

    ``tie_tolerance`` > 0 (quality units) is the stable tie rule: each next grasp is, of the
    remaining peaks within ``tie_tolerance`` of the best remaining one, the first in row-major
    order (the top-left one), so that two near-equal peaks whose order a small change of the
    maps (bf16 rounding) would swap are picked the same way. ``0`` (default) is
    ``peak_local_max``'s rule, the protocol's.

    Each image gives a :class:`pegg.geometry.Grasps` of torch tensors (possibly empty: a
    failure): centre = peak (row, col), angle = ``angle[peak]`` (rad), opening ``length =
    opening_px[peak]`` (px), jaw size ``length / 2`` and ``quality[peak]``.
    """
    maps = check_maps(quality=quality, angle=angle, opening_px=opening_px)
    if k < 1 or min_distance < 0:
        raise ValueError(
            f"detect_grasps: need k >= 1 and min_distance >= 0; got {k}, {min_distance}"
        )
    q = maps["quality"]
    if threshold is None:
        thr = q.flatten(1).amin(1)
    else:
        thr = torch.full((q.shape[0],), float(threshold), dtype=q.dtype, device=q.device)
    if q.device.type == "cpu" or tie_tolerance > 0:
        found = [
            torch.from_numpy(
                _image_peaks(image, limit, k, int(min_distance), p_norm, float(tie_tolerance))
            ).to(q.device)
            for image, limit in zip(q.detach().cpu().numpy(), thr.tolist(), strict=True)
        ]
        counts = [len(p) for p in found]
        image = torch.repeat_interleave(
            torch.arange(q.shape[0]), torch.tensor(counts, dtype=torch.long)
        ).to(q.device)
        peaks = torch.cat(found) if found else torch.zeros(0, 2, dtype=torch.long)
    else:
        image, peaks, counts = _batch_peaks(q, thr, k, int(min_distance), p_norm)
    r, c = peaks[:, 0], peaks[:, 1]
    centres = peaks.to(q.dtype).split(counts)
    quality = q[image, r, c].split(counts)
    angles = maps["angle"][image, r, c].split(counts)
    length = maps["opening_px"][image, r, c]
    openings, jaws = length.split(counts), (length / 2).split(counts)
    return [
        Grasps(centres=ce, angles=an, openings=le, jaws=wi, quality=qu)
        for ce, an, le, wi, qu in zip(centres, angles, openings, jaws, quality, strict=True)
    ]


class Detection(NamedTuple):
    """A batch's post-processed maps ``(B, H, W)`` (quality, angle in radians, opening in
    pixels: :func:`pegg.encoding.postprocess`) and the grasps detected on them, one
    :class:`~pegg.geometry.Grasps` per image, best first."""

    quality: torch.Tensor
    angle: torch.Tensor
    opening_px: torch.Tensor
    grasps: list[Grasps]


def detect_outputs(
    outputs: Sequence[torch.Tensor],
    k: int = 1,
    min_distance: int = MIN_DISTANCE_PX,
    threshold: float | None = THRESHOLD,
    p_norm: float = math.inf,
    tie_tolerance: float = 0.0,
) -> Detection:
    """The single path from raw network outputs ``(quality, cos, sin, opening)`` (e.g. a
    ``GraspMaps``) to grasps: :func:`pegg.encoding.postprocess`, then :func:`detect_grasps`
    with these options; the post-processed maps are kept for scoring and pictures."""
    if len(outputs) != len(MAP_NAMES):
        raise ValueError(
            f"detect_outputs: expected {len(MAP_NAMES)} maps ({', '.join(MAP_NAMES)}), "
            f"got {len(outputs)}"
        )
    maps = postprocess(*outputs)
    grasps = detect_grasps(
        *maps,
        k=k,
        min_distance=min_distance,
        threshold=threshold,
        p_norm=p_norm,
        tie_tolerance=tie_tolerance,
    )
    return Detection(*maps, grasps)


def predict_grasps(
    outputs: Sequence[torch.Tensor],
    k: int = 1,
    min_distance: int = MIN_DISTANCE_PX,
    threshold: float | None = THRESHOLD,
    p_norm: float = math.inf,
    tie_tolerance: float = 0.0,
) -> list[Grasps]:
    """Grasps from raw network outputs ``(quality, cos, sin, opening)``: the grasps of
    :func:`detect_outputs`."""
    return detect_outputs(outputs, k, min_distance, threshold, p_norm, tie_tolerance).grasps
