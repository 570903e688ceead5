"""Jaw clearance: openings widened until both fingers come down beside the object, from depth.

A network's opening is a regression: at a coarse training scale (e.g. 3.8 mm per input pixel) an
error of one or two pixels puts a jaw end on the very object it should close around, and a
finger that lands on the object pushes it away instead of grasping it. The depth frame shows
where the fingers can come down, so at metric scale (the frame's intrinsics and its fitted
working plane, :mod:`pegg.inference.metric.grasps`) each candidate grasp is checked before ranking:

1. The centre's height above the plane is the median over the valid pixels of its 5 x 5
   window. A centre lower than :attr:`JawCheck.min_centre_height_m` has nothing under it to
   grasp, and the grasp is dropped.
2. On each side, from the centre outwards along the grasp axis (the axis at ``theta`` is
   ``(drow, dcol) = (-sin theta, cos theta)``, ``docs/protocol.md`` section 1) in
   :attr:`JawCheck.step_px` steps, the first *free* point is where a finger can come down: a
   valid depth pixel lower than ``max(free_fraction * centre height, free_floor_m)`` above the
   plane, or a point outside the frame. Depth holes are stepped over, neither free nor blocked
   (a structured-light shadow beside an edge is a hole; the background behind it decides).
3. The opening becomes ``2 * (farther free distance + margin)``, whatever the network's: both
   fingers clear the object with :attr:`JawCheck.margin_m` to spare, the centre unchanged (a
   parallel gripper closes symmetrically about it). The network gives the centre, the angle
   and the ranking; the depth gives the opening. (Keeping a wider network opening instead
   scored the same on the transfer sets, but its jaw ends can land on a neighbour.)
4. A grasp with no free point on a side within the gripper's reach, or whose opening would
   exceed :attr:`JawCheck.max_opening_m`, cannot be executed and is dropped.

The rule in words, for ``docs/deployment.md``: the network proposes where and at what angle;
the depth decides how wide, and whether the fingers fit at all.

The margin and the widest opening are the gripper's (:class:`pegg.gripper.Gripper`): the
labeller's 5 mm margin, and the widest plausible opening (:attr:`Gripper.plausible_openings_m`,
85 mm), the one :mod:`pegg.plausibility` judges against.
Everything is vectorised over candidates and steps (numpy); only the sampled pixels are
back-projected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pegg.camera import PinholeCamera, row_medians, valid_depth, window_pixels
from pegg.executability import FREE_FRACTION
from pegg.geometry import Grasps
from pegg.gripper import Gripper
from pegg.inference.errors import InputError
from pegg.inference.metric.plane import Plane

__all__ = ["JawCheck", "JawResult", "check_jaws"]

_GRIPPER = Gripper()


@dataclass(frozen=True)
class JawCheck:
    """The jaw clearance rule's settings (module docstring), metres unless named otherwise."""

    margin_m: float = _GRIPPER.margin_m
    max_opening_m: float = _GRIPPER.plausible_openings_m[1]
    free_fraction: float = FREE_FRACTION
    free_floor_m: float = 0.002
    min_centre_height_m: float = 0.004
    step_px: float = 0.5

    def __post_init__(self) -> None:
        values = {
            "margin_m": self.margin_m,
            "max_opening_m": self.max_opening_m,
            "free_fraction": self.free_fraction,
            "free_floor_m": self.free_floor_m,
            "min_centre_height_m": self.min_centre_height_m,
            "step_px": self.step_px,
        }
        bad = [f"{k}={v!r}" for k, v in values.items() if not (math.isfinite(v) and v >= 0)]
        if bad or self.step_px <= 0 or self.max_opening_m <= 0 or self.free_fraction > 1:
            raise InputError(
                f"JawCheck({', '.join(bad) or values}): expected finite values >= 0, "
                "step_px and max_opening_m > 0 and free_fraction <= 1"
            )


@dataclass(frozen=True)
class JawResult:
    """Which candidates survive (``keep``: their indices, in the given order), their checked
    openings ``openings_px`` (frame pixels) and how many were dropped for each reason."""

    keep: np.ndarray
    openings_px: np.ndarray
    not_raised: int
    blocked: int


