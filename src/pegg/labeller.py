"""Antipodal parallel-jaw grasp labels from a top-down object mask and depth image.

Used by the synthetic data generator (:mod:`pegg.data.synthetic`) to label its scenes and by the
simulator's oracle (:class:`pegg.sim.oracle.OraclePredictor`) to label each camera frame; numpy,
OpenCV and :mod:`pegg.geometry` only (no pybullet).

The labelling rule, per object (all image quantities in pixels, ``(row, col)``, angles in the
convention of :mod:`pegg.geometry`):

1. Candidates: centres drawn uniformly from the object's visible pixels, angles uniform in
   ``[-pi/2, pi/2)``.
2. Contacts: along the grasp axis, on both sides of the centre, on ``jaw_lines`` lines spread
   across the jaw, find the outermost object pixel within reach; the contact on each side is the
   outermost over the lines (where a closing jaw would touch first).
3. Opening = distance between the two contacts + ``2 * margin``; it must lie within the gripper's
   range (``min_opening_m .. max_opening_m`` converted with ``fx / z`` at the object's median
   depth), and the object must not reach past the longest ray (too wide).
4. Fingers: everything the open fingers sweep and occupy on each side (up to
   ``margin + finger`` past the contact, across the jaw) must be free table (table label and
   depth at table height), never another object nor outside the image.
5. Antipodal: the outward contour normal at each contact (gradient of the Gaussian-smoothed object
   mask) lies within the friction cone (half-angle ``friction_deg``) around the axis direction
   pointing out of the object on that side.
6. Support and centring: on each side at least half of the jaw lines meet the object (the part
   fills half the jaw or more), and the midpoint of the two contacts lies on the object.

Accepted candidates are re-centred on the midpoint of their contacts, ranked by the worse of
their two normal alignments and thinned by non-maximum suppression (centres closer than half a
jaw at angles within 15 degrees). Rejected candidates with contacts become negatives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from pegg.geometry import Grasps, angle_difference, grasps_to_rectangles
from pegg.gripper import Gripper


@dataclass(frozen=True)
class Sampling:
    """How hard to look: candidates per object, grasps kept per object, jaw lines across the
    jaw, the ray step (pixels) and the fewest visible pixels an object needs to be labelled."""

    candidates: int = 256
    max_positives: int = 20
    max_negatives: int = 10
    jaw_lines: int = 5
    step: float = 0.5
    min_pixels: int = 30


@dataclass
class GraspLabels:
    """Positive and negative grasps of a scene (pixels, radians) and the object label of each
    positive."""

    positives: Grasps
    negatives: Grasps
    objects: np.ndarray


def _empty() -> Grasps:
    z = np.zeros(0)
    return Grasps(np.zeros((0, 2)), z, z.copy(), z.copy())


def _concat(parts: list[Grasps]) -> Grasps:
    if not parts:
        return _empty()
    return Grasps(
        np.concatenate([g.centres for g in parts]),
        np.concatenate([g.angles for g in parts]),
        np.concatenate([g.openings for g in parts]),
        np.concatenate([g.jaws for g in parts]),
    )


def unit_axes(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit grasp-axis and jaw directions ``(N, 2)`` (row, col) of ``angles`` (radians), taken
    from :func:`pegg.geometry.grasps_to_rectangles` (corner 0 -> 1 and corner 1 -> 2)."""
    n = angles.shape[0]
    corners = grasps_to_rectangles(np.zeros((n, 2)), angles, np.ones(n), np.ones(n))
    return corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 1]


def _suppress(
    centres: np.ndarray, angles: np.ndarray, order: np.ndarray, radius: float, limit: int
) -> list[int]:
    """Greedy non-maximum suppression in ``order``: keep a grasp unless a kept one is within
    ``radius`` pixels at an angle within 15 degrees; at most ``limit``."""
    kept: list[int] = []
    for i in order:
        if len(kept) >= limit:
            break
        if kept:
            near = np.hypot(*(centres[kept] - centres[i]).T) < radius
            similar = angle_difference(angles[kept], angles[i]) < math.radians(15)
            if np.any(near & similar):
                continue
        kept.append(int(i))
    return kept


def _sample(image: np.ndarray, rows: np.ndarray, cols: np.ndarray, outside: float) -> np.ndarray:
    """Nearest-pixel lookup of ``image`` at float ``(rows, cols)``; ``outside`` off the image."""
    h, w = image.shape
    r = np.rint(rows).astype(np.int64)
    c = np.rint(cols).astype(np.int64)
    ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    out = np.full(rows.shape, outside, dtype=image.dtype)
    out[ok] = image[r[ok], c[ok]]
    return out


