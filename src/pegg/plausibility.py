"""Whether detected grasps could work, judged from object masks alone (numpy, batched).

A grasp is *plausible* when

1. its centre lies on an object (a non-zero pixel of the frame's object mask);
2. both jaw ends, the centre +- opening / 2 along the grasp axis (``docs/protocol.md``
   section 1: the axis at ``theta`` is ``(drow, dcol) = (-sin theta, cos theta)``), lie off
   every object (the fingers close from free space, not through it or a neighbour; an end
   outside the frame counts as free space);
3. its opening in metres, ``opening_px * depth / fx`` (``depth``: the z-depth at the centre),
   is within the gripper's plausible openings (:attr:`pegg.gripper.Gripper.plausible_openings_m`).

Given each frame's camera (``cameras``: the depth rules; without them the mask-only score
above, kept for comparison), also

4. finger footprints: each finger's footprint at the open position, the gripper's jaw width
   across the axis by its finger thickness outwards from the jaw end
   (:class:`pegg.executability.GripperBody`, laid out at the centre's ``fx / z``), holds no
   object pixel (a neighbour off the axis line, or the object's own corner, under a finger);
5. antipodal contacts: closing along the axis, each finger meets the object and the surface
   normal there, from the true depth's height above the table (the plane fitted to the
   mask's table pixels), lies within the labeller's friction cone: the contact rule of
   :func:`pegg.executability.check_grasps`, the one the predictor's check applies.

Per set of frames: the top-1 plausible rate (the best grasp is plausible) and the share of
plausible grasps among the top 5; a missing grasp (fewer detected) counts as implausible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from pegg.camera import PinholeCamera, valid_depth
from pegg.detection import TOP_K
from pegg.executability import Checks, check_grasps
from pegg.geometry import Grasps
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
    centres, angles, openings = np.zeros((b, k, 2)), np.zeros((b, k)), np.zeros((b, k))
    valid = np.zeros((b, k), dtype=bool)
    for i, found in enumerate(grasps):
        n = min(len(found), k)
        fields = [
            np.asarray(_numpy(getattr(found, f))[:n], dtype=np.float64)
            for f in ("centres", "angles", "openings")
        ]
        centres[i, :n], angles[i, :n], openings[i, :n] = fields
        valid[i, :n] = True
    return centres, angles, openings, valid


def _numpy(values: Any) -> np.ndarray:
    return values.detach().cpu().numpy() if hasattr(values, "detach") else np.asarray(values)


def _fingers_off_objects(
    masks: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    angles: np.ndarray,
    openings: np.ndarray,
    px_per_m: np.ndarray,
    checks: Checks,
) -> np.ndarray:
    """Whether both finger footprints (rule 4) of grasps ``(B, K)`` hold no object pixel."""
    g = checks.gripper
    step = checks.step_m
    w = np.linspace(0.0, g.finger_m, max(2, math.ceil(g.finger_m / step) + 1))
    v = np.linspace(-g.jaw_m / 2, g.jaw_m / 2, max(2, math.ceil(g.jaw_m / step) + 1))
    ar, ac = -np.sin(angles), np.cos(angles)  # the axis, (drow, dcol)
    free = np.ones(rows.shape, dtype=bool)
    for side in (1.0, -1.0):
        u = side * (openings[..., None, None] / 2 + w[:, None] * px_per_m[..., None, None])
        across = v[None, :] * px_per_m[..., None, None]
        r = rows[..., None, None] + u * ar[..., None, None] + across * ac[..., None, None]
        c = cols[..., None, None] + u * ac[..., None, None] - across * ar[..., None, None]
        b, k = rows.shape
        hit = _on_object(masks, r.reshape(b, -1), c.reshape(b, -1)).reshape(r.shape)
        free &= ~hit.any(axis=(-1, -2))
    return free


def _antipodal(
    centres: np.ndarray,
    angles: np.ndarray,
    openings: np.ndarray,
    mask: np.ndarray,
    depth: np.ndarray,
    camera: PinholeCamera,
    checks: Checks,
) -> np.ndarray:
    """Whether grasps ``(K,)`` of one frame have antipodal contacts (rule 5)."""
    from pegg.inference.metric.plane import fit_plane  # pegg.inference imports this module

    table = np.asarray(mask) == 0
    plane = fit_plane(depth, camera, mask=table if table.sum() >= 3 else None)
    k = len(angles)
    grasps = Grasps(centres, angles, openings, np.zeros(k))
    result = check_grasps(grasps, depth, camera, plane, checks)
    return np.isfinite(result.antipodal_deg) & (
        np.nan_to_num(result.antipodal_deg, nan=90.0) <= checks.gripper.friction_deg + 1e-9
    )


def plausible_grasps(
    centres: np.ndarray,
    angles: np.ndarray,
    openings_px: np.ndarray,
    valid: np.ndarray,
    masks: np.ndarray,
    depth: np.ndarray,
    fx: float | np.ndarray,
    min_opening_m: float = MIN_OPENING_M,
    max_opening_m: float = MAX_OPENING_M,
    cameras: Sequence[PinholeCamera] | None = None,
    checks: Checks | None = None,
) -> np.ndarray:
    """Which grasps ``(B, K)`` are plausible (module docstring).

    ``centres`` ``(B, K, 2)`` (row, col) px, ``angles`` ``(B, K)`` rad, ``openings_px``
    ``(B, K)``, ``valid`` ``(B, K)`` (False for padding: a missing grasp, never plausible);
    ``masks`` ``(B, H, W)`` object masks (non-zero on any object), ``depth`` ``(B, H, W)``
    z-depth metres, ``fx`` the focal length in pixels (a number or ``(B,)``); ``cameras``:
    each frame's intrinsics, for the finger-footprint and antipodal rules (``None``: the
    mask-only score, rules 1-3); ``checks``: the gripper and sampling of those rules.
    """
    centres = np.asarray(centres, dtype=np.float64)
    angles, openings = (np.asarray(a, dtype=np.float64) for a in (angles, openings_px))
    masks, depth = np.asarray(masks), np.asarray(depth, dtype=np.float64)
    rows, cols = centres[..., 0], centres[..., 1]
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
    plausible = np.asarray(valid, dtype=bool) & centre_on & jaws_off & fits
    if cameras is None:
        return plausible
    if len(cameras) != b:
        raise ValueError(f"plausible_grasps: {len(cameras)} cameras for {b} frames")
    checks = Checks() if checks is None else checks
    safe_z = np.where(valid_depth(z), z, np.inf)
    px_per_m = np.broadcast_to(np.asarray(fx, dtype=np.float64), (b,))[:, None] / safe_z
    plausible &= _fingers_off_objects(masks, rows, cols, angles, openings, px_per_m, checks)
    for i, camera in enumerate(cameras):
        if plausible[i].any():
            plausible[i] &= _antipodal(
                centres[i], angles[i], openings[i], masks[i], depth[i], camera, checks
            )
    return plausible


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