def _sample(
    depth: np.ndarray, camera: PinholeCamera, plane: Plane, rows: np.ndarray, cols: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """z-depths and heights above ``plane`` (metres) of the integer pixels ``rows, cols`` (in
    the frame); NaN where the depth is a hole."""
    z = depth[rows, cols].astype(np.float64)
    z = np.where(valid_depth(z), z, np.nan)
    return z, plane.height(camera.back_project(rows, cols, z))


def check_jaws(
    grasps: Grasps,
    depth: np.ndarray,
    camera: PinholeCamera,
    plane: Plane,
    check: JawCheck | None = None,
) -> JawResult:
    """Apply the jaw clearance rule (module docstring) to ``grasps`` (frame pixels, numpy) of
    a frame with z-depth ``depth`` (metres; holes zero or NaN), intrinsics ``camera`` and
    working ``plane``."""
    check = JawCheck() if check is None else check
    n = len(grasps)
    if n == 0:
        return JawResult(np.zeros(0, np.int64), np.zeros(0), 0, 0)
    height, width = depth.shape
    centres = np.asarray(grasps.centres, np.float64).reshape(-1, 2)
    angles = np.asarray(grasps.angles, np.float64)
    r0 = np.clip(np.rint(centres[:, 0]).astype(np.int64), 0, height - 1)
    c0 = np.clip(np.rint(centres[:, 1]).astype(np.int64), 0, width - 1)
    # 1. the centre: median z-depth and height of the valid pixels of its window
    wr, wc, inside = window_pixels(depth.shape, r0, c0)
    window_z, window_h = _sample(depth, camera, plane, wr, wc)
    window_z, window_h = (np.where(inside, w, np.nan) for w in (window_z, window_h))
    valid = np.isfinite(window_z).any(axis=1)
    centre_z = np.asarray(plane.depth_at(camera, r0, c0), np.float64)  # a hole: the plane's
    centre_h = np.zeros(n)
    centre_z[valid] = row_medians(window_z[valid])
    centre_h[valid] = row_medians(window_h[valid])
    raised = centre_h >= check.min_centre_height_m
    px_per_m = camera.fx / centre_z
    max_px = check.max_opening_m * px_per_m
    # 2. walk outwards on both sides from the centre
    steps = int(math.ceil(float(np.max(max_px)) / 2 / check.step_px)) + 2
    t = np.broadcast_to(check.step_px * np.arange(steps)[None, :], (n, steps))  # (N, K)
    axis = np.stack([-np.sin(angles), np.cos(angles)], axis=1)  # (N, 2) (drow, dcol)
    side = np.array([1.0, -1.0])
    rows = centres[:, None, None, 0] + side[None, :, None] * t[:, None, :] * axis[:, None, None, 0]
    cols = centres[:, None, None, 1] + side[None, :, None] * t[:, None, :] * axis[:, None, None, 1]
    ri, ci = np.rint(rows).astype(np.int64), np.rint(cols).astype(np.int64)
    outside = (ri < 0) | (ri >= height) | (ci < 0) | (ci >= width)
    _, h = _sample(depth, camera, plane, np.clip(ri, 0, height - 1), np.clip(ci, 0, width - 1))
    limit = np.maximum(check.free_fraction * centre_h, check.free_floor_m)
    free = outside | (np.isfinite(h) & (h < limit[:, None, None]))
    reach = t[:, None, :] <= max_px[:, None, None] / 2 + 1e-9
    free &= reach
    has_free = free.any(axis=2)  # (N, 2)
    first = np.argmax(free, axis=2)  # (N, 2) index of the first free step
    distance = np.take_along_axis(t, first.reshape(n, 2), axis=1)  # (N, 2)
    # 3.-4. the checked opening, and what cannot be executed
    checked = 2 * (distance.max(axis=1) + check.margin_m * px_per_m)
    feasible = has_free.all(axis=1) & (checked <= max_px + 1e-9)
    ok = raised & feasible
    return JawResult(
        np.flatnonzero(ok),
        checked[ok],
        int(np.count_nonzero(~raised)),
        int(np.count_nonzero(raised & ~feasible)),
    )
