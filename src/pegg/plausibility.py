"""Whether detected grasps could work, judged from object masks alone (numpy, batched).

A grasp is *plausible* when

1. its centre lies on an object (a non-zero pixel of the frame's object mask);
2. both jaw ends, the centre +- opening / 2 along the grasp axis (``docs/protocol.md``
   section 1: the axis at ``theta`` is ``(drow, dcol) = (-sin theta, cos theta)``), lie off
   every object (the fingers close from free space, not through it or a neighbour; an end
   outside the frame counts as free space);
3. its opening in metres, ``opening_px * depth / fx`` (``depth``: the z-depth at the centre),
   is within the gripper's plausible openings (:attr:`pegg.gripper.Gripper.plausible_openings_m`).

Per set of frames: the top-1 plausible rate (the best grasp is plausible) and the share of
plausible grasps among the top 5; a missing grasp (fewer detected) counts as implausible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pegg.detection import TOP_K
from pegg.gripper import Gripper

__all__ = [
    "MAX_OPENING_M",
    "MIN_OPENING_M",
    "grasp_slots",
    "plausible_grasps",
    "plausibility_scores",
]

MIN_OPENING_M, MAX_OPENING_M = Gripper().plausible_openings_m
"""The narrowest and widest plausible openings, metres: the gripper's label range widened by its
margin on each side (:attr:`pegg.gripper.Gripper.plausible_openings_m`, 5 and 85 mm)."""


def _on_object(masks: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Whether points ``(B, K)`` of each frame's mask ``(B, H, W)`` are on an object (points
    outside the frame are not)."""
    b, height, width = masks.shape
    r, c = np.rint(rows).astype(np.int64), np.rint(cols).astype(np.int64)
    inside = (r >= 0) & (r < height) & (c >= 0) & (c < width)
    frame = np.broadcast_to(np.arange(b)[:, None], r.shape)
    hit = np.zeros(r.shape, dtype=bool)
    hit[inside] = masks[frame[inside], r[inside], c[inside]] != 0
    return hit


def grasp_slots(
    grasps: Sequence[Any], k: int = TOP_K
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The first ``k`` grasps of each frame's :class:`~pegg.geometry.Grasps` (numpy or torch,
    best first) as the padded arrays :func:`plausible_grasps` takes: centres ``(B, k, 2)``,
    angles and openings ``(B, k)`` and ``valid`` ``(B, k)`` (False where a frame has fewer)."""
    b = len(grasps)
    centers, angles, openings = np.zeros((b, k, 2)), np.zeros((b, k)), np.zeros((b, k))
    valid = np.zeros((b, k), dtype=bool)
    for i, found in enumerate(grasps):
        n = min(len(found), k)
        fields = [
            np.asarray(_numpy(getattr(found, f))[:n], dtype=np.float64)
            for f in ("centers", "angles", "openings")
        ]
        centers[i, :n], angles[i, :n], openings[i, :n] = fields
        valid[i, :n] = True
    return centers, angles, openings, valid


def _numpy(values: Any) -> np.ndarray:
    return values.detach().cpu().numpy() if hasattr(values, "detach") else np.asarray(values)


def plausible_grasps(
    centers: np.ndarray,
    angles: np.ndarray,
    openings_px: np.ndarray,
    valid: np.ndarray,
    masks: np.ndarray,
    depth: np.ndarray,
    fx: float | np.ndarray,
    min_opening_m: float = MIN_OPENING_M,
    max_opening_m: float = MAX_OPENING_M,
) -> np.ndarray:
    """Which grasps ``(B, K)`` are plausible (module docstring).

    ``centers`` ``(B, K, 2)`` (row, col) px, ``angles`` ``(B, K)`` rad, ``openings_px``
    ``(B, K)``, ``valid`` ``(B, K)`` (False for padding: a missing grasp, never plausible);
    ``masks`` ``(B, H, W)`` object masks (non-zero on any object), ``depth`` ``(B, H, W)``
    z-depth metres, ``fx`` the focal length in pixels (a number or ``(B,)``).
    """
    centers = np.asarray(centers, dtype=np.float64)
    angles, openings = (np.asarray(a, dtype=np.float64) for a in (angles, openings_px))
    masks, depth = np.asarray(masks), np.asarray(depth, dtype=np.float64)
    rows, cols = centers[..., 0], centers[..., 1]
    half_r, half_c = -np.sin(angles) * openings / 2, np.cos(angles) * openings / 2
    centre_on = _on_object(masks, rows, cols)
    jaws_off = ~_on_object(masks, rows + half_r, cols + half_c) & ~_on_object(
        masks, rows - half_r, cols - half_c
    )
    b, height, width = depth.shape
    r = np.clip(np.rint(rows).astype(np.int64), 0, height - 1)
    c = np.clip(np.rint(cols).astype(np.int64), 0, width - 1)
    z = depth[np.arange(b)[:, None], r, c]
    opening_m = openings * z / np.broadcast_to(np.asarray(fx, dtype=np.float64), (b,))[:, None]
    fits = (opening_m >= min_opening_m) & (opening_m <= max_opening_m)
    return np.asarray(valid, dtype=bool) & centre_on & jaws_off & fits


def plausibility_scores(plausible: np.ndarray, top: int = 5) -> dict[str, float]:
    """``top1_plausible``: the share of frames whose best grasp is plausible;
    ``top5_plausible_share``: plausible grasps among the first ``top`` slots of every frame
    (``plausible`` ``(B, K)``, best first; slots beyond ``K`` are missing grasps)."""
    plausible = np.asarray(plausible, dtype=bool)
    if plausible.ndim != 2 or plausible.shape[0] == 0:
        raise ValueError(f"plausibility_scores: expected (frames, grasps); got {plausible.shape}")
    first = plausible[:, :top]
    return {
        "top1_plausible": float(plausible[:, 0].mean()) if plausible.shape[1] else 0.0,
        f"top{top}_plausible_share": float(first.sum() / (plausible.shape[0] * top)),
    }
