"""Executability: whether a parallel-jaw gripper can take a grasp, judged from the depth frame.

A candidate (frame pixels: centre, angle, opening) is checked against the frame's z-depth
(metres), its intrinsics (:class:`pegg.camera.PinholeCamera`) and the working plane (the table,
:class:`pegg.inference.metric.plane.Plane`, fitted or known). Heights are metres above the plane.
The gripper comes down along the plane's normal; its footprints are laid out in the image at the
scale of the grasp centre (``fx / z`` pixels per metre, ``z`` the median z-depth of the centre's
5 x 5 window): exact for a camera looking straight down, an approximation under tilt. The grasp
axis at ``theta`` is ``(drow, dcol) = (-sin theta, cos theta)`` (``docs/protocol.md`` section 1),
the jaw direction across it ``(cos theta, sin theta)``.

Heights along the way (per candidate):

- the object top ``top``: the highest valid point between the open fingers (the opening along
  the axis, the jaw width across);
- the highest point under the palm's footprint ``palm_top`` (``palm_length`` along the axis,
  ``palm_width`` across, centred; at least ``top``);
- the fingertips' height ``tip = max(palm_top - (finger_length - margin), tip_clearance)``:
  the gripper goes down until its palm is ``margin`` above everything under it or its
  fingertips ``tip_clearance`` above the table; the grasp depth ``top - tip`` is at most the
  finger length;
- the palm's underside ``tip + finger_length``.

The rules, in the order a rejection is named (:data:`REASONS`):

1. ``finger_blocked``: each finger's footprint at the open position (the jaw width across, the
   finger thickness outwards from ``opening / 2``) swept down to the fingertip must be free:
   no valid depth point higher than ``max(tip, free_fraction * top)`` in it (``free_fraction``
   0.5, the jaw check's). A neighbour under one finger (on or off the axis line), a bin wall,
   the object's own corner or overhang are rejections; something lower (a depth edge's smear,
   a low object) holds the fingertips up on it, ``tip`` rising to its top, and is a rejection
   only where the grasp depth left is less than ``min_grasp_depth``;
2. ``palm_blocked``: something under the palm (a taller neighbour) holds the gripper up so
   that the grasp depth is less than ``min_grasp_depth`` (or than the object's height above
   the lowest fingertips, for a lower object);
3. ``no_contact``: closing along the axis line from the open position, each finger meets
   something higher than ``tip`` before the centre;
4. ``not_antipodal``: the surface normal at each contact lies within the friction cone
   (``friction_deg``, the labeller's) around the closing direction. The normal comes from the
   height profile where the finger first meets the object: the face's steepness is the rise
   ``min(face_rise, (top - tip) / 2)`` over the run the closing finger travels to climb it
   (less one pixel, the depth's quantisation), its tilt in the image plane from where the
   lines a quarter jaw either side of the axis meet it; the normal's angle to the closing
   direction is ``acos(sin(steepness) cos(tilt))``;
5. ``clearance``: the nearest point higher than ``max(tip, free_fraction * top)`` beside or
   behind a finger's footprint (outwards along the axis and across the jaw, up to
   ``clearance_band``) is at least
   ``margin`` away.

Depth holes and points outside the frame are unknown, neither blocking nor touching (a
structured-light shadow beside an edge is a hole where a finger goes down). Every rule is
vectorised over candidates (numpy); only the sampled pixels are read. The margins
(:attr:`Executability.clearance_m`, :attr:`Executability.antipodal_deg`) feed the ranking
(:func:`ranking_score`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np

from pegg.camera import PinholeCamera, valid_depth, window_depths
from pegg.errors import ConfigError
from pegg.geometry import Grasps
from pegg.gripper import Gripper

if TYPE_CHECKING:  # pegg.inference imports this module (a stage before it)
    from pegg.inference.metric.plane import Plane

__all__ = [
    "FREE_FRACTION",
    "RANKING_WEIGHT",
    "REASONS",
    "Checks",
    "Executability",
    "GripperBody",
    "check_grasps",
    "object_labels",
    "ranking_score",
    "sample_heights",
]

RANKING_WEIGHT = 0.5
"""The geometry's weight in :func:`ranking_score` (on the transfer sets 0.5 put a plausible
grasp first more often than 0.1 or 0, ``docs/scale.md``)."""
REASONS = ("ok", "finger_blocked", "palm_blocked", "no_contact", "not_antipodal", "clearance")
"""What :attr:`Executability.reason` codes index: ``ok`` or the first rule a grasp fails."""


@dataclass(frozen=True)
class GripperBody(Gripper):
    """The gripper (:class:`pegg.labeller.Gripper`: jaw width ``jaw_m``, finger thickness
    ``finger_m``, ``margin_m``, ``friction_deg``) with the sizes the executability checks also
    need, metres: how far the fingers reach below the palm (``finger_length_m``, a Robotiq
    2F-85's are about 40 mm), the least depth they must reach down the object
    (``min_grasp_depth_m``), the palm's footprint across the jaw (``palm_width_m``) and along
    the axis (``palm_length_m``; ``None``: the fingers' full travel plus both fingers,
    :attr:`palm_span_m`), and the lowest fingertip height above the table
    (``tip_clearance_m``)."""

    finger_length_m: float = 0.04
    min_grasp_depth_m: float = 0.01
    palm_width_m: float = 0.04
    palm_length_m: float | None = None
    tip_clearance_m: float = 0.003

    @property
    def palm_span_m(self) -> float:
        """The palm's length along the grasp axis (metres)."""
        if self.palm_length_m is not None:
            return self.palm_length_m
        return self.full_opening_m + 2 * self.finger_m


#: A point lower than this share of the object's top above the plane is free for a finger:
#: table, a depth edge's smear or a low object the finger sits on (the jaw check's rule too).
FREE_FRACTION = 0.5


@dataclass(frozen=True)
class Checks:
    """The executability rules' settings (module docstring), metres unless named otherwise:
    the gripper, the share of the object's top a finger may rest on (``free_fraction``, as
    the jaw check's free points: lower than that is table, a depth edge's smear or a low
    object the finger sits on), how far beside a finger clearance is measured
    (``clearance_band_m``, the largest clearance reported), the rise over which a contact
    face's steepness is measured (``face_rise_m``), the sample spacing of the footprints
    (``step_m``) and the samples of the closing walk (``contact_steps``)."""

    gripper: GripperBody = field(default_factory=GripperBody)
    free_fraction: float = FREE_FRACTION
    clearance_band_m: float = 0.01
    face_rise_m: float = 0.005
    step_m: float = 0.002
    contact_steps: int = 64

    def __post_init__(self) -> None:
        g = self.gripper
        values = {
            "jaw_m": g.jaw_m,
            "finger_m": g.finger_m,
            "finger_length_m": g.finger_length_m,
            "min_grasp_depth_m": g.min_grasp_depth_m,
            "palm_width_m": g.palm_width_m,
            "palm_span_m": g.palm_span_m,
            "clearance_band_m": self.clearance_band_m,
            "face_rise_m": self.face_rise_m,
            "free_fraction": self.free_fraction,
            "step_m": self.step_m,
        }
        bad = [f"{k}={v!r}" for k, v in values.items() if not (math.isfinite(v) and v > 0)]
        if g.margin_m < 0 or g.tip_clearance_m < 0 or not 0 < g.friction_deg < 90:
            bad.append(f"margin_m={g.margin_m!r}, tip_clearance_m={g.tip_clearance_m!r}")
        if g.margin_m >= g.finger_length_m or self.contact_steps < 2:
            bad.append(f"finger_length_m > margin_m, contact_steps={self.contact_steps} >= 2")
        if bad:
            raise ConfigError(
                f"Checks({', '.join(bad)}): expected sizes > 0, margins >= 0, 0 < friction_deg < 90"
            )


@dataclass(frozen=True)
class Executability:
    """Per candidate: ``ok``, ``reason`` (codes into :data:`REASONS`), ``clearance_m`` (the
    nearest obstacle beside a finger, capped at the band), ``palm_clearance_m`` (palm
    underside over the highest point under it), ``antipodal_deg`` (the worse contact
    normal's angle to its closing direction; ``nan`` without contacts), ``top_m`` and
    ``grasp_depth_m`` (module docstring)."""

    ok: np.ndarray
    reason: np.ndarray
    clearance_m: np.ndarray
    palm_clearance_m: np.ndarray
    antipodal_deg: np.ndarray
    top_m: np.ndarray
    grasp_depth_m: np.ndarray

    def reasons(self) -> list[str]:
        """Each candidate's :data:`REASONS` name."""
        return [REASONS[int(r)] for r in self.reason]

    def counts(self) -> dict[str, int]:
        """Rejections per rule (every name of :data:`REASONS` but ``ok``)."""
        found = np.bincount(self.reason.astype(np.int64), minlength=len(REASONS))
        return {name: int(found[i]) for i, name in enumerate(REASONS) if i > 0}


def sample_heights(
    depth: np.ndarray, camera: PinholeCamera, plane: Plane, rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """Heights above ``plane`` (metres) of the nearest pixels to ``rows, cols`` (float, any
    shape); ``nan`` where the depth is a hole (zero, negative, non-finite) or off the frame."""
    height, width = depth.shape
    r, c = np.rint(rows), np.rint(cols)
    inside = (r >= 0) & (r <= height - 1) & (c >= 0) & (c <= width - 1)
    flat = np.clip(r, 0, height - 1) * width + np.clip(c, 0, width - 1)
    z = np.ravel(depth).take(flat.astype(np.intp)).astype(np.float64)
    n = plane.normal
    ray = (c - camera.cx) * (n[0] / camera.fx) + (r - camera.cy) * (n[1] / camera.fy) + n[2]
    heights = plane.distance_m - z * ray
    return np.where(inside & valid_depth(z), heights, np.nan)


def _centre_depth(depth: np.ndarray, plane: Plane, camera: PinholeCamera, r0, c0) -> np.ndarray:
    """Median z-depth of the valid pixels of each centre's window
    (:func:`pegg.camera.window_depths`; the plane's where all are holes)."""
    z = window_depths(depth, r0, c0)
    holes = np.isnan(z)
    z[holes] = np.asarray(plane.depth_at(camera, r0, c0), np.float64).reshape(-1)[holes]
    return z


def _nanmax(values: np.ndarray, axis: tuple[int, ...], empty: float) -> np.ndarray:
    """``nanmax`` over ``axis`` with ``empty`` where every value is ``nan``."""
    return np.where(np.isnan(values), -np.inf, values).max(axis=axis, initial=empty)


def check_grasps(
    grasps: Grasps,
    depth: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    checks: Checks | None = None,
) -> Executability:
    """Apply the executability rules (module docstring) to ``grasps`` (frame pixels, numpy;
    the openings where the fingers come down, e.g. :func:`pegg.inference.metric.jaws.check_jaws`'s)
    of a frame with z-depth ``depth`` (metres; holes zero or NaN), intrinsics ``camera`` and
    working ``plane``."""
    checks = Checks() if checks is None else checks
    g = checks.gripper
    depth = np.asarray(depth)
    n = len(grasps)
    if n == 0:
        empty = np.zeros(0)
        return Executability(np.zeros(0, bool), np.zeros(0, np.int8), *(empty,) * 5)
    centers = np.asarray(grasps.centres, np.float64).reshape(-1, 2)
    angles = np.asarray(grasps.angles, np.float64).reshape(-1)
    height, width = depth.shape
    r0 = np.clip(np.rint(centers[:, 0]).astype(np.int64), 0, height - 1)
    c0 = np.clip(np.rint(centers[:, 1]).astype(np.int64), 0, width - 1)
    px_per_m = camera.fx / _centre_depth(depth, plane, camera, r0, c0)
    half_open = np.asarray(grasps.openings, np.float64).reshape(-1) / px_per_m / 2  # metres
    axis = np.stack([-np.sin(angles), np.cos(angles)], axis=1)  # (N, 2) (drow, dcol)
    across = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def heights(*pairs: tuple[np.ndarray, np.ndarray]) -> list[np.ndarray]:
        """Heights at axis offsets ``u`` and jaw offsets ``v`` (metres, each pair broadcast
        to ``(N, ...)``), sampled in one pass."""
        shapes = [np.broadcast_shapes(u.shape, v.shape) for u, v in pairs]
        u = np.concatenate(
            [
                np.broadcast_to(a, sh).reshape(n, -1)
                for (a, _), sh in zip(pairs, shapes, strict=True)
            ],
            axis=1,
        )
        v = np.concatenate(
            [
                np.broadcast_to(b, sh).reshape(n, -1)
                for (_, b), sh in zip(pairs, shapes, strict=True)
            ],
            axis=1,
        )
        u, v = u * px_per_m[:, None], v * px_per_m[:, None]
        rows = centers[:, :1] + u * axis[:, :1] + v * across[:, :1]
        cols = centers[:, 1:] + u * axis[:, 1:] + v * across[:, 1:]
        flat = sample_heights(depth, camera, plane, rows, cols)
        sizes = np.cumsum([int(np.prod(sh[1:])) for sh in shapes])[:-1]
        return [
            part.reshape(sh) for part, sh in zip(np.split(flat, sizes, axis=1), shapes, strict=True)
        ]

    step = checks.step_m
    half_jaw = g.jaw_m / 2
    side = np.array([1.0, -1.0])
    # the object top, between the open fingers
    s = np.linspace(-1.0, 1.0, 17)
    jaw_v = np.linspace(-half_jaw, half_jaw, 5)
    u_top = s[None, :, None] * half_open[:, None, None]
    # fingers: footprint and the clearance band beside and behind it, both sides
    band = checks.clearance_band_m
    w = np.arange(0.0, g.finger_m + band + 1e-9, step)  # outwards from the inner face
    count_v = int(math.ceil((g.jaw_m + 2 * band) / step)) + 1
    v = np.linspace(-half_jaw - band, half_jaw + band, count_v)
    u_f = side[None, :, None, None] * (half_open[:, None, None, None] + w[None, None, :, None])
    # palm
    span = g.palm_span_m
    pu = np.linspace(-span / 2, span / 2, int(math.ceil(span / (2 * step))) + 1)
    count_pv = int(math.ceil(g.palm_width_m / (2 * step))) + 1
    pv = np.linspace(-g.palm_width_m / 2, g.palm_width_m / 2, count_pv)
    # contacts: close along three lines (the axis and a quarter jaw either side)
    lines = np.array([0.0, -half_jaw / 2, half_jaw / 2])
    k = checks.contact_steps
    frac = 1.0 - np.arange(k) / (k - 1)  # from the open position (1) to the centre (0)
    u_c = side[None, :, None, None] * half_open[:, None, None, None] * frac[None, None, None, :]
    h_top, h_f, h_p, h_c = heights(
        (np.broadcast_to(u_top, (n, len(s), len(jaw_v))), jaw_v[None, None, :]),
        (np.broadcast_to(u_f, (n, 2, len(w), len(v))), v[None, None, None, :]),
        (np.broadcast_to(pu[None, :, None], (n, len(pu), len(pv))), pv[None, None, :]),
        (np.broadcast_to(u_c, (n, 2, len(lines), k)), lines[None, None, :, None]),
    )
    centre_h = sample_heights(depth, camera, plane, r0.astype(np.float64), c0.astype(np.float64))
    top = _nanmax(h_top, (1, 2), -np.inf)
    top = np.where(np.isfinite(top), top, np.nan_to_num(centre_h, nan=0.0))
    reach = g.finger_length_m - g.margin_m
    palm_top = np.maximum(_nanmax(h_p, (1, 2), 0.0), top)
    held = np.maximum(palm_top - reach, g.tip_clearance_m)  # where the palm lets them down
    wanted = top - np.maximum(top - reach, g.tip_clearance_m)  # the depth without neighbours
    limit = np.maximum(held, checks.free_fraction * top)  # what a finger may rest on
    distance = np.hypot(np.maximum(w - g.finger_m, 0)[:, None], np.maximum(np.abs(v) - half_jaw, 0))
    in_foot = distance <= 1e-9
    foot_top = _nanmax(np.where(in_foot, h_f, np.nan), (1, 2, 3), 0.0)
    tip = np.maximum(held, np.minimum(foot_top, limit))
    palm = tip + g.finger_length_m
    shallow = top - tip < np.minimum(wanted, g.min_grasp_depth_m) - 1e-9
    finger_blocked = (foot_top > limit) | (shallow & (tip > held))
    blocked = h_f > limit[:, None, None, None]  # nan compares False: unknown is not blocked
    near = np.where(blocked & ~in_foot, distance, np.inf).min(axis=(1, 2, 3))
    clearance = np.minimum(near, band)
    palm_clearance = palm - palm_top
    palm_blocked = shallow
    rise = np.minimum(checks.face_rise_m, (top - tip) / 2)
    over_lo = h_c > tip[:, None, None, None]
    over_hi = h_c > (tip + rise)[:, None, None, None]
    met = over_lo.any(axis=3)  # (N, 2, 3)
    k_lo = np.argmax(over_lo, axis=3)
    k_hi = np.where(over_hi.any(axis=3), np.argmax(over_hi, axis=3), k - 1)
    du = half_open / (k - 1)  # metres per closing step
    run_m = np.maximum((k_hi - k_lo)[:, :, 0] * du[:, None] - 1.0 / px_per_m[:, None], 0.0)
    steep = np.arctan2(rise[:, None], run_m)  # (N, 2) the face's angle from the horizontal
    meet_u = half_open[:, None, None] * frac[k_lo]  # (N, 2, 3) distance from the centre
    both = met[:, :, 1] & met[:, :, 2]
    tilt_both = np.abs(meet_u[:, :, 2] - meet_u[:, :, 1]) / half_jaw
    tilt_one = np.where(
        met[:, :, 2],
        np.abs(meet_u[:, :, 2] - meet_u[:, :, 0]),
        np.abs(meet_u[:, :, 1] - meet_u[:, :, 0]),
    ) / (half_jaw / 2)
    one = (met[:, :, 1] | met[:, :, 2]) & met[:, :, 0]
    tilt = np.arctan(np.where(both, tilt_both, np.where(one, tilt_one, 0.0)))
    contact = met[:, :, 0].all(axis=1) & (top > tip)
    cosine = np.clip(np.sin(steep) * np.cos(tilt), -1.0, 1.0)
    angle = np.degrees(np.arccos(cosine)).max(axis=1)
    angle = np.where(contact, angle, np.nan)
    antipodal = contact & (angle <= g.friction_deg + 1e-9)
    short = clearance < g.margin_m - 1e-9
    reason = np.select(
        [finger_blocked, palm_blocked, ~contact, ~antipodal, short],
        [1, 2, 3, 4, 5],
        default=0,
    ).astype(np.int8)
    return Executability(reason == 0, reason, clearance, palm_clearance, angle, top, top - tip)


def ranking_score(
    quality: np.ndarray,
    result: Executability,
    checks: Checks | None = None,
    weight: float = RANKING_WEIGHT,
) -> np.ndarray:
    """The ranking of checked candidates: ``quality + weight * geometry`` (higher first), the
    geometry in [0, 1] the mean of the clearance over the band and one less the worse contact
    angle over the friction cone's half-angle. The network proposes (its quality), the checks
    veto (rejected candidates score ``-inf``) and the geometry orders candidates whose
    quality lies within ``weight`` of each other (``weight=0``: the network's order)."""
    checks = Checks() if checks is None else checks
    clear = np.clip(result.clearance_m / checks.clearance_band_m, 0.0, 1.0)
    angle = np.nan_to_num(result.antipodal_deg, nan=checks.gripper.friction_deg)
    antipodal = np.clip(1.0 - angle / checks.gripper.friction_deg, 0.0, 1.0)
    score = np.asarray(quality, np.float64) + weight * 0.5 * (clear + antipodal)
    return np.where(result.ok, score, -np.inf)


def object_labels(
    depth: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    min_height_m: float = 0.004,
    max_pixels: int = 80000,
) -> np.ndarray:
    """Objects as they separate in the depth: connected components (8-connected) of the
    pixels higher than ``min_height_m`` above ``plane``, labels ``(H, W)`` int32 (0: the
    table and holes). Computed on every ``s``-th pixel (``s`` chosen for at most
    ``max_pixels``) and spread to the frame by nearest pixel."""
    height, width = depth.shape
    s = max(1, math.ceil(math.sqrt(height * width / max_pixels)))
    rows, cols = np.meshgrid(
        np.arange(0, height, s, dtype=np.float64),
        np.arange(0, width, s, dtype=np.float64),
        indexing="ij",
    )
    raised = sample_heights(depth, camera, plane, rows, cols) > min_height_m
    _, grid = cv2.connectedComponents(raised.astype(np.uint8), connectivity=8)
    return np.repeat(np.repeat(grid, s, axis=0), s, axis=1)[:height, :width].astype(np.int32)