def _object_grasps(
    label: int,
    depth: np.ndarray,
    labels: np.ndarray,
    table_depth: float,
    fx: float,
    rng: np.random.Generator,
    gripper: Gripper,
    sampling: Sampling,
) -> tuple[Grasps, Grasps]:
    """Positive and negative grasps of object ``label`` (the rule in the module docstring)."""
    candidates, jaw_lines, step = sampling.candidates, sampling.jaw_lines, sampling.step
    mask = labels == label
    rows, cols = np.nonzero(mask)
    px_per_m = fx / float(np.median(depth[mask]))
    min_open, max_open = gripper.min_opening_m * px_per_m, gripper.max_opening_m * px_per_m
    jaw, margin = gripper.jaw_m * px_per_m, gripper.margin_m * px_per_m
    clearance = margin + gripper.finger_m * px_per_m

    pick = rng.integers(0, rows.size, candidates)
    centres = np.stack([rows[pick], cols[pick]], 1) + rng.uniform(-0.5, 0.5, (candidates, 2))
    angles = rng.uniform(-math.pi / 2, math.pi / 2, candidates)
    axis, perp = unit_axes(angles)

    t = np.arange(0.0, max_open + clearance + step, step)  # (K,) distance from the centre
    sides = np.array([1.0, -1.0])
    offsets = np.linspace(-0.5, 0.5, jaw_lines) * jaw  # (J,) across the jaw
    # points (C, 2 sides, J lines, K samples)
    pr = (
        centres[:, 0, None, None, None]
        + sides[None, :, None, None] * t[None, None, None, :] * axis[:, 0, None, None, None]
        + offsets[None, None, :, None] * perp[:, 0, None, None, None]
    )
    pc = (
        centres[:, 1, None, None, None]
        + sides[None, :, None, None] * t[None, None, None, :] * axis[:, 1, None, None, None]
        + offsets[None, None, :, None] * perp[:, 1, None, None, None]
    )
    lab = _sample(labels, pr, pc, outside=-1)
    dep = _sample(depth, pr, pc, outside=np.float32(0))
    on_object = lab == label
    free = (lab == 0) & (dep >= table_depth - gripper.table_tolerance_m)

    k_count = t.size
    hit = on_object.any(-1)
    last = np.where(hit, k_count - 1 - np.argmax(on_object[..., ::-1], axis=-1), -1)  # (C, 2, J)
    too_wide = (last == k_count - 1).any((-1, -2))
    reach = np.where(hit, t[np.maximum(last, 0)] + step / 2, -np.inf)
    line = np.argmax(reach, axis=-1)  # (C, 2) line of the outermost contact
    contact_t = np.take_along_axis(reach, line[..., None], -1)[..., 0]  # (C, 2)
    has_contacts = np.isfinite(contact_t).all(-1)
    contact_t = np.where(np.isfinite(contact_t), contact_t, 0.0)
    opening = contact_t.sum(-1) + 2 * margin
    in_range = (opening >= min_open) & (opening <= max_open) & ~too_wide

    # Fingers: samples outside the object up to the clearance must be free table.
    zone = t[None, None, None, :] <= contact_t[:, :, None, None] + clearance
    blocked = (zone & ~on_object & ~free).any((1, 2, 3))

    # Normals at the contacts from the smoothed mask (outward = -gradient).
    sigma = max(1.0, 0.002 * px_per_m)
    smooth = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma)
    grad_r, grad_c = np.gradient(smooth)
    last_at = np.take_along_axis(last, line[..., None], -1)[..., 0]  # (C, 2)
    k_idx = np.maximum(last_at, 0)
    c_idx = np.arange(candidates)[:, None]
    s_idx = np.arange(2)[None, :]
    contact_r = pr[c_idx, s_idx, line, k_idx]
    contact_c = pc[c_idx, s_idx, line, k_idx]
    nr = -_sample(grad_r, contact_r, contact_c, outside=np.float32(0))
    nc = -_sample(grad_c, contact_r, contact_c, outside=np.float32(0))
    norm = np.hypot(nr, nc)
    outward_r = sides[None, :] * axis[:, 0, None]
    outward_c = sides[None, :] * axis[:, 1, None]
    alignment = (nr * outward_r + nc * outward_c) / np.maximum(norm, 1e-9)  # cos, (C, 2)
    alignment = np.where(norm > 1e-4, alignment, -1.0)
    antipodal = (alignment >= math.cos(math.radians(gripper.friction_deg))).all(-1)

    shift = (contact_t[:, 0] - contact_t[:, 1]) / 2
    new_centers = centres + axis * shift[:, None]
    supported = (hit.sum(-1) >= (jaw_lines + 1) // 2).all(-1)  # the part fills half the jaw
    centred = _sample(labels, new_centers[:, 0], new_centers[:, 1], outside=-1) == label
    accepted = has_contacts & in_range & ~blocked & antipodal & supported & centred
    openings = np.clip(opening, min_open, max_open)
    score = alignment.min(-1)

    def select(which: np.ndarray, limit: int) -> Grasps:
        idx = np.nonzero(which)[0]
        order = idx[np.argsort(-score[idx], kind="stable")]
        keep = _suppress(new_centers, angles, order, jaw / 2, limit)
        return Grasps(new_centers[keep], angles[keep], openings[keep], np.full(len(keep), jaw))

    return (
        select(accepted, sampling.max_positives),
        select(has_contacts & ~accepted, sampling.max_negatives),
    )


def sample_grasps(
    depth: np.ndarray,
    labels: np.ndarray,
    table_depth: float,
    fx: float,
    rng: np.random.Generator,
    gripper: Gripper | None = None,
    sampling: Sampling | None = None,
) -> GraspLabels:
    """Antipodal grasps on every object of a scene (the rule in this module's docstring).

    ``depth`` (H, W) z-depth metres, ``labels`` (H, W) int (0 table, k > 0 objects),
    ``table_depth`` the table's z-depth (metres), ``fx`` the focal length (pixels).
    """
    gripper = gripper or Gripper()
    sampling = sampling or Sampling()
    positives, negatives, owners = [], [], []
    for label in np.unique(labels):
        if label <= 0 or np.count_nonzero(labels == label) < sampling.min_pixels:
            continue
        pos, neg = _object_grasps(
            int(label), depth, labels, table_depth, fx, rng, gripper, sampling
        )
        positives.append(pos)
        negatives.append(neg)
        owners.append(np.full(len(pos), int(label)))
    objects = np.concatenate(owners) if owners else np.zeros(0, np.int64)
    return GraspLabels(_concat(positives), _concat(negatives), objects)
